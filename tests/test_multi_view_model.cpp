// The multi-view model's modules and losses: shapes, closed forms, the
// alignment loss on hand-made batches, and the frozen reference.
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "algorithms/gradient_step.h"
#include "algorithms/multi_view_model/pong_model.h"
#include "algorithms/multi_view_model/losses.h"
#include "models/conv_vae.h"
#include "models/latent_memory.h"
#include "models/mlp_vae.h"
#include "models/multi_view_model.h"
#include "core/cli.h"
#include "core/config.h"
#include "pong_model_config.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {
bool same_shape(const torch::Tensor& t, std::vector<int64_t> shape) { return t.sizes() == c10::IntArrayRef(shape); }
}  // namespace

TEST_CASE("multi-view model: ConvVAE shapes and shape errors", "[multi_view_model]") {
  torch::manual_seed(0);
  ConvVAE vae;
  const auto q = vae->encode(torch::rand({3, 1, 64, 64}));
  REQUIRE(same_shape(q.mean, {3, 32}));
  REQUIRE(same_shape(q.log_std, {3, 32}));
  REQUIRE(same_shape(vae->decode(reparameterise(q)), {3, 1, 64, 64}));
  const auto frame = vae->reconstruct(q.mean);
  REQUIRE(frame.min().item<double>() >= 0.0);
  REQUIRE(frame.max().item<double>() <= 1.0);
  REQUIRE(vae->likelihood() == ObservationLikelihood::kBernoulli);
  MVRL_REQUIRE_THROWS_CONTAINING(vae->encode(torch::rand({3, 1, 32, 32})), "expected images [B, 1, 64, 64]");
  MVRL_REQUIRE_THROWS_CONTAINING(vae->decode(torch::rand({3, 8})), "expected latents [B, 32]");
  ConvVAE small(ConvVAEOptions().channels(3).latent_dim(4));
  REQUIRE(same_shape(small->decode(small->encode(torch::rand({2, 3, 64, 64})).mean), {2, 3, 64, 64}));
  // The input offset: the encoder sees obs - offset per channel; it is a buffer (saved with the module).
  const auto x = torch::rand({2, 3, 64, 64});
  const auto before = small->encode(x - torch::tensor({0.25f, 0.5f, 0.75f}).reshape({1, 3, 1, 1})).mean;
  small->set_input_offset(torch::tensor({0.25f, 0.5f, 0.75f}));
  REQUIRE(torch::allclose(small->encode(x).mean, before, 1e-5, 1e-5));
  REQUIRE(small->named_buffers().contains("input_offset"));
  MVRL_REQUIRE_THROWS_CONTAINING(small->set_input_offset(torch::zeros({2})), "expected 3 values (one per channel)");
}

TEST_CASE("multi-view model: the CPU transposed-convolution path equals LibTorch's, values and gradients",
          "[multi_view_model]") {
  torch::manual_seed(1);
  struct Layer { int64_t in, out, kernel, size; };
  // The decoder's four layers (1 -> 5 -> 13 -> 30 -> 64), plus an odd kernel on a non-square input.
  for (const Layer l : {Layer{64, 16, 5, 1}, Layer{16, 8, 5, 5}, Layer{8, 4, 6, 13}, Layer{4, 1, 6, 30}, Layer{3, 2, 3, 4}}) {
    CAPTURE(l.in, l.out, l.kernel, l.size);
    const auto x = torch::randn({3, l.in, l.size, l.size + (l.kernel == 3 ? 1 : 0)}, torch::requires_grad());
    const auto weight = torch::randn({l.in, l.out, l.kernel, l.kernel}, torch::requires_grad());
    const auto bias = torch::randn({l.out}, torch::requires_grad());
    const auto expected = torch::conv_transpose2d(x, weight, bias, 2);
    const auto upstream = torch::randn_like(expected);
    const auto expected_grads = torch::autograd::grad({expected}, {x, weight, bias}, {upstream});
    const auto got = conv_transpose2d_stride2(x, weight, bias);
    REQUIRE(got.sizes() == expected.sizes());
    REQUIRE(torch::allclose(got, expected, 1e-4, 1e-4));
    const auto grads = torch::autograd::grad({got}, {x, weight, bias}, {upstream});
    for (size_t i = 0; i < grads.size(); ++i) REQUIRE(torch::allclose(grads[i], expected_grads[i], 1e-3, 1e-3));
  }
}

