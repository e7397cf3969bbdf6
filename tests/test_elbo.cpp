// The paper's objective for the multi-view model: the sequential ELBO with
// the memory as the prior, the filtering posterior, open-loop (overshooting)
// predictions, and L_H on corresponding frames.
#include <cmath>

#include "algorithms/gradient_step.h"
#include "algorithms/multi_view_model/learner.h"
#include "algorithms/multi_view_model/losses.h"
#include "algorithms/mv_pt/episode_buffer.h"
#include "models/multi_view_model.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

MultiViewModel vector_model(std::vector<int64_t> dims, int64_t k, int64_t action_dim, bool filtering = false,
                            std::vector<int64_t> hidden = {16}) {
  std::vector<ViewSpec> views;
  for (int64_t d : dims) views.push_back(ViewSpec::vector_view(d, hidden));
  return MultiViewModel(MultiViewModelOptions(views, action_dim, /*discrete=*/false)
                            .latent_dim(k)
                            .memory_hidden(16)
                            .filtering_posterior(filtering));
}

// 1-D linear-Gaussian system: x' = decay x + 0.5 a + N(0, process^2), o = x + N(0, obs^2),
// a ~ U(-1, 1); returns frames [B, T, 1] (in units of `scale`) and actions [B, T-1, 1].
std::pair<torch::Tensor, torch::Tensor> linear_gaussian(int64_t b, int64_t t, double process, double obs,
                                                        double scale, torch::Tensor* truth = nullptr,
                                                        double decay = 0.9) {
  auto x = torch::randn({b, 1});
  std::vector<torch::Tensor> frames, actions, states;
  for (int64_t i = 0; i < t; ++i) {
    states.push_back(x);
    frames.push_back((x + obs * torch::randn({b, 1})) / scale);
    if (i + 1 == t) break;
    const auto a = torch::rand({b, 1}) * 2 - 1;
    actions.push_back(a);
    x = decay * x + 0.5 * a + process * torch::randn({b, 1});
  }
  if (truth) *truth = torch::stack(states, 1);
  return {torch::stack(frames, 1), torch::stack(actions, 1)};
}

// Trains `model` on the 1-D system (process, obs noise; frames in units of
// `scale`) for `updates` minibatches of 32 windows of `length` frames.
void train_on_linear_gaussian(MultiViewModel& model, MultiViewLearnerOptions::Objective objective, int updates,
                              int64_t length, double process, double obs, double scale) {
  MultiViewLearnerOptions lo;
  lo.objective = objective;
  lo.memory_lr = 3e-3;
  lo.view_lr = 3e-3;
  lo.memory_lr_decay = 1.0;
  lo.loss.free_bits_per_dim = 0;
  MultiViewLearner learner(model, lo);
  for (int i = 0; i < updates; ++i) {
    auto [f, a] = linear_gaussian(32, length, process, obs, scale);
    learner.prediction_update({{f}, {a}});
  }
}

double sum_abs_grad(const std::vector<torch::Tensor>& params) {
  double s = 0;
  for (const auto& p : params)
    if (p.grad().defined()) s += p.grad().abs().sum().item<double>();
  return s;
}

}  // namespace

TEST_CASE("elbo: KL and likelihood terms against closed forms", "[elbo]") {
  // KL(N(1, 0.5^2) || N(0, 2^2)) = log(2 / 0.5) + (0.25 + 1) / 8 - 0.5.
  const DiagGaussian q(torch::tensor({{1.0}}), torch::tensor({{std::log(0.5)}}));
  const DiagGaussian p(torch::tensor({{0.0}}), torch::tensor({{std::log(2.0)}}));
  REQUIRE(q.kl(p).item<double>() == Approx(std::log(4.0) + 1.25 / 8 - 0.5).epsilon(1e-6));
  // KL(N(1, 0.5^2) || N(0, 1)) = 0.5 (1 + 0.25 - 1 - log 0.25).
  REQUIRE(kl_to_standard_normal(q).item<double>() == Approx(0.5 * (0.25 - std::log(0.25))).epsilon(1e-6));

  // elbo_loss assembles them: with the same draws, its terms equal the
  // closed forms applied to its own pass.
  torch::manual_seed(3);
  MultiViewModel model = vector_model({2}, 3, 1);
  auto [frames, actions] = linear_gaussian(4, 5, 0.1, 0.1, 1.0);
  frames = torch::cat({frames, -frames}, -1);  // 2-D observations
  MultiViewLossOptions o;
  o.free_bits_per_dim = 0;
  torch::manual_seed(11);
  const SequencePass pass = sequence_pass(*model, 0, frames, actions);
  torch::manual_seed(11);
  const ElboLoss e = elbo_loss(*model, 0, frames, actions, o);
  const DiagGaussian first(pass.post_mean.select(1, 0), pass.post_log_std.select(1, 0));
  const DiagGaussian rest(pass.post_mean.narrow(1, 1, 4), pass.post_log_std.narrow(1, 1, 4));
  const double kl = (kl_to_standard_normal(first).sum() + rest.kl(DiagGaussian(pass.prior_mean, pass.prior_log_std)).sum())
                        .item<double>() / 20.0;
  REQUIRE(e.kl.item<double>() == Approx(kl).epsilon(1e-5));
  const auto decoded = model->decode(0, pass.samples.reshape({20, 3}));
  const auto diff = decoded - frames.reshape({20, 2});
  const double nll = (0.5 * diff * diff).sum().item<double>() / 20.0 + std::log(2 * M_PI);  // 2 dims
  REQUIRE(e.nll.item<double>() == Approx(nll).epsilon(1e-5));
  REQUIRE(e.total.item<double>() == Approx(nll + kl).epsilon(1e-5));
  // Free bits floor every frame's KL.
  o.free_bits_per_dim = 100;
  REQUIRE(elbo_loss(*model, 0, frames, actions, o).kl.item<double>() == Approx(300.0));
}

