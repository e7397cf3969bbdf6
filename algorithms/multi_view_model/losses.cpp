#include "algorithms/multi_view_model/losses.h"

namespace mvrl {

namespace {

constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)

torch::Tensor sum_after_first(const torch::Tensor& x) { return x.reshape({x.size(0), -1}).sum(1); }

// [lead..., shape...] -> [N, shape...], checking the trailing shape.
torch::Tensor flatten_leading(const torch::Tensor& obs, const std::vector<int64_t>& shape, const char* what) {
  const int64_t n_shape = static_cast<int64_t>(shape.size());
  bool ok = obs.dim() > n_shape;
  for (int64_t i = 0; ok && i < n_shape; ++i) ok = obs.size(obs.dim() - n_shape + i) == shape[i];
  TORCH_CHECK(ok, what, ": expected observations [..., ", c10::IntArrayRef(shape), "], got ", obs.sizes());
  std::vector<int64_t> flat{-1};
  flat.insert(flat.end(), shape.begin(), shape.end());
  return obs.reshape(flat);
}

void check_sequence(const torch::Tensor& frames, const torch::Tensor& actions, const char* what) {
  TORCH_CHECK(frames.dim() >= 3 && frames.size(1) >= 2, what, ": expected frames [B, L+1, ...] with L >= 1, got ",
              frames.sizes());
  TORCH_CHECK(actions.dim() >= 2 && actions.size(0) == frames.size(0) && actions.size(1) == frames.size(1) - 1,
              what, ": expected actions [B, L, ...] = [", frames.size(0), ", ", frames.size(1) - 1, ", ...], got ",
              actions.sizes());
}

// Posterior of every frame of a [B, T, ...] sequence, as [B, T, K].
DiagGaussian encode_sequence(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& frames) {
  const auto& shape = model.view_model(view).observation_shape();
  const auto q = model.encode(view, flatten_leading(frames, shape, "encode_sequence"));
  const int64_t b = frames.size(0), t = frames.size(1), k = model.latent_dim();
  return DiagGaussian(q.mean.view({b, t, k}), q.log_std.reshape({b, t, k}));
}

// ||a - b||^2 per sample, averaged over samples.
torch::Tensor mean_squared_distance(const torch::Tensor& a, const torch::Tensor& b) {
  const auto diff = a - b;
  return sum_after_first(diff * diff).mean();
}

}  // namespace

torch::Tensor kl_to_standard_normal(const DiagGaussian& q) {
  // 0.5 * (mu^2 + sigma^2 - 1 - log sigma^2) per dimension.
  return (0.5 * (q.mean * q.mean + torch::exp(2 * q.log_std) - 1.0) - q.log_std).sum(-1);
}

torch::Tensor free_bits(const torch::Tensor& kl, double floor) { return torch::clamp_min(kl, floor); }

torch::Tensor gaussian_log_likelihood(const torch::Tensor& x, const torch::Tensor& mean, const torch::Tensor& log_std) {
  const auto s = log_std.expand_as(mean);
  const auto z = (x - mean) * torch::exp(-s);
  return sum_after_first(-0.5 * z * z - s - 0.5 * kLog2Pi);
}

torch::Tensor bernoulli_log_likelihood(const torch::Tensor& logits, const torch::Tensor& x) {
  TORCH_CHECK(logits.sizes() == x.sizes(), "bernoulli_log_likelihood: logits ", logits.sizes(),
              " and targets ", x.sizes(), " differ in shape");
  // The numerically stable form of x log sigmoid(l) + (1 - x) log(1 - sigmoid(l)).
  return -sum_after_first(torch::binary_cross_entropy_with_logits(logits, x, {}, {}, at::Reduction::None));
}

torch::Tensor observation_nll(ObservationLikelihood likelihood, const torch::Tensor& decoded,
                              const torch::Tensor& target) {
  TORCH_CHECK(decoded.sizes() == target.sizes(), "observation_nll: decoded ", decoded.sizes(), " and target ",
              target.sizes(), " differ in shape");
  if (likelihood == ObservationLikelihood::kBernoulli) return -bernoulli_log_likelihood(decoded, target);
  return -gaussian_log_likelihood(target, decoded, torch::zeros({1}, decoded.options()));
}

