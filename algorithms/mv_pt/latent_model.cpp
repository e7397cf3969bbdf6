#include "algorithms/mv_pt/latent_model.h"

#include <stdexcept>

#include "algorithms/gradient_step.h"
#include "algorithms/policy_export.h"
#include "core/distributed.h"
#include "core/progress.h"
#include "models/mlp_vae.h"


namespace mvrl {

LatentModelOptions read_latent_model_options(ConfigReader& c) {
  LatentModelOptions o;
  o.latent_dim = c.integer("latent_dim", o.latent_dim, Range::closed(1, 1024));
  o.memory_hidden = c.integer("memory_hidden", o.memory_hidden, Range::closed(1, 4096));
  o.hidden = c.integers("hidden", o.hidden, Range::closed(1, 4096));
  o.decoder_std = c.number("decoder_std", o.decoder_std, Range::positive());
  o.correspondence_updates = c.integer("correspondence_updates", 0, Range::at_least(0));
  o.correspondence_lr = c.number("correspondence_lr", o.correspondence_lr, Range::positive());
  o.alignment_frames = c.string("alignment_frames", "corresponding", {"corresponding", "independent"}) ==
                               "independent"
                           ? LatentModelOptions::AlignmentFrames::kIndependent
                           : LatentModelOptions::AlignmentFrames::kCorresponding;
  o.filtering_posterior = c.boolean("filtering_posterior", o.filtering_posterior);
  o.memory_residual = c.boolean("memory_residual", o.memory_residual);
  o.fused_memory = c.boolean("fused_memory", o.fused_memory);
  auto l = c.object_or_empty("learner");
  o.learner = read_learner_options(l);
  l.finish();
  if (o.filtering_posterior && o.learner.objective != MultiViewLearnerOptions::Objective::kElbo)
    c.fail("filtering_posterior", "needs learner.objective \"elbo\" (the authors' losses encode frames one by one)");
  return o;
}

LatentModel::LatentModel(const LatentModelOptions& options, const std::vector<Space>& view_spaces,
                         const Space& action_space)
    : options_(options) {
  std::vector<ViewSpec> specs;
  for (const auto& s : view_spaces) {
    specs.push_back(ViewSpec::vector_view(s.flat_size(), options.hidden));
    mean_.push_back(torch::zeros({s.flat_size()}));
    std_.push_back(torch::ones({s.flat_size()}));
  }
  model_ = MultiViewModel(MultiViewModelOptions(specs, action_space.dim(), action_space.is_discrete())
                              .latent_dim(options.latent_dim)
                              .memory_hidden(options.memory_hidden)
                              .filtering_posterior(options.filtering_posterior)
                              .memory_residual(options.memory_residual)
                              .fused_memory(options.fused_memory));
  learner_ = std::make_unique<MultiViewLearner>(model_, options.learner);
  for (int64_t v = 1; v < num_views(); ++v)
    for (const auto& p : model_->view_module(v)->parameters()) correspondence_params_.push_back(p);
  if (!correspondence_params_.empty())
    correspondence_ = std::make_unique<torch::optim::Adam>(correspondence_params_,
                                                           torch::optim::AdamOptions(options.correspondence_lr));
}

void LatentModel::set_data_parallel(std::shared_ptr<DataParallelGroup> group) {
  group_ = group && group->world_size() > 1 ? std::move(group) : nullptr;
  if (group_ && options_.learner.batch % group_->world_size() != 0)
    throw ConfigError("model.learner.batch: " + std::to_string(options_.learner.batch) + " does not split over WORLD_SIZE=" +
                      std::to_string(group_->world_size()) + " data-parallel ranks");
  learner_->set_data_parallel(group_);
}

void LatentModel::set_scaling(const EpisodeBuffer& buffer) {
  if (group_) {
    // Every rank's frames pooled: counts, sums and sums of squares in float64, one all-reduce per view.
    for (int64_t v = 0; v < num_views(); ++v) {
      const int64_t d = mean_[static_cast<size_t>(v)].size(0);
      torch::Tensor stats = torch::zeros({1 + 2 * d}, torch::kFloat64);
      for (const auto& e : buffer.episodes()) {
        const torch::Tensor& f = e.frames[static_cast<size_t>(v)];
        if (!f.defined()) continue;
        const torch::Tensor x = f.reshape({f.size(0), d}).to(torch::kFloat64);
        stats[0] += static_cast<double>(x.size(0));
        stats.narrow(0, 1, d) += x.sum(0);
        stats.narrow(0, 1 + d, d) += x.pow(2).sum(0);
      }
      group_->all_reduce_sum(stats, "the frames' statistics for the model's scaling");
      const double n = stats[0].item<double>();
      if (n == 0) continue;
      const torch::Tensor mean = stats.narrow(0, 1, d) / n;
      const torch::Tensor sd = (stats.narrow(0, 1 + d, d) / n - mean.pow(2)).clamp_min(0).sqrt().to(torch::kFloat32);
      mean_[static_cast<size_t>(v)] = mean.to(torch::kFloat32);
      std_[static_cast<size_t>(v)] = torch::where(sd > 1e-6, sd, torch::ones_like(sd));
    }
    return;
  }
  for (int64_t v = 0; v < num_views(); ++v) {
    std::vector<torch::Tensor> all;
    for (const auto& e : buffer.episodes())
      if (e.frames[static_cast<size_t>(v)].defined()) all.push_back(e.frames[static_cast<size_t>(v)]);
    if (all.empty()) continue;
    const torch::Tensor x = torch::cat(all);
    mean_[static_cast<size_t>(v)] = x.mean(0);
    // Constant elements (the noisy view's dummy dimensions when noise is off) keep unit scale.
    const torch::Tensor sd = (x - mean_[static_cast<size_t>(v)]).pow(2).mean(0).sqrt();
    std_[static_cast<size_t>(v)] = torch::where(sd > 1e-6, sd, torch::ones_like(sd));
  }
}

torch::Tensor LatentModel::scale(int64_t view, const torch::Tensor& obs) const {
  const auto v = static_cast<size_t>(view);
  return (obs - mean_[v]) / (std_[v] * options_.decoder_std);
}

torch::Tensor LatentModel::unscale(int64_t view, const torch::Tensor& x) const {
  const auto v = static_cast<size_t>(view);
  return x * (std_[v] * options_.decoder_std) + mean_[v];
}

torch::Tensor LatentModel::infer(int64_t view, const torch::Tensor& obs, bool sample,
                                 const torch::Tensor& memory_h) const {
  torch::NoGradGuard no_grad;
  DiagGaussian q = model_->encode(view, scale(view, obs.reshape({obs.size(0), -1})));
  if (model_->filtering())
    q = model_->posterior(q, memory_h.defined() ? memory_h
                                                : torch::zeros({obs.size(0), options_.memory_hidden}, q.mean.options()));
  return sample ? q.sample() : q.mean;
}

std::string LatentModel::to_script(PolicyScript& s, int64_t preferred, const std::vector<std::string>& views) const {
  // The filtering posterior reads the memory's h_{t-1}: the memory's (h, c)
  // become the script's state, stepped on the posterior mean and the action
  // once the policy has chosen it (LatentTracker::advance).
  MultiViewModelImpl& m = *model_.ptr();
  int h_slot = -1, c_slot = -1;
  if (filtering()) {
    h_slot = s.add_state(options_.memory_hidden);
    c_slot = s.add_state(options_.memory_hidden);
  }
  const int64_t k = latent_dim();
  if (static_cast<int64_t>(views.size()) != num_views())
    throw std::logic_error("LatentModel::to_script: " + std::to_string(views.size()) + " view inputs for " +
                           std::to_string(num_views()) + " views");
  std::vector<std::string> latents;
  for (int64_t v = 0; v < num_views(); ++v) {
    // Every view is an MLP VAE on the flat frame, image views included (the constructor's ViewSpec::vector_view).
    auto* vae = dynamic_cast<MlpVAEImpl*>(&model_->view_model(v));
    if (!vae) throw std::logic_error("LatentModel::to_script: view " + std::to_string(v) + " is not an MLP VAE");
    const std::string tag = "view" + std::to_string(v);
    // scale(): (obs - mean) / (std * decoder_std), the denominator formed as there.
    const std::string mean = s.tensor(tag + "_mean", mean_[static_cast<size_t>(v)]);
    const std::string denom = s.tensor(tag + "_scale", std_[static_cast<size_t>(v)] * options_.decoder_std);
    const std::string x = s.let("x", "(" + views[static_cast<size_t>(v)] + " - " + mean + ") / " + denom);
    const std::string features = s.mlp(tag + "_encoder", *vae->encoder, x);
    std::string z = s.linear(tag + "_posterior_mean", *vae->posterior->mean, features);
    if (filtering()) {
      // MultiViewModel::posterior: the filter corrects q(s | o) from [mean, log_std, h].
      GaussianHeadImpl& head = *vae->posterior;
      const std::string log_std = s.let(
          "log_std", "torch.clamp(" + s.linear(tag + "_posterior_log_std", *head.log_std_layer, features) + ", " +
                         script_number(head.options.min_log_std()) + ", " + script_number(head.options.max_log_std()) + ")");
      const std::string delta =
          s.mlp(tag + "_filter", *m.filter, s.let("x", "torch.cat([" + z + ", " + log_std + ", " + s.state_in(h_slot) + "], -1)"));
      z = s.let("z", z + " + " + delta + ".narrow(-1, 0, " + std::to_string(k) + ")");
    }
    latents.push_back(z);
  }
  // inferring_view() in "all" mode, from the presence mask.
  const std::string p = std::to_string(preferred);
  const std::string first = s.let("first", "torch.argmax(present.long(), 1)");
  const std::string which = s.let(
      "which", "torch.where(present[:, " + p + "] > 0, torch.full_like(" + first + ", " + p + "), " + first + ")");
  const std::string chosen = s.let("which", "torch.where((present > 0).any(1), " + which + ", torch.full_like(" + which +
                                                ", " + p + "))");
  std::string stacked;
  for (const auto& l : latents) stacked += (stacked.empty() ? "" : ", ") + l;
  const std::string z = s.let("z", "torch.stack([" + stacked + "], 1)[torch.arange(n), " + chosen + "]");
  if (filtering()) {
    LatentMemoryImpl& memory = *m.memory;
    const int64_t actions = memory.options.action_dim();
    const bool discrete = memory.options.discrete();
    s.on_action([&memory, z, h_slot, c_slot, actions, discrete](PolicyScript& s, const std::string& action) {
      // LatentMemory::step's input [s, a], a one-hot where discrete.
      const std::string a = discrete ? "torch.one_hot(" + action + ".long(), " + std::to_string(actions) + ").float()"
                                     : action + ".float()";
      auto params = memory.lstm->named_parameters();
      const auto [h2, c2] = s.lstm_cell("memory_lstm", params["weight_ih_l0"], params["weight_hh_l0"],
                                        params["bias_ih_l0"], params["bias_hh_l0"], s.let("x", "torch.cat([" + z + ", " + a + "], 1)"),
                                        s.state_in(h_slot), s.state_in(c_slot));
      s.set_state_out(h_slot, h2);
      s.set_state_out(c_slot, c2);
    });
  }
  return z;
}

torch::Tensor LatentModel::inferring_view(const VecObs& obs, int64_t preferred) const {
  const int64_t n = obs.present.size(0);
  const torch::Tensor present = obs.present.to(torch::kBool);
  // First present view per row (argmax of the first true), the preferred one where present.
  const torch::Tensor first = present.to(torch::kInt64).argmax(1);
  torch::Tensor all_mode = torch::where(present.select(1, preferred), torch::full({n}, preferred, torch::kInt64), first);
  all_mode = torch::where(present.any(1), all_mode, torch::full({n}, preferred, torch::kInt64));
  return torch::where(obs.active >= 0, obs.active, all_mode);
}

DiagGaussian LatentModel::posterior(const VecObs& obs, int64_t preferred, const torch::Tensor& memory_h) const {
  torch::NoGradGuard no_grad;
  const torch::Tensor which = inferring_view(obs, preferred);
  const int64_t n = which.size(0), k = latent_dim();
  torch::Tensor mean = torch::zeros({n, k}), log_std = torch::zeros({n, k});
  for (int64_t v = 0; v < num_views(); ++v) {
    const torch::Tensor rows = (which == v).nonzero().reshape({-1});
    if (rows.numel() == 0) continue;
    const torch::Tensor x = obs.views[static_cast<size_t>(v)].reshape({n, -1}).index_select(0, rows);
    DiagGaussian q = model_->encode(v, scale(v, x));
    if (model_->filtering())
      q = model_->posterior(q, memory_h.defined() ? memory_h.index_select(0, rows)
                                                  : torch::zeros({rows.size(0), options_.memory_hidden}));
    mean.index_copy_(0, rows, q.mean);
    log_std.index_copy_(0, rows, q.log_std);
  }
  return DiagGaussian(mean, log_std);
}

torch::Tensor LatentModel::infer(const VecObs& obs, int64_t preferred, bool sample,
                                 const torch::Tensor& memory_h) const {
  const DiagGaussian q = posterior(obs, preferred, memory_h);
  return sample ? q.sample() : q.mean;
}

void LatentTracker::ensure(int64_t rows) {
  if (state_.defined() && state_.h.size(0) == rows) return;
  state_ = model_.model().ptr()->memory->initial_state(rows);
  last_ = torch::zeros({rows, model_.latent_dim()});
}

torch::Tensor LatentTracker::infer(const VecObs& obs, bool sample) {
  const int64_t n = obs.present.size(0);
  ensure(n);
  if (!model_.filtering()) return model_.infer(obs, preferred_, sample);
  const DiagGaussian q = model_.posterior(obs, preferred_, state_.h);
  last_ = q.mean;
  return sample ? q.sample() : q.mean;
}

void LatentTracker::advance(const torch::Tensor& actions) {
  if (!model_.filtering()) return;
  torch::NoGradGuard no_grad;
  TORCH_CHECK(state_.defined() && actions.size(0) == last_.size(0),
              "LatentTracker::advance: expected actions for the ", last_.size(0), " rows inferred last");
  model_.model().ptr()->memory.ptr()->step(last_, actions, state_);
}

void LatentTracker::restart(const torch::Tensor& starts) {
  if (!model_.filtering()) return;
  ensure(starts.size(0));
  const torch::Tensor keep = (~starts.to(torch::kBool)).to(torch::kFloat32).unsqueeze(1);
  state_ = {state_.h * keep, state_.c * keep};
}

void LatentTracker::save(CheckpointWriter& ckpt, const std::string& prefix) const {
  if (!model_.filtering() || !state_.defined()) return;
  ckpt.add_tensor(prefix + "h", state_.h);
  ckpt.add_tensor(prefix + "c", state_.c);
  ckpt.add_tensor(prefix + "last", last_);
}

void LatentTracker::load(CheckpointReader& ckpt, const std::string& prefix) {
  if (!model_.filtering() || !ckpt.has_tensor(prefix + "h")) return;
  state_ = {ckpt.tensor(prefix + "h"), ckpt.tensor(prefix + "c")};
  last_ = ckpt.tensor(prefix + "last");
}

ModelStats LatentModel::fit(const EpisodeBuffer& buffer, int64_t iterations) {
  ModelStats mean;
  if (group_ && iterations > 0) {
    // A rank without a long enough episode of some view would throw alone and
    // leave the others waiting in a collective: all ranks agree and say so.
    const int64_t length = options_.learner.length;
    for (int64_t v = 0; v < num_views(); ++v) {
      bool have = false;
      for (const auto& e : buffer.episodes())
        have = have || (e.frames[static_cast<size_t>(v)].defined() && e.length() >= length);
      if (group_->any(!have, "whether every rank has data for each view"))
        throw std::runtime_error("multi-view model: view " + std::to_string(v) + " has no episode of " +
                                 std::to_string(length) + " transitions or more on some data-parallel rank "
                                 "(each rank holds its share of the random rollouts; lower learner.length or "
                                 "gather more)");
    }
  }
  // Data-parallel: each rank draws its share of every minibatch from its own data (averaged gradients: the pooled batch).
  const int64_t world = group_ ? group_->world_size() : 1;
  const MultiViewSource source = [&](int64_t full_batch, int64_t length) {
    const int64_t batch = full_batch / world;
    const SequenceBatch b = buffer.sample(batch, length);
    MultiViewBatch out;
    for (int64_t v = 0; v < num_views(); ++v) {
      const auto& f = b.frames[static_cast<size_t>(v)];
      if (!f.defined())
        throw std::runtime_error("multi-view model: view " + std::to_string(v) + " has no episode of " +
                                 std::to_string(length) + " transitions or more to train on (lower learner.length)");
      out.frames.push_back(scale(v, f));
      out.actions.push_back(b.actions[static_cast<size_t>(v)]);
    }
    if (options_.alignment_frames == LatentModelOptions::AlignmentFrames::kCorresponding) {
      out.joint_view0.resize(static_cast<size_t>(num_views()));
      out.joint_view.resize(static_cast<size_t>(num_views()));
      for (int64_t v = 1; v < num_views(); ++v) {
        auto [f0, fv] = buffer.sample_corresponding_windows(batch, length, 0, v);
        if (!f0.defined()) continue;  // no joint data: L_H falls back to the training windows
        out.joint_view0[static_cast<size_t>(v)] = scale(0, f0);
        out.joint_view[static_cast<size_t>(v)] = scale(v, fv);
      }
    }
    return out;
  };
  for (int64_t i = 0; i < iterations; ++i) {
    Progress::report_activity("model fit " + std::to_string(i) + "/" + std::to_string(iterations));
    for (const auto& [k, v] : learner_->iteration(source)) mean[k] += v / static_cast<double>(iterations);
    const CorrespondenceStats c = correspond(buffer, options_.correspondence_updates);
    if (c.updates > 0) mean["L_c"] += c.loss / static_cast<double>(iterations);
  }
  return mean;
}

LatentModel::CorrespondenceStats LatentModel::correspond(const EpisodeBuffer& buffer, int64_t updates) {
  double total = 0;
  int64_t done = 0;
  for (int64_t u = 0; u < updates && correspondence_; ++u) {
    torch::Tensor loss = torch::zeros({});
    for (int64_t v = 1; v < num_views(); ++v) {
      auto [x0, xv] = buffer.sample_corresponding(
          options_.learner.batch / (group_ ? group_->world_size() : 1) * options_.learner.length, 0, v);
      // Data-parallel: a term only where every rank has frames for it (the averaged gradients must match).
      const bool have = x0.defined();
      if (group_ ? group_->any(!have, "whether a rank lacks corresponding frames") : !have) continue;
      const torch::Tensor mu = model_->encode(v, scale(v, xv)).mean;
      loss = loss + (mu - infer(0, x0)).pow(2).sum(-1).mean();
    }
    if (!loss.requires_grad()) break;
    total += loss.item<double>();
    ++done;
    gradient_step(*correspondence_, loss, correspondence_params_, GradientClip{}, group_.get());
  }
  return {done ? total / static_cast<double>(updates) : 0.0, done};
}

LatentModel::OpenLoopError LatentModel::open_loop_error(const EpisodeBuffer& buffer, int64_t view, int64_t horizon,
                                                        int64_t batch) {
  torch::NoGradGuard no_grad;
  const SequenceBatch b = buffer.sample(batch, horizon);
  const torch::Tensor& frames = b.frames[static_cast<size_t>(view)];
  if (!frames.defined()) return {};
  const torch::Tensor& actions = b.actions[static_cast<size_t>(view)];
  auto rmse = [](const torch::Tensor& a, const torch::Tensor& b) { return (a - b).pow(2).mean(0).sqrt(); };
  const torch::Tensor first = frames.select(1, 0);
  torch::Tensor z = infer(view, first);
  OpenLoopError e;
  e.reconstruction = rmse(unscale(view, model_->reconstruct(view, z)), first);
  MemoryState m = model_->memory->initial_state(frames.size(0));
  std::vector<torch::Tensor> model_rows, hold_rows;
  for (int64_t t = 0; t < horizon; ++t) {
    z = model_->memory->step(z, actions.select(1, t), m).mean;
    const torch::Tensor truth = frames.select(1, t + 1);
    model_rows.push_back(rmse(unscale(view, model_->reconstruct(view, z)), truth));
    hold_rows.push_back(rmse(first, truth));
  }
  e.model = torch::stack(model_rows);
  e.hold = torch::stack(hold_rows);
  return e;
}

void LatentModel::save(CheckpointWriter& ckpt, const std::string& prefix) const {
  learner_->save(ckpt, prefix + "learner");
  if (correspondence_) ckpt.add_optimizer(prefix + "correspondence", *correspondence_);
  for (size_t v = 0; v < mean_.size(); ++v) {
    ckpt.add_tensor(prefix + "mean." + std::to_string(v), mean_[v]);
    ckpt.add_tensor(prefix + "std." + std::to_string(v), std_[v]);
  }
}

void LatentModel::load(CheckpointReader& ckpt, const std::string& prefix) {
  learner_->load(ckpt, prefix + "learner");
  if (correspondence_) ckpt.load_optimizer(prefix + "correspondence", *correspondence_);
  for (size_t v = 0; v < mean_.size(); ++v) {
    mean_[v] = ckpt.tensor(prefix + "mean." + std::to_string(v));
    std_[v] = ckpt.tensor(prefix + "std." + std::to_string(v));
  }
}

}  // namespace mvrl