TEST_CASE("elbo: gradients reach the memory's variance, the authors' latent L_p leaves it untrained", "[elbo]") {
  torch::manual_seed(4);
  MultiViewModel model = vector_model({1}, 2, 1);
  auto [frames, actions] = linear_gaussian(8, 6, 0.1, 0.1, 1.0);
  const auto variance_params = model->memory->head->log_std_layer->parameters();
  MultiViewLossOptions o;
  o.free_bits_per_dim = 0;
  elbo_loss(*model, 0, frames, actions, o).total.backward();
  REQUIRE(sum_abs_grad(variance_params) > 0);

  model->zero_grad();
  for (auto& p : model->parameters()) p.mutable_grad() = torch::Tensor();
  prediction_loss(*model, 0, frames, actions, o).total.backward();  // latent form, the default
  REQUIRE(sum_abs_grad(variance_params) == 0);
  REQUIRE(sum_abs_grad(model->memory->head->mean->parameters()) > 0);
}

TEST_CASE("elbo: on linear-Gaussian data the memory's one-step variance matches the true noise", "[elbo]") {
  // x' = 0.9 x + 0.5 a + N(0, 0.3^2), observed with noise 0.1; the model
  // space divides by 0.1, so the decoder's unit variance is the true
  // observation noise. The next observation's predicted std (the decoder's
  // slope times the memory's std, plus the decoder's own noise, back in raw
  // units) must match the true one-step predictive std given the history:
  // sqrt(0.81 P + 0.3^2 + 0.1^2) = 0.328, P = 0.00907 the steady-state
  // Kalman variance of x. The ELBO's KL also makes the memory's variance
  // calibrated: it equals the mean squared gap between predicted and
  // posterior means plus the posterior's variance. The authors' form never
  // trains the variance, so it is not.
  struct Fit {
    double predictive_std, prior_var, calibrated_var;
  };
  auto fit = [](MultiViewLearnerOptions::Objective objective) {
    torch::manual_seed(5);
    MultiViewModel model = vector_model({1}, 1, 1, false, {});
    train_on_linear_gaussian(model, objective, 2500, 8, 0.3, 0.1, 0.1);
    torch::NoGradGuard no_grad;
    auto [f, a] = linear_gaussian(512, 8, 0.3, 0.1, 0.1);
    const SequencePass pass = sequence_pass(*model, 0, f, a);
    // The decoder is affine: its slope maps latent std to observation std.
    const double slope = model->decode(0, torch::ones({1, 1})).item<double>() -
                         model->decode(0, torch::zeros({1, 1})).item<double>();
    const double prior_var = pass.prior_log_std.exp().pow(2).mean().item<double>();
    const auto post = pass.post_mean.narrow(1, 1, 7);
    const double calibrated = ((pass.prior_mean - post).pow(2) + pass.post_log_std.narrow(1, 1, 7).exp().pow(2))
                                  .mean()
                                  .item<double>();
    return Fit{std::sqrt(slope * slope * prior_var + 1.0) * 0.1, prior_var, calibrated};
  };
  const Fit elbo = fit(MultiViewLearnerOptions::Objective::kElbo);
  CAPTURE(elbo.predictive_std, elbo.prior_var, elbo.calibrated_var);
  REQUIRE(elbo.predictive_std == Approx(0.328).epsilon(0.15));
  REQUIRE(elbo.prior_var == Approx(elbo.calibrated_var).epsilon(0.15));
  const Fit authors = fit(MultiViewLearnerOptions::Objective::kAuthors);
  CAPTURE(authors.predictive_std, authors.prior_var, authors.calibrated_var);
  REQUIRE(std::abs(authors.prior_var / authors.calibrated_var - 1.0) > 0.5);
}