ReconstructionLoss reconstruction_loss(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& obs,
                                       const MultiViewLossOptions& options) {
  ViewModel& vm = model.view_model(view);
  const auto x = flatten_leading(obs, vm.observation_shape(), "reconstruction_loss");
  const auto q = vm.encode(x);
  const auto nll = observation_nll(vm.likelihood(), vm.decode(reparameterise(q)), x).mean();
  const auto kl = free_bits(kl_to_standard_normal(q), options.free_bits_per_dim * model.latent_dim()).mean();
  return {nll + kl, nll, kl, q.mean, q.log_std};
}

namespace {

// Latent-form L_p over depths 1..H of open-loop predictions, averaged.
PredictionLoss open_loop_latent_loss(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& frames,
                                     const torch::Tensor& actions, const MultiViewLossOptions& options) {
  const SequencePass pass = sequence_pass(model, view, frames, actions);
  const auto depths = open_loop_predictions(model, pass, actions, options.open_loop_horizon);
  const int64_t t_len = frames.size(1);
  torch::Tensor sum;
  for (const DiagGaussian& p : depths) {
    const int64_t n = p.mean.size(1);
    auto target = pass.post_mean.narrow(1, t_len - n, n);
    if (options.detach_latent_target) target = target.detach();
    const auto diff = p.mean - target;
    const auto d = (diff * diff).sum(-1).mean();
    sum = sum.defined() ? sum + d : d;
  }
  PredictionLoss loss;
  loss.distance = sum / static_cast<double>(depths.size());
  loss.total = loss.distance;
  return loss;
}

}  // namespace

PredictionLoss prediction_loss(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& frames,
                               const torch::Tensor& actions, const MultiViewLossOptions& options) {
  check_sequence(frames, actions, "prediction_loss");
  TORCH_CHECK(options.open_loop_horizon >= 1, "prediction_loss: open_loop_horizon must be >= 1");
  if (options.prediction_form == PredictionLossForm::kLatent && options.open_loop_horizon > 1)
    return open_loop_latent_loss(model, view, frames, actions, options);
  const int64_t length = frames.size(1) - 1;
  const auto q = encode_sequence(model, view, frames);  // [B, L+1, K]
  const auto inputs = reparameterise(DiagGaussian(q.mean.narrow(1, 0, length), q.log_std.narrow(1, 0, length)));
  MemoryState state;
  const auto predicted = model.memory.ptr()->forward_sequence(inputs, actions, state);  // s_1..s_L, [B, L, K]
  PredictionLoss loss;
  if (options.prediction_form == PredictionLossForm::kLatent) {
    auto target = q.mean.narrow(1, 1, length);
    if (options.detach_latent_target) target = target.detach();
    const auto diff = predicted.mean - target;
    loss.distance = (diff * diff).sum(-1).mean();
    loss.total = loss.distance;
    return loss;
  }
  ViewModel& vm = model.view_model(view);
  const int64_t k = model.latent_dim();
  const auto s_hat = reparameterise(predicted).reshape({-1, k});
  const auto next = flatten_leading(frames.narrow(1, 1, length), vm.observation_shape(), "prediction_loss");
  loss.nll = observation_nll(vm.likelihood(), vm.decode(s_hat), next).mean();
  const DiagGaussian flat_pred(predicted.mean.reshape({-1, k}), predicted.log_std.reshape({-1, k}));
  loss.kl = free_bits(kl_to_standard_normal(flat_pred), options.free_bits_per_dim * k).mean();
  loss.total = loss.nll + loss.kl;
  return loss;
}

SequencePass sequence_pass(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& frames,
                           const torch::Tensor& actions) {
  check_sequence(frames, actions, "sequence_pass");
  const int64_t b = frames.size(0), t_len = frames.size(1);
  const auto q_obs = encode_sequence(model, view, frames);  // [B, T, K]
  LatentMemoryImpl& memory = *model.memory.ptr();
  MemoryState state = memory.initial_state(b, frames.device());
  std::vector<torch::Tensor> means, log_stds, samples, prior_means, prior_log_stds, hs, cs;
  for (int64_t t = 0; t < t_len; ++t) {
    if (t > 0) {
      const DiagGaussian p = memory.step(samples.back(), actions.select(1, t - 1), state);
      prior_means.push_back(p.mean);
      prior_log_stds.push_back(p.log_std);
      hs.push_back(state.h);
      cs.push_back(state.c);
    }
    const DiagGaussian q =
        model.posterior(DiagGaussian(q_obs.mean.select(1, t), q_obs.log_std.select(1, t)), state.h);
    means.push_back(q.mean);
    log_stds.push_back(q.log_std);
    samples.push_back(reparameterise(q));
  }
  return {torch::stack(means, 1),       torch::stack(log_stds, 1),       torch::stack(samples, 1),
          torch::stack(prior_means, 1), torch::stack(prior_log_stds, 1), torch::stack(hs, 1),
          torch::stack(cs, 1)};
}