TEST_CASE("multi-view model: MlpVAE shapes and shape errors", "[multi_view_model]") {
  MlpVAE vae(MlpVAEOptions(5).latent_dim(3).hidden({16, 8}));
  const auto q = vae->encode(torch::randn({4, 5}));
  REQUIRE(same_shape(q.mean, {4, 3}));
  REQUIRE(same_shape(vae->decode(q.rsample()), {4, 5}));
  REQUIRE(vae->likelihood() == ObservationLikelihood::kGaussian);
  MVRL_REQUIRE_THROWS_CONTAINING(vae->encode(torch::randn({4, 6})), "expected observations [B, 5]");
}

TEST_CASE("multi-view model: an MlpVAE without hidden layers is affine", "[multi_view_model]") {
  torch::manual_seed(5);
  MlpVAE vae(MlpVAEOptions(5).latent_dim(3).hidden({}));
  const auto a = torch::randn({2, 5}), b = torch::randn({2, 5});
  const auto mid = vae->encode(0.5 * (a + b)).mean;
  // An affine map sends midpoints to midpoints, far outside the inputs' range too.
  REQUIRE(torch::allclose(mid, 0.5 * (vae->encode(a).mean + vae->encode(b).mean), 1e-5, 1e-5));
  REQUIRE(torch::allclose(vae->encode(100.0 * a).mean - vae->encode(torch::zeros({2, 5})).mean,
                          100.0 * (vae->encode(a).mean - vae->encode(torch::zeros({2, 5})).mean), 1e-3, 1e-3));
  const auto z = torch::randn({2, 3}), w = torch::randn({2, 3});
  REQUIRE(torch::allclose(vae->decode(0.5 * (z + w)), 0.5 * (vae->decode(z) + vae->decode(w)), 1e-5, 1e-5));
  REQUIRE(same_shape(vae->decode(z), {2, 5}));
}

TEST_CASE("multi-view model: latent memory shapes, and a sequence equals stepping", "[multi_view_model]") {
  torch::manual_seed(2);
  LatentMemory discrete(LatentMemoryOptions(4, 3, /*discrete=*/true).hidden(8));
  const auto z = torch::randn({2, 5, 4});
  const auto actions = torch::randint(0, 3, {2, 5}, torch::kInt64);
  MemoryState seq_state;
  const auto seq = discrete->forward_sequence(z, actions, seq_state);
  REQUIRE(same_shape(seq.mean, {2, 5, 4}));
  REQUIRE(same_shape(seq.log_std, {2, 5, 4}));
  REQUIRE(same_shape(seq_state.h, {2, 8}));
  MemoryState st = discrete->initial_state(2);
  for (int64_t t = 0; t < 5; ++t) {
    const auto p = discrete->step(z.select(1, t), actions.select(1, t), st);
    REQUIRE(same_shape(p.mean, {2, 4}));
    REQUIRE(torch::allclose(p.mean, seq.mean.select(1, t), 1e-5, 1e-6));
    REQUIRE(torch::allclose(p.log_std, seq.log_std.select(1, t), 1e-5, 1e-6));
  }
  REQUIRE(torch::allclose(st.c, seq_state.c, 1e-5, 1e-6));
  MVRL_REQUIRE_THROWS_CONTAINING(discrete->forward_sequence(z, torch::zeros({2, 4}, torch::kInt64), seq_state),
                                 "expected discrete actions [B, T]");
  LatentMemory continuous(LatentMemoryOptions(4, 2, /*discrete=*/false));
  MemoryState cs;
  REQUIRE(same_shape(continuous->forward_sequence(z, torch::randn({2, 5, 2}), cs).mean, {2, 5, 4}));
  REQUIRE(same_shape(cs.h, {2, 32}));  // 32 units by default
}

