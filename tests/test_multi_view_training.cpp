// A tiny multi-view model trained on synthetic two-view data: a hidden point
// in the plane moved by four discrete actions, seen as a vector (view 0) and
// as a fixed linear transform of that vector (view 1). The views share only
// the memory (the dynamics) and the alignment term; if they learn one latent
// state, view 0's latent rendered by view 1's decoder is view 1's observation.
#include <cmath>

#include "algorithms/gradient_step.h"
#include "algorithms/multi_view_model/learner.h"
#include "algorithms/multi_view_model/losses.h"
#include "models/multi_view_model.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

struct TwoViewBatch {
  torch::Tensor view0, view1, actions;  // [B, L+1, 4], [B, L+1, 4], int64 [B, L]
};

TwoViewBatch synthetic_batch(int64_t batch, int64_t length, const torch::Tensor& embed,
                             const torch::Tensor& transform) {
  const auto steps = torch::tensor({{0.4, 0.0}, {-0.4, 0.0}, {0.0, 0.4}, {0.0, -0.4}});
  const auto actions = torch::randint(0, 4, {batch, length}, torch::kInt64);
  std::vector<torch::Tensor> points{torch::randn({batch, 2})};
  for (int64_t t = 0; t < length; ++t) points.push_back(points.back() + steps.index_select(0, actions.select(1, t)));
  const auto hidden = torch::stack(points, 1);  // [B, L+1, 2]
  const auto view0 = hidden.matmul(embed);      // [B, L+1, 4]
  return {view0, view0.matmul(transform), actions};
}

}  // namespace

TEST_CASE("multi-view model: training on two synthetic views makes cross-view reconstruction work",
          "[multi_view_model][training]") {
  torch::manual_seed(11);
  const auto embed = torch::randn({2, 4}) / std::sqrt(2.0);
  // A well-conditioned fixed transform: a random rotation times a diagonal scale.
  const auto rotation = std::get<0>(torch::linalg_qr(torch::randn({4, 4})));
  const auto transform = rotation.matmul(torch::diag(torch::tensor({1.5, 1.0, 0.8, 1.2})));
  MultiViewModel model(MultiViewModelOptions({ViewSpec::vector_view(4, {32}), ViewSpec::vector_view(4, {32})}, 4,
                                             /*discrete=*/true)
                           .latent_dim(2)
                           .memory_hidden(32));
  MultiViewLossOptions options;
  options.free_bits_per_dim = 0.0;  // a 2-d latent with no slack to give away
  const double alignment_weight = 0.5;
  FrozenReference reference(*model->view_module(0));
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(3e-3));

  torch::manual_seed(12);
  const auto test = synthetic_batch(256, 1, embed, transform);
  const auto cross_error = [&] {
    return transformation_loss(*model, 1, test.view0.select(1, 0), test.view1.select(1, 0)).item<double>();
  };
  const double untrained = cross_error();
  for (int iteration = 0; iteration < 600; ++iteration) {
    const auto b = synthetic_batch(32, 6, embed, transform);
    auto loss = reconstruction_loss(*model, 0, b.view0, options).total +
                reconstruction_loss(*model, 1, b.view1, options).total +
                prediction_loss(*model, 0, b.view0, b.actions, options).total +
                prediction_loss(*model, 1, b.view1, b.actions, options).total;
    const auto q1 = model->encode(1, b.view1.reshape({-1, 4}));
    const auto q_ref = reference.encode(b.view0.reshape({-1, 4}));
    loss = loss + alignment_weight * alignment_loss(q1, q_ref, options.alignment_alpha, options.alignment_beta);
    gradient_step(adam, loss, model->parameters(), GradientClip{1.0, 0.0});
    reference.refresh(*model->view_module(0));
  }
  const double trained = cross_error();
  INFO("cross-view squared error: untrained " << untrained << ", trained " << trained);
  REQUIRE(trained < 0.25 * untrained);
}

// ---- The learner (algorithms/multi_view_model/learner.h) on the same data ----

namespace {

struct SyntheticTwoViews {
  torch::Tensor embed, transform;
  int64_t calls = 0;
  SyntheticTwoViews() {
    torch::manual_seed(11);
    embed = torch::randn({2, 4}) / std::sqrt(2.0);
    const auto rotation = std::get<0>(torch::linalg_qr(torch::randn({4, 4})));
    transform = rotation.matmul(torch::diag(torch::tensor({1.5, 1.0, 0.8, 1.2})));
  }
  MultiViewSource source() {
    return [this](int64_t batch, int64_t length) {
      ++calls;
      const auto b = synthetic_batch(batch, length, embed, transform);
      return MultiViewBatch{{b.view0, b.view1}, {b.actions, b.actions}};
    };
  }
};

MultiViewModel two_vector_views() {
  return MultiViewModel(MultiViewModelOptions({ViewSpec::vector_view(4, {32}), ViewSpec::vector_view(4, {32})}, 4,
                                              /*discrete=*/true)
                            .latent_dim(2)
                            .memory_hidden(32));
}

MultiViewLearnerOptions small_schedule() {
  MultiViewLearnerOptions o;
  o.prediction_minibatches = 3;
  o.reconstruction_minibatches = 2;
  o.batch = 8;
  o.length = 4;
  o.loss.free_bits_per_dim = 0.0;
  return o;
}

bool same_values(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (!torch::equal(a[i], b[i])) return false;
  return true;
}

std::vector<torch::Tensor> snapshot(const std::vector<torch::Tensor>& params) {
  std::vector<torch::Tensor> out;
  for (const auto& p : params) out.push_back(p.detach().clone());
  return out;
}

}  // namespace