std::vector<DiagGaussian> open_loop_predictions(const MultiViewModelImpl& model, const SequencePass& pass,
                                                const torch::Tensor& actions, int64_t horizon) {
  TORCH_CHECK(horizon >= 1, "open_loop_predictions: horizon must be >= 1, got ", horizon);
  const int64_t b = pass.prior_mean.size(0), steps = pass.prior_mean.size(1), k = pass.prior_mean.size(2);
  const int64_t hidden = pass.h.size(2);
  std::vector<DiagGaussian> out{DiagGaussian(pass.prior_mean, pass.prior_log_std)};
  torch::Tensor mean = pass.prior_mean, h = pass.h, c = pass.c;
  LatentMemoryImpl& memory = *model.memory.ptr();
  for (int64_t d = 2; d <= std::min(horizon, steps); ++d) {
    // Row j of depth d-1 predicts frame j + d - 1 (0-based); rolled once more
    // on its own mean and the action taken there, it predicts frame j + d.
    const int64_t n = steps - d + 1;
    MemoryState state{h.narrow(1, 0, n).reshape({b * n, hidden}), c.narrow(1, 0, n).reshape({b * n, hidden})};
    torch::Tensor a = actions.narrow(1, d - 1, n);
    a = a.dim() == 2 ? a.reshape({b * n}) : a.reshape({b * n, a.size(2)});
    const DiagGaussian p = memory.step(mean.narrow(1, 0, n).reshape({b * n, k}), a, state);
    mean = p.mean.view({b, n, k});
    h = state.h.view({b, n, hidden});
    c = state.c.view({b, n, hidden});
    out.emplace_back(mean, p.log_std.reshape({b, n, k}));
  }
  return out;
}

ElboLoss elbo_loss(const MultiViewModelImpl& model, int64_t view, const torch::Tensor& frames,
                   const torch::Tensor& actions, const MultiViewLossOptions& options) {
  const SequencePass pass = sequence_pass(model, view, frames, actions);
  ViewModel& vm = model.view_model(view);
  const int64_t b = frames.size(0), t_len = frames.size(1), k = model.latent_dim();
  const double floor = options.free_bits_per_dim * static_cast<double>(k);
  ElboLoss loss;
  loss.nll = observation_nll(vm.likelihood(), vm.decode(pass.samples.reshape({b * t_len, k})),
                             flatten_leading(frames, vm.observation_shape(), "elbo_loss"))
                 .mean();
  const DiagGaussian first(pass.post_mean.select(1, 0), pass.post_log_std.select(1, 0));
  const torch::Tensor kl_first = free_bits(kl_to_standard_normal(first), floor);  // [B]
  const DiagGaussian rest(pass.post_mean.narrow(1, 1, t_len - 1), pass.post_log_std.narrow(1, 1, t_len - 1));
  const auto depths = open_loop_predictions(model, pass, actions, options.open_loop_horizon);
  // Depth 1 trains posterior and prior together; deeper depths train the
  // memory toward the posterior it will be corrected to (detached).
  torch::Tensor kl = (kl_first.sum() + free_bits(rest.kl(depths[0]), floor).sum()) / static_cast<double>(b * t_len);
  for (size_t d = 1; d < depths.size(); ++d) {
    const int64_t n = depths[d].mean.size(1);
    const DiagGaussian target(pass.post_mean.narrow(1, t_len - n, n).detach(),
                              pass.post_log_std.narrow(1, t_len - n, n).detach());
    kl = kl + target.kl(depths[d]).mean();
  }
  loss.kl = kl / static_cast<double>(depths.size());
  loss.total = loss.nll + loss.kl;
  loss.mean = pass.post_mean.reshape({b * t_len, k});
  loss.log_std = pass.post_log_std.reshape({b * t_len, k});
  return loss;
}