TEST_CASE("multi-view model: a residual memory predicts s_t plus the head's output", "[multi_view_model]") {
  torch::manual_seed(3);
  LatentMemory plain(LatentMemoryOptions(4, 2, /*discrete=*/true).hidden(8));
  LatentMemory residual(LatentMemoryOptions(4, 2, /*discrete=*/true).hidden(8).residual(true));
  {
    torch::NoGradGuard no_grad;
    const auto from = plain->named_parameters();
    for (auto& q : residual->named_parameters()) q.value().copy_(from[q.key()]);
  }
  const auto z = torch::randn({3, 6, 4});
  const auto actions = torch::randint(0, 2, {3, 6}, torch::kInt64);
  MemoryState a, b;
  const auto p = plain->forward_sequence(z, actions, a);
  const auto r = residual->forward_sequence(z, actions, b);
  REQUIRE(torch::allclose(r.mean, p.mean + z, 1e-5, 1e-6));
  REQUIRE(torch::equal(r.log_std, p.log_std));
  REQUIRE(torch::equal(a.h, b.h));
  // A head that outputs nothing leaves the latent where it is.
  {
    torch::NoGradGuard no_grad;
    residual->head->mean->weight.zero_();
    residual->head->mean->bias.zero_();
  }
  MemoryState c;
  REQUIRE(torch::allclose(residual->forward_sequence(z, actions, c).mean, z, 0, 0));
}

TEST_CASE("multi-view model: a conv and an MLP view around one memory", "[multi_view_model]") {
  torch::manual_seed(3);
  MultiViewModel model(
      MultiViewModelOptions({ViewSpec::image_view(), ViewSpec::vector_view(6, {16})}, 3, /*discrete=*/true)
          .latent_dim(8)
          .memory_hidden(16));
  REQUIRE(model->num_views() == 2);
  const auto image = torch::rand({2, 1, 64, 64});
  REQUIRE(same_shape(model->encode(0, image).mean, {2, 8}));
  REQUIRE(same_shape(model->encode(1, torch::randn({2, 6})).mean, {2, 8}));
  REQUIRE(same_shape(model->decode(1, torch::randn({2, 8})), {2, 6}));
  REQUIRE(same_shape(model->transfer(0, 1, image), {2, 6}));
  REQUIRE(same_shape(model->transfer(1, 0, torch::randn({2, 6})), {2, 1, 64, 64}));
  MemoryState state;
  REQUIRE(same_shape(model->predict(torch::randn({2, 8}), torch::randint(0, 3, {2, 4}, torch::kInt64), state),
                     {2, 4, 8}));
  MVRL_REQUIRE_THROWS_CONTAINING(model->encode(2, image), "view 2 out of range");
  // A clone has its own, equal parameters and still works view by view.
  auto copy = std::dynamic_pointer_cast<MultiViewModelImpl>(model->clone());
  const auto x = torch::randn({3, 6});
  REQUIRE(torch::allclose(copy->encode(1, x).mean, model->encode(1, x).mean));
  {
    torch::NoGradGuard g;
    for (auto& p : copy->parameters()) p.add_(1.0);
  }
  REQUIRE_FALSE(torch::allclose(copy->encode(1, x).mean, model->encode(1, x).mean));
}