TEST_CASE("elbo: open-loop predictions at depth 1 are the one-step prior, deeper ones roll on the means", "[elbo]") {
  torch::manual_seed(6);
  MultiViewModel model = vector_model({1}, 2, 1);
  auto [frames, actions] = linear_gaussian(3, 6, 0.1, 0.1, 1.0);
  const SequencePass pass = sequence_pass(*model, 0, frames, actions);
  const auto depths = open_loop_predictions(*model, pass, actions, 3);
  REQUIRE(depths.size() == 3);
  REQUIRE(torch::equal(depths[0].mean, pass.prior_mean));
  REQUIRE(depths[1].mean.size(1) == 4);
  REQUIRE(depths[2].mean.size(1) == 3);
  // Depth 2 of frame 3 (0-based): from the teacher-forced state after frame
  // 1, one step on the predicted mean of frame 2 and the action there.
  MemoryState s{pass.h.select(1, 1), pass.c.select(1, 1)};
  const auto manual = model->memory->step(pass.prior_mean.select(1, 1), actions.select(1, 2), s);
  REQUIRE(torch::allclose(depths[1].mean.select(1, 1), manual.mean, 1e-5, 1e-6));
  // Depth 3 of frame 5 from the state after frame 2.
  MemoryState s3{pass.h.select(1, 2), pass.c.select(1, 2)};
  auto m2 = model->memory->step(pass.prior_mean.select(1, 2), actions.select(1, 3), s3).mean;
  auto m3 = model->memory->step(m2, actions.select(1, 4), s3).mean;
  REQUIRE(torch::allclose(depths[2].mean.select(1, 2), m3, 1e-5, 1e-6));
  // A horizon beyond the window is capped.
  REQUIRE(open_loop_predictions(*model, pass, actions, 50).size() == 5);

  // The losses at horizon 1 are the one-step losses.
  MultiViewLossOptions o;
  o.free_bits_per_dim = 0;
  o.open_loop_horizon = 1;
  torch::manual_seed(12);
  const double one = elbo_loss(*model, 0, frames, actions, o).kl.item<double>();
  torch::manual_seed(12);
  const SequencePass p2 = sequence_pass(*model, 0, frames, actions);
  const DiagGaussian first(p2.post_mean.select(1, 0), p2.post_log_std.select(1, 0));
  const DiagGaussian rest(p2.post_mean.narrow(1, 1, 5), p2.post_log_std.narrow(1, 1, 5));
  REQUIRE(one == Approx((kl_to_standard_normal(first).sum() +
                         rest.kl(DiagGaussian(p2.prior_mean, p2.prior_log_std)).sum()).item<double>() / 18.0)
                     .epsilon(1e-5));
  // Latent form: horizon 1 is the one-step distance of the teacher-forced pass.
  o.open_loop_horizon = 2;
  torch::manual_seed(13);
  const double two = prediction_loss(*model, 0, frames, actions, o).total.item<double>();
  torch::manual_seed(13);
  const SequencePass p3 = sequence_pass(*model, 0, frames, actions);
  const auto d3 = open_loop_predictions(*model, p3, actions, 2);
  const double d1 = (d3[0].mean - p3.post_mean.narrow(1, 1, 5)).pow(2).sum(-1).mean().item<double>();
  const double d2 = (d3[1].mean - p3.post_mean.narrow(1, 2, 4)).pow(2).sum(-1).mean().item<double>();
  REQUIRE(two == Approx((d1 + d2) / 2).epsilon(1e-5));
}