torch::Tensor alignment_loss(const DiagGaussian& posterior, const DiagGaussian& reference, double alpha,
                             double beta, int64_t groups) {
  TORCH_CHECK(posterior.mean.dim() == 2 && reference.mean.dim() == 2 &&
                  posterior.mean.size(1) == reference.mean.size(1),
              "alignment_loss: expected posteriors [N, K] and [M, K], got ", posterior.mean.sizes(), " and ",
              reference.mean.sizes());
  TORCH_CHECK(groups >= 1, "alignment_loss: groups must be >= 1, got ", groups);
  if (groups > 1)
    TORCH_CHECK(posterior.mean.size(0) == reference.mean.size(0) && posterior.mean.size(0) % groups == 0,
                "alignment_loss: ", groups, " groups need two posteriors of the same number of rows, a multiple of ",
                groups, "; got ", posterior.mean.size(0), " and ", reference.mean.size(0));
  const int64_t k = posterior.mean.size(1);
  // Rows are [B, groups] flattened (row = b * groups + g): one mean per group, over b.
  const auto group_mean = [&](const torch::Tensor& x) { return x.reshape({-1, groups, k}).mean(0); };
  const auto mu_gap = group_mean(posterior.mean) - group_mean(reference.mean.detach());
  // logvar = 2 log_std.
  const auto logvar_gap = 2.0 * (group_mean(posterior.log_std) - group_mean(reference.log_std.detach()));
  return (alpha * (mu_gap * mu_gap).sum(1) + beta * (logvar_gap * logvar_gap).sum(1)).mean();
}

torch::Tensor transformation_loss(const MultiViewModelImpl& model, int64_t to, const torch::Tensor& obs_view0,
                                  const torch::Tensor& obs_to) {
  torch::NoGradGuard no_grad;
  const auto x0 = flatten_leading(obs_view0, model.view_model(0).observation_shape(), "transformation_loss");
  const auto xt = flatten_leading(obs_to, model.view_model(to).observation_shape(), "transformation_loss");
  TORCH_CHECK(x0.size(0) == xt.size(0), "transformation_loss: ", x0.size(0), " view-0 observations but ",
              xt.size(0), " of view ", to);
  return mean_squared_distance(model.transfer(0, to, x0), xt);
}

torch::Tensor predicted_transformation_loss(const MultiViewModelImpl& model, int64_t to,
                                            const torch::Tensor& frames_view0, const torch::Tensor& actions,
                                            const torch::Tensor& frames_to) {
  torch::NoGradGuard no_grad;
  check_sequence(frames_view0, actions, "predicted_transformation_loss");
  TORCH_CHECK(frames_to.dim() >= 2 && frames_to.size(0) == frames_view0.size(0) &&
                  frames_to.size(1) == frames_view0.size(1),
              "predicted_transformation_loss: view ", to, " frames ", frames_to.sizes(),
              " do not match view-0 frames ", frames_view0.sizes());
  const int64_t length = frames_view0.size(1) - 1;
  const auto q = encode_sequence(model, 0, frames_view0);
  MemoryState state;
  const auto predicted = model.memory.ptr()->forward_sequence(q.mean.narrow(1, 0, length), actions, state);
  const auto rendered = model.reconstruct(to, predicted.mean.reshape({-1, model.latent_dim()}));
  const auto target =
      flatten_leading(frames_to.narrow(1, 1, length), model.view_model(to).observation_shape(),
                      "predicted_transformation_loss");
  return mean_squared_distance(rendered, target);
}

FrozenReference::FrozenReference(const torch::nn::Module& source) : copy_(source.clone()) {
  view_ = dynamic_cast<ViewModel*>(copy_.get());
  TORCH_CHECK(view_ != nullptr, "FrozenReference: the source module is not a ViewModel");
  for (auto& p : copy_->parameters()) p.set_requires_grad(false);
  copy_->eval();
}

void FrozenReference::refresh(const torch::nn::Module& source) {
  torch::NoGradGuard no_grad;
  const auto from = source.parameters();
  auto to = copy_->parameters();
  TORCH_CHECK(from.size() == to.size(), "FrozenReference::refresh: source has ", from.size(),
              " parameters, the reference ", to.size());
  for (size_t i = 0; i < to.size(); ++i) to[i].copy_(from[i]);
}

DiagGaussian FrozenReference::encode(const torch::Tensor& obs) const {
  torch::NoGradGuard no_grad;
  return view_->encode(obs);
}

}  // namespace mvrl