TEST_CASE("multi-view model: KL, Gaussian and Bernoulli log-likelihoods match closed forms", "[multi_view_model]") {
  // KL(N(1, 2^2) || N(0, 1)) = 0.5 * (1 + 4 - 1) - log 2; KL(N(0, 1) || N(0, 1)) = 0.
  const DiagGaussian q(torch::tensor({{1.0, 0.0}}, torch::kFloat64),
                       torch::tensor({{std::log(2.0), 0.0}}, torch::kFloat64));
  REQUIRE(kl_to_standard_normal(q).item<double>() == Approx(2.0 - std::log(2.0)));
  const DiagGaussian standard(torch::zeros({1, 2}, torch::kFloat64), torch::zeros({1, 2}, torch::kFloat64));
  REQUIRE(kl_to_standard_normal(q).item<double>() == Approx(q.kl(standard).item<double>()));
  // Free bits: the floor binds below it and passes values above it.
  REQUIRE(torch::equal(free_bits(torch::tensor({0.2, 3.0}), 1.0), torch::tensor({1.0, 3.0})));
  // log N(0.5; 0, 1) + log N(-1; 1, 2^2) = (-0.125 - 0.5 log 2pi) + (-0.5 - log 2 - 0.5 log 2pi).
  const double log2pi = std::log(2.0 * M_PI);
  const auto ll = gaussian_log_likelihood(torch::tensor({{0.5, -1.0}}, torch::kFloat64),
                                          torch::tensor({{0.0, 1.0}}, torch::kFloat64),
                                          torch::tensor({{0.0, std::log(2.0)}}, torch::kFloat64));
  REQUIRE(ll.item<double>() == Approx(-0.125 - 0.5 - std::log(2.0) - log2pi));
  // Summed over every non-batch dimension: [2, 1, 2, 2] -> [2].
  const auto image_ll = bernoulli_log_likelihood(torch::zeros({2, 1, 2, 2}), torch::ones({2, 1, 2, 2}));
  REQUIRE(same_shape(image_ll, {2}));
  REQUIRE(image_ll[0].item<double>() == Approx(4.0 * std::log(0.5)));
  // logit 2 and target 0.25: 0.25 log sigmoid(2) + 0.75 log sigmoid(-2).
  const double s = 1.0 / (1.0 + std::exp(-2.0));
  REQUIRE(bernoulli_log_likelihood(torch::full({1, 1}, 2.0, torch::kFloat64), torch::full({1, 1}, 0.25, torch::kFloat64))
              .item<double>() == Approx(0.25 * std::log(s) + 0.75 * std::log(1.0 - s)));
  // The unit-variance Gaussian NLL of a vector view is half the squared error plus a constant.
  const auto nll = observation_nll(ObservationLikelihood::kGaussian, torch::tensor({{1.0, 2.0}}, torch::kFloat64),
                                   torch::tensor({{0.0, 0.0}}, torch::kFloat64));
  REQUIRE(nll.item<double>() == Approx(0.5 * 5.0 + log2pi));
}

TEST_CASE("multi-view model: the alignment loss on hand-made batches", "[multi_view_model]") {
  // Batch means: mu [2, 1] vs [0, 0] -> 5; logvar = 2 log_std: [1, 0] vs [0, 0] -> 1.
  const auto mu = torch::tensor({{1.0, 0.0}, {3.0, 2.0}}, torch::kFloat64).requires_grad_();
  const auto log_std = torch::tensor({{0.5, 0.0}, {0.5, 0.0}}, torch::kFloat64).requires_grad_();
  const auto ref_mu = torch::tensor({{-1.0, 1.0}, {1.0, -1.0}, {0.0, 0.0}}, torch::kFloat64).requires_grad_();
  const auto ref_log_std = torch::zeros({3, 2}, torch::kFloat64).requires_grad_();
  const auto loss = alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(ref_mu, ref_log_std), 1.0, 0.1);
  REQUIRE(loss.item<double>() == Approx(5.0 + 0.1 * 1.0));
  REQUIRE(alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(ref_mu, ref_log_std), 2.0, 0.0).item<double>() ==
          Approx(10.0));
  // Identical batch statistics: zero, even if the samples differ.
  const auto shuffled = torch::tensor({{3.0, 2.0}, {1.0, 0.0}}, torch::kFloat64);
  REQUIRE(alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(shuffled, log_std), 1.0, 0.1).item<double>() ==
          Approx(0.0).margin(1e-12));
  // Only the aligned view moves: d/d mu_b = 2 * (2 - 0) / 2 for dimension 0.
  loss.backward();
  REQUIRE(mu.grad()[0][0].item<double>() == Approx(2.0));
  REQUIRE_FALSE(ref_mu.grad().defined());
  REQUIRE_FALSE(ref_log_std.grad().defined());
  MVRL_REQUIRE_THROWS_CONTAINING(alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(torch::zeros({2, 3}),
                                                                                        torch::zeros({2, 3})),
                                                1.0, 0.1),
                                 "alignment_loss: expected posteriors");
}