TEST_CASE("multi-view learner: one iteration follows the schedule", "[multi_view_model][learner]") {
  SyntheticTwoViews data;
  MultiViewLearner learner(two_vector_views(), small_schedule(), {"a", "b"});
  const auto stats = learner.iteration(data.source());
  CHECK(data.calls == 3);  // reconstruction updates reuse the prediction minibatches
  CHECK(learner.iterations() == 1);
  CHECK(learner.prediction_updates() == 3);
  CHECK(learner.reconstruction_updates() == 2);
  const double expected_lr = (1e-3 - 1e-5) * std::pow(0.99999, 3) + 1e-5;
  CHECK(learner.memory_lr() == Approx(expected_lr).epsilon(1e-12));
  CHECK(stats.at("lr/memory") == Approx(expected_lr).epsilon(1e-12));
  for (const char* tag : {"L_p/a", "L_p/b", "L_r/a", "L_r/b", "L_H/b"}) {
    INFO(tag);
    REQUIRE(stats.count(tag) == 1);
    CHECK(std::isfinite(stats.at(tag)));
  }
  CHECK(stats.count("L_H/a") == 0);  // view 0 is the reference, not aligned to itself by default
  const auto val = learner.validate(data.source()(16, 4));
  CHECK(val.count("L_t/a-b") == 1);
  CHECK(val.count("L_pt/a-b") == 1);
}

TEST_CASE("multi-view learner: reconstruction updates leave the memory alone", "[multi_view_model][learner]") {
  SyntheticTwoViews data;
  MultiViewLearner learner(two_vector_views(), small_schedule());
  const auto batch = data.source()(8, 4);
  const auto memory0 = snapshot(learner.model()->memory->parameters());
  const auto views0 = snapshot(learner.model()->views->parameters());
  learner.reconstruction_update(batch);
  CHECK(same_values(memory0, learner.model()->memory->parameters()));
  CHECK_FALSE(same_values(views0, learner.model()->views->parameters()));
  learner.prediction_update(batch);
  CHECK_FALSE(same_values(memory0, learner.model()->memory->parameters()));
}

TEST_CASE("multi-view learner: a resumed run continues exactly", "[multi_view_model][learner]") {
  const std::string file = mvrl_test::temp_dir("learner_resume") + "/ckpt.pt";
  SyntheticTwoViews data;
  torch::manual_seed(5);
  MultiViewLearner first(two_vector_views(), small_schedule());
  first.iteration(data.source());
  first.iteration(data.source());
  {
    CheckpointWriter ckpt("learner_test");
    first.save(ckpt);
    ckpt.add_torch_rng();
    ckpt.save(file);
  }
  first.iteration(data.source());
  first.iteration(data.source());

  // Resumed from the checkpoint, and (for scale) restarted from its model
  // alone, with fresh optimisers and learning rate.
  const auto max_difference = [&](MultiViewLearner& other) {
    double worst = 0;
    const auto a = first.model()->parameters(), b = other.model()->parameters();
    for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i] - b[i]).abs().max().item<double>());
    return worst;
  };
  torch::manual_seed(99);  // a different model and RNG state, both replaced by the checkpoint
  MultiViewLearner second(two_vector_views(), small_schedule());
  MultiViewLearner restarted(two_vector_views(), small_schedule());
  {
    CheckpointReader ckpt(file, "learner_test");
    second.load(ckpt);
    ckpt.restore_torch_rng();
  }
  CHECK(second.iterations() == 2);
  second.iteration(data.source());
  second.iteration(data.source());
  {
    CheckpointReader ckpt(file, "learner_test");
    ckpt.load_module("mvm.model", *restarted.model());
    restarted.refresh_reference();
    ckpt.restore_torch_rng();
  }
  restarted.iteration(data.source());
  restarted.iteration(data.source());
  CHECK(second.memory_lr() == first.memory_lr());
  // Bit-identical: every parameter equal. Measured cause of the 1.4e-4 this
  // test once allowed: with zero-filled gradients (gradient_step zeroing
  // instead of resetting them) Adam moved parameters the loss did not reach
  // on their old momentum in the first run, but not after a resume (no
  // gradient defined yet); restoring the zeroing brings the 1.4e-4 back. The
  // restart without optimiser state shows the comparison can fail.
  const double resumed = max_difference(second), fresh = max_difference(restarted);
  INFO("largest parameter difference: resumed " << resumed << ", restarted without optimiser state " << fresh);
  CHECK(resumed == 0.0);
  CHECK(fresh > 1e-4);
}

TEST_CASE("multi-view learner: the authors' schedule learns cross-view reconstruction on synthetic views",
          "[multi_view_model][learner][training]") {
  SyntheticTwoViews data;
  MultiViewLearnerOptions o = small_schedule();
  o.prediction_minibatches = 2;
  o.reconstruction_minibatches = 2;
  o.batch = 32;
  o.length = 6;
  o.memory_lr = 3e-3;
  o.view_lr = 3e-3;
  MultiViewLearner learner(two_vector_views(), o);
  torch::manual_seed(12);
  const auto test = data.source()(256, 1);
  const auto cross_error = [&] { return learner.validate(test).at("L_t/view0-view1"); };
  const double untrained = cross_error();
  for (int i = 0; i < 300; ++i) learner.iteration(data.source());
  const double trained = cross_error();
  INFO("cross-view squared error: untrained " << untrained << ", trained " << trained);
  REQUIRE(trained < 0.25 * untrained);
}
