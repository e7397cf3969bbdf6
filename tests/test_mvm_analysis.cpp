// The World Models baseline's MDN-RNN and the analyses behind figures 4 and 6.
#include <cmath>

#include "algorithms/gradient_step.h"
#include "algorithms/multi_view_model/analysis.h"
#include "models/conv_vae.h"
#include "models/mdn_rnn.h"
#include "models/mlp_vae.h"
#include "test_helpers.h"

using namespace mvrl;

TEST_CASE("mdn-rnn: shapes, and one component is a diagonal Gaussian", "[world_models]") {
  torch::manual_seed(1);
  MdnRnn rnn(MdnRnnOptions(3, 4).hidden(16).mixtures(5));
  const auto z = torch::randn({2, 6, 3});
  const auto a = torch::randint(0, 4, {2, 6}, torch::kInt64);
  const auto out = rnn->forward(z, a);
  CHECK(out.log_weights.sizes() == torch::IntArrayRef({2, 6, 3, 5}));
  CHECK(out.means.sizes() == torch::IntArrayRef({2, 6, 3, 5}));
  CHECK(torch::allclose(out.log_weights.exp().sum(-1), torch::ones({2, 6, 3}), 1e-5, 1e-5));
  CHECK_THROWS(rnn->forward(z, a.narrow(1, 0, 5)));

  // M = 1: -log N(x; m, s) summed over K, averaged over B and T.
  const MixtureOutput one{torch::zeros({1, 1, 2, 1}), torch::tensor({0.5, -1.0}).view({1, 1, 2, 1}),
                          torch::tensor({0.0, std::log(2.0)}).view({1, 1, 2, 1})};
  const auto x = torch::tensor({1.0, 1.0}).view({1, 1, 2});
  const double expected = 0.5 * 0.25 + 0.5 * std::log(2 * M_PI) + (0.5 * 1.0 + std::log(2.0) + 0.5 * std::log(2 * M_PI));
  CHECK(MdnRnnImpl::nll(one, x).item<double>() == Approx(expected).epsilon(1e-6));
}

TEST_CASE("mdn-rnn: learns a deterministic latent dynamics", "[world_models]") {
  torch::manual_seed(2);
  MdnRnn rnn(MdnRnnOptions(2, 2).hidden(32).mixtures(3));
  torch::optim::RMSprop opt(rnn->parameters(), torch::optim::RMSpropOptions(3e-3));
  auto batch = [] {
    const auto a = torch::randint(0, 2, {16, 9}, torch::kInt64);
    const auto step = (a.to(torch::kFloat) * 2 - 1).unsqueeze(-1) * torch::tensor({0.3, -0.2});
    const auto z = torch::cat({torch::zeros({16, 1, 2}), step.cumsum(1)}, 1);  // [16, 10, 2]
    return std::make_pair(z, a);
  };
  auto loss = [&](const std::pair<torch::Tensor, torch::Tensor>& b) {
    return MdnRnnImpl::nll(rnn->forward(b.first.narrow(1, 0, 9), b.second), b.first.narrow(1, 1, 9));
  };
  torch::manual_seed(3);
  const auto test = batch();
  const double before = loss(test).item<double>();
  for (int i = 0; i < 200; ++i) gradient_step(opt, loss(batch()), rnn->parameters(), GradientClip{1.0, 0.0});
  const double after = loss(test).item<double>();
  INFO("MDN NLL before " << before << ", after " << after);
  CHECK(after < before - 2.0);
}

TEST_CASE("key elements: low-variance sets and their agreement", "[multi_view_model][analysis]") {
  const auto lv = torch::tensor({-3.0, 0.1, -1.5, -0.2});
  CHECK(low_variance_dims(lv, -1.0) == std::vector<int64_t>{0, 2});
  CHECK(intersect({0, 2, 5}, {2, 5, 7}) == std::vector<int64_t>{2, 5});
  CHECK(jaccard({0, 2, 5}, {2, 5, 7}) == Approx(0.5));
  CHECK(jaccard({}, {}) == 1.0);
  CHECK(jaccard({1}, {}) == 0.0);
}

TEST_CASE("decoder analysis: weight mass and sensitivity per latent dimension", "[multi_view_model][analysis]") {
  torch::manual_seed(4);
  ConvVAE conv(ConvVAEOptions().latent_dim(8));
  const auto mass = decoder_weight_mass(*conv);
  CHECK(mass.sizes() == torch::IntArrayRef({8}));
  CHECK(torch::allclose(mass, conv->decoder_input->weight.abs().sum(0)));
  // A dimension the first layer ignores has no mass and no effect on the frame.
  {
    torch::NoGradGuard no_grad;
    conv->decoder_input->weight.select(1, 3).zero_();
  }
  CHECK(decoder_weight_mass(*conv)[3].item<double>() == 0.0);
  const auto sens = decoder_sensitivity(*conv, torch::randn({4, 8}));
  CHECK(sens.sizes() == torch::IntArrayRef({8}));
  CHECK(sens[3].item<double>() == 0.0);
  CHECK(sens.sum().item<double>() > 0.0);

  MlpVAE mlp(MlpVAEOptions(5).latent_dim(3).hidden({7}));
  CHECK(decoder_weight_mass(*mlp).sizes() == torch::IntArrayRef({3}));
}

TEST_CASE("frame grid: writes a PNG and rejects mismatched rows", "[multi_view_model][analysis]") {
  const std::string file = mvrl_test::temp_dir("grid") + "/grid.png";
  write_frame_grid(file, {torch::rand({3, 1, 8, 8}), torch::rand({3, 1, 8, 8})}, {"a", "b"}, 2, "t");
  CHECK(std::filesystem::exists(file));
  CHECK_THROWS(write_frame_grid(file, {torch::rand({3, 1, 8, 8}), torch::rand({2, 1, 8, 8})}, {"a", "b"}));
}