TEST_CASE("multi-view model: the per-time-step alignment loss (the paper's L_H)", "[multi_view_model]") {
  // Rows are [B = 2 sequences, G = 2 time steps]: step 0 holds rows 0 and 2, step 1 rows 1 and 3.
  const auto mu = torch::tensor({{1.0}, {2.0}, {3.0}, {4.0}}, torch::kFloat64).requires_grad_();
  const auto log_std = torch::zeros({4, 1}, torch::kFloat64);
  const auto zero = torch::zeros({4, 1}, torch::kFloat64);
  // Step means 2 and 3 against 0: (4 + 9) / 2; one mean over the batch (2.5) gives 6.25.
  REQUIRE(alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(zero, zero), 1.0, 0.0, 2).item<double>() ==
          Approx(6.5));
  REQUIRE(alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(zero, zero), 1.0, 0.0).item<double>() ==
          Approx(6.25));
  // Swapping sequences within a time step keeps every step's mean; swapping time steps does not.
  const auto same_steps = torch::tensor({{3.0}, {4.0}, {1.0}, {2.0}}, torch::kFloat64);
  const auto swapped_steps = torch::tensor({{2.0}, {1.0}, {4.0}, {3.0}}, torch::kFloat64);
  REQUIRE(alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(same_steps, log_std), 1.0, 0.1, 2).item<double>() ==
          Approx(0.0).margin(1e-12));
  REQUIRE(alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(swapped_steps, log_std), 1.0, 0.1, 2)
              .item<double>() == Approx(1.0));
  REQUIRE(alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(swapped_steps, log_std), 1.0, 0.1).item<double>() ==
          Approx(0.0).margin(1e-12));
  // The logvar term per step: logvar = 2 log_std, step 0 gap 2, step 1 gap 0 -> 0.1 * 4 / 2.
  const auto ls = torch::tensor({{1.0}, {0.0}, {1.0}, {0.0}}, torch::kFloat64);
  REQUIRE(alignment_loss(DiagGaussian(zero, ls), DiagGaussian(zero, zero), 1.0, 0.1, 2).item<double>() ==
          Approx(0.2));
  // d/d mu_0 = 2 * (2 - 0) / 2 sequences / 2 steps.
  alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(zero, zero), 1.0, 0.0, 2).backward();
  REQUIRE(mu.grad()[0][0].item<double>() == Approx(1.0));
  MVRL_REQUIRE_THROWS_CONTAINING(
      alignment_loss(DiagGaussian(mu, log_std), DiagGaussian(torch::zeros({3, 1}), torch::zeros({3, 1})), 1.0, 0.1, 2),
      "2 groups need two posteriors of the same number of rows");
}

TEST_CASE("multi-view model: the frozen reference is really frozen", "[multi_view_model]") {
  torch::manual_seed(4);
  MlpVAE source(MlpVAEOptions(4).latent_dim(3).hidden({8}));
  FrozenReference reference(*source);
  for (const auto& p : reference.parameters()) REQUIRE_FALSE(p.requires_grad());
  const auto before = [&] {
    std::vector<torch::Tensor> v;
    for (const auto& p : reference.parameters()) v.push_back(p.clone());
    return v;
  }();
  const auto x = torch::randn({16, 4});
  REQUIRE_FALSE(reference.encode(x).mean.requires_grad());
  // One optimiser step on the source against the reference: the source moves, the reference does not.
  torch::optim::Adam adam(source->parameters(), torch::optim::AdamOptions(1e-2));
  const auto loss = alignment_loss(source->encode(x + 1.0), reference.encode(x), 1.0, 0.1) +
                    source->decode(source->encode(x).mean).pow(2).mean();
  gradient_step(adam, loss, source->parameters(), GradientClip{});
  const auto after = reference.parameters();
  for (size_t i = 0; i < after.size(); ++i) {
    REQUIRE(torch::equal(after[i], before[i]));
    REQUIRE_FALSE(after[i].grad().defined());
  }
  REQUIRE_FALSE(torch::equal(source->parameters()[0], before[0]));
  // refresh() copies the source's current values in.
  reference.refresh(*source);
  REQUIRE(torch::equal(reference.encode(x).mean, source->encode(x).mean.detach()));
  for (const auto& p : reference.parameters()) REQUIRE_FALSE(p.requires_grad());
}