TEST_CASE("elbo: the filtering posterior starts as q(s | o) and reduces the latent error on a noisy view",
          "[elbo]") {
  torch::manual_seed(7);
  {
    MultiViewModel filtered = vector_model({1}, 1, 1, true);
    const DiagGaussian q(torch::randn({4, 1}), torch::randn({4, 1}));
    const DiagGaussian f = filtered->posterior(q, torch::randn({4, 16}));
    REQUIRE(torch::equal(f.mean, q.mean));
    REQUIRE(torch::equal(f.log_std, q.log_std));
    MVRL_REQUIRE_THROWS_CONTAINING(filtered->posterior(q, torch::randn({4, 3})), "expected memory states [4, 16]");
  }
  // A slowly moving state seen through heavy noise: x' = 0.9 x + 0.5 a + N(0, 0.1^2),
  // o = x + N(0, 0.5^2). A posterior that reads the history can average the
  // noise out; q(s | o) cannot. Error: RMSE of the best linear read-out of x
  // from the posterior mean, on held-out sequences.
  auto latent_rmse = [](bool filtering) {
    torch::manual_seed(8);
    MultiViewModel model = vector_model({1}, 1, 1, filtering);
    train_on_linear_gaussian(model, MultiViewLearnerOptions::Objective::kElbo, 800, 10, 0.1, 0.5, 0.5);
    torch::NoGradGuard no_grad;
    torch::Tensor truth;
    auto [f, a] = linear_gaussian(256, 10, 0.1, 0.5, 0.5, &truth);
    const SequencePass pass = sequence_pass(*model, 0, f, a);
    // Frames 3.. (the filter has history there); least squares x ~ w mu + c.
    const auto mu = pass.post_mean.narrow(1, 3, 7).reshape({-1, 1});
    const auto x = truth.narrow(1, 3, 7).reshape({-1, 1});
    const auto design = torch::cat({mu, torch::ones_like(mu)}, 1);
    const auto coef = std::get<0>(torch::linalg_lstsq(design, x));
    return (design.matmul(coef) - x).pow(2).mean().sqrt().item<double>();
  };
  const double plain = latent_rmse(false), filtered = latent_rmse(true);
  CAPTURE(plain, filtered);
  REQUIRE(filtered < 0.8 * plain);
}

TEST_CASE("elbo: L_H windows hold frames the two views observed together", "[elbo]") {
  // Frames encode (episode, step); episodes 0-2 hold both views, 3-5 only view 0 (agent data).
  EpisodeBuffer buffer({2, 3}, /*discrete=*/true, 2);
  for (int id = 0; id < 6; ++id) {
    Episode e;
    const int64_t len = 10 + id;
    const auto t = torch::arange(len + 1, torch::kFloat32).unsqueeze(1);
    const auto idc = torch::full({len + 1, 1}, static_cast<float>(id));
    e.frames = {torch::cat({idc, t}, 1), id < 3 ? torch::cat({idc, t, -t}, 1) : torch::Tensor()};
    e.actions = torch::zeros({len}, torch::kInt64);
    buffer.add(std::move(e));
  }
  torch::manual_seed(9);
  auto [f0, f1] = buffer.sample_corresponding_windows(64, 4, 0, 1);
  REQUIRE(f0.sizes() == c10::IntArrayRef({64, 5, 2}));
  REQUIRE(f1.sizes() == c10::IntArrayRef({64, 5, 3}));
  REQUIRE(torch::equal(f0, f1.narrow(2, 0, 2)));  // same episode, same steps
  REQUIRE(f0.select(2, 0).max().item<float>() <= 2.0f);  // never the view-0-only episodes
  // Consecutive steps inside one window.
  REQUIRE(torch::equal(f0.select(2, 1).diff(1, 1), torch::ones({64, 4})));
  // No episode this long holds both views.
  REQUIRE_FALSE(buffer.sample_corresponding_windows(4, 13, 0, 1).first.defined());

  // The learner's L_H reads the joint windows where a batch has them: its
  // value is alignment_loss on their encodings (the reference is view 0 as
  // it was when the learner was built), not on the training windows.
  torch::manual_seed(10);
  MultiViewModel model = vector_model({2, 3}, 2, 1);
  MultiViewLearner learner(model, MultiViewLearnerOptions{});
  auto [a0, a1] = linear_gaussian(4, 5, 0.1, 0.1, 1.0);
  (void)a1;
  const auto j0 = torch::randn({4, 5, 2}), j1 = torch::randn({4, 5, 3});
  double expected = 0;
  {
    torch::NoGradGuard no_grad;
    expected = alignment_loss(model->encode(1, j1.reshape({20, 3})), model->encode(0, j0.reshape({20, 2})), 1.0, 0.1)
                   .item<double>();
  }
  MultiViewBatch batch{{torch::randn({4, 5, 2}), torch::randn({4, 5, 3})}, {a0, a0}};
  batch.joint_view0 = {torch::Tensor(), j0};
  batch.joint_view = {torch::Tensor(), j1};
  REQUIRE(learner.reconstruction_update(batch).at("L_H/view1") == Approx(expected).epsilon(1e-5));
  batch.joint_view0 = {torch::Tensor(), torch::zeros({4, 6, 2})};
  MVRL_REQUIRE_THROWS_CONTAINING(learner.reconstruction_update(batch), "need view-0 windows of the same [B, L+1]");
}