TEST_CASE("multi-view model: reconstruction, prediction and validation losses on sequences", "[multi_view_model]") {
  torch::manual_seed(5);
  MultiViewModel model(
      MultiViewModelOptions({ViewSpec::image_view(), ViewSpec::vector_view(6, {16})}, 3, /*discrete=*/true)
          .latent_dim(8)
          .memory_hidden(16));
  const auto frames = (torch::rand({2, 4, 1, 64, 64}) > 0.5).to(torch::kFloat32);  // [B, L+1, ...]
  const auto vectors = torch::randn({2, 4, 6});
  const auto actions = torch::randint(0, 3, {2, 3}, torch::kInt64);
  MultiViewLossOptions options;
  const auto r = reconstruction_loss(*model, 0, frames, options);
  REQUIRE(r.total.dim() == 0);
  REQUIRE(r.kl.item<double>() >= 0.5 * 8 - 1e-6);  // the free-bits floor
  REQUIRE(r.total.item<double>() == Approx(r.nll.item<double>() + r.kl.item<double>()));
  REQUIRE(std::isfinite(reconstruction_loss(*model, 1, vectors, options).total.item<double>()));
  for (auto form : {PredictionLossForm::kLatent, PredictionLossForm::kPixel}) {
    options.prediction_form = form;
    for (int64_t view : {0, 1}) {
      const auto p = prediction_loss(*model, view, view == 0 ? frames : vectors, actions, options);
      REQUIRE(p.total.dim() == 0);
      REQUIRE(std::isfinite(p.total.item<double>()));
      model->zero_grad();
      p.total.backward();
      REQUIRE(model->memory->head->mean->weight.grad().abs().sum().item<double>() > 0);
    }
  }
  // Bad shapes are errors that say what was expected.
  options.prediction_form = PredictionLossForm::kLatent;
  MVRL_REQUIRE_THROWS_CONTAINING(prediction_loss(*model, 1, vectors, torch::zeros({2, 4}, torch::kInt64), options),
                                 "expected actions [B, L, ...]");
  MVRL_REQUIRE_THROWS_CONTAINING(reconstruction_loss(*model, 1, torch::randn({2, 5}), options),
                                 "expected observations [..., [6]]");
  const auto lt = transformation_loss(*model, 1, frames.select(1, 0), vectors.select(1, 0));
  REQUIRE(lt.dim() == 0);
  REQUIRE_FALSE(lt.requires_grad());
  const auto lpt = predicted_transformation_loss(*model, 1, frames, actions, vectors);
  REQUIRE(std::isfinite(lpt.item<double>()));
  REQUIRE_FALSE(lpt.requires_grad());
}

TEST_CASE("pong model: the benchmark times minibatches beside the machine's sgemm, and profiled writes its op tables",
          "[multi_view_model][pong][profile]") {
  const std::string dir = mvrl_test::temp_dir("pong_benchmark");
  json c = mvrl_test::tiny_pong_model_config(dir);
  c["learner"]["batch"] = 2;
  c["benchmark"] = {{"minibatches", 1}, {"profile", true}};
  std::ofstream(dir + "/config.json") << c.dump(2);
  ExperimentArgs args;
  args.config_file = dir + "/config.json";
  args.out = dir + "/run";
  REQUIRE(run_pong_model(args) == 0);
  const json b = load_json_file(dir + "/run/benchmark.json");
  INFO(b.dump(2));
  CHECK(b["minibatches_timed"] == 1);
  CHECK(b["prediction_minibatch_s"].get<double>() > 0);
  CHECK(b["reconstruction_minibatch_s"].get<double>() > 0);
  CHECK(b["sgemm_1024_gflop_per_s_before"].get<double>() > 0);
  CHECK(b["cpu"].get<std::string>().find(" threads, ") != std::string::npos);
  CHECK(b["profiled"] == true);
  for (const char* kind : {"prediction", "reconstruction"}) {
    std::ifstream in(dir + "/run/profile_" + kind + ".csv");
    std::string line;
    REQUIRE(std::getline(in, line));
    CHECK(line == "name,shapes,calls,self_ms,total_ms,self_share,gflop,gflop_per_s");
    double share = 0;
    bool convolution = false;
    int rows = 0;
    while (std::getline(in, line)) {
      ++rows;
      convolution = convolution || line.rfind("aten::convolution", 0) == 0;
      std::vector<std::string> fields{""};  // CSV: a field with commas is quoted
      bool quoted = false;
      for (char ch : line) {
        if (ch == '"') quoted = !quoted;
        else if (ch == ',' && !quoted) fields.emplace_back();
        else fields.back() += ch;
      }
      REQUIRE(fields.size() == 8);
      share += std::stod(fields[5]);
    }
    INFO(kind << ": " << rows << " rows");
    CHECK(rows > 10);
    CHECK(convolution);                  // the ConvVAE's layers, forward and backward
    CHECK(share == Approx(1.0).margin(1e-3));  // every op's self time, once
  }
}
