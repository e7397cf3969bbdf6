#include "algorithms/ppo/ppo_agent.h"

#include <chrono>
#include <cmath>

#include "algorithms/gradient_step.h"
#include "algorithms/policy_export.h"
#include "algorithms/rl_math.h"
#include "core/device.h"
#include "core/rng.h"
#include "core/torch_generator.h"

namespace mvrl {

PpoAgent::PpoAgent(const PpoConfig& c, ObservationAdapter adapter, std::unique_ptr<VecEnv> env,
                   int64_t total_interactions, std::string tag, uint64_t seed)
    : config_(c), adapter_(std::move(adapter)), env_(std::move(env)), tag_(std::move(tag)), policy_(*this),
      generator_(make_cpu_generator(derive_seed(seed, RngStream::kAgent))) {
  const Space& as = env_->action_space();
  model_ = ActorCritic(ActorCriticOptions(adapter_.dim(), as.is_discrete() ? as.n : as.flat_size(), as.is_discrete())
                           .hidden(c.hidden)
                           .activation(c.activation)
                           .shared_trunk(c.shared_trunk)
                           .recurrent(c.recurrent)
                           .lstm_hidden(c.lstm_hidden)
                           .init_log_std(c.init_log_std)
                           .state_dependent_std(c.state_dependent_std));
  normalizer_ = ObsNormalizer(ObsNormalizerOptions(adapter_.dim()).clip(c.obs_clip));
  model_->to(runtime_device());
  normalizer_->to(runtime_device());
  optimizer_ = std::make_unique<FlatAdam>(model_->parameters(), FlatAdamOptions{c.lr, 0.9, 0.999, c.adam_eps});
  // From configs, read_ppo_config has already resolved fused_update to
  // false where the fused path does not apply; a config built in code may
  // still ask for it on a model it does not support.
  if (c.fused_update && FusedPpo::supports(*model_, c)) fused_ = std::make_unique<FusedPpo>(*model_, c);
  total_interactions_ = total_interactions;
  total_updates_ = std::max<int64_t>(1, total_interactions / interactions_per_iteration());
  obs_ = env_->reset(seed);
  starts_ = torch::ones({env_->num_envs()}, torch::kBool);
  state_ = model_->initial_state(env_->num_envs());
  if (auto group = data_parallel_group()) set_data_parallel(std::move(group), seed);
}

void PpoAgent::set_data_parallel(std::shared_ptr<DataParallelGroup> group, uint64_t seed) {
  group_ = std::move(group);
  world_ = group_ ? group_->world_size() : 1;
  optimizer_->set_data_parallel(group_);
  if (fused_) fused_->prepare_act();  // the parameters may have changed
  total_updates_ = std::max<int64_t>(1, total_interactions_ / interactions_per_iteration());
  if (!group_) return;
  // Rank r > 0 samples from a generator of its own (rank 0's is a one-process run's).
  if (group_->rank() > 0) generator_ = make_cpu_generator(derive_seed(seed, RngStream::kAgent, static_cast<uint64_t>(group_->rank())));
  obs_ = env_->reset(seed, static_cast<int64_t>(group_->rank()) * env_->num_envs());
  starts_ = torch::ones({env_->num_envs()}, torch::kBool);
  state_ = model_->initial_state(env_->num_envs());
}

void PpoAgent::update_normalizer(const torch::Tensor& x) {
  normalizer_->update(x);
  if (!group_) return;
  // [n, sum, sum of squares] of this rank's rollout so far, merged over ranks at its end.
  const torch::Tensor b = x.to(torch::kFloat64).reshape({x.size(0), -1});
  const torch::Tensor m = torch::cat({torch::full({1}, static_cast<double>(b.size(0)), torch::kFloat64),
                                      b.sum(0).cpu(), (b * b).sum(0).cpu()});
  rollout_moments_ = rollout_moments_.defined() ? rollout_moments_ + m : m;
}

void PpoAgent::merge_rollout_normalizer(const std::vector<torch::Tensor>& at_start) {
  torch::Tensor m = rollout_moments_.defined() ? rollout_moments_
                                               : torch::zeros({1 + 2 * normalizer_->options.dim()}, torch::kFloat64);
  rollout_moments_ = torch::Tensor();
  group_->all_reduce_sum(m, "the observation normaliser's rollout moments");
  // Back to the state before the rollout, then every rank's rollout as one
  // batch: the parallel-variance merge is exact, so this is the normaliser a
  // one-process run has after stepping all the ranks' envs.
  torch::NoGradGuard no_grad;
  normalizer_->mean.copy_(at_start[0]);
  normalizer_->var.copy_(at_start[1]);
  normalizer_->count.copy_(at_start[2]);
  const int64_t d = normalizer_->options.dim();
  const double n = m[0].item<double>();
  if (n <= 0) return;
  const torch::Tensor mean = m.slice(0, 1, 1 + d) / n;
  const torch::Tensor var = (m.slice(0, 1 + d, 1 + 2 * d) / n - mean * mean).clamp_min(0.0);
  const auto dev = normalizer_->mean.device();
  normalizer_->update_moments(n, mean.to(dev), var.to(dev));
}

std::vector<AdvantageNorm> PpoAgent::merged_advantage_norms(const torch::Tensor& flat_advantages,
                                                            const std::vector<torch::Tensor>& minibatch_rows) {
  std::vector<AdvantageNorm> out;
  if (!group_ || !config_.normalize_advantages) return out;
  const int64_t K = static_cast<int64_t>(minibatch_rows.size());
  torch::Tensor m = torch::zeros({K, 3}, torch::kFloat64);
  const torch::Tensor adv = flat_advantages.to(torch::kCPU, torch::kFloat64).contiguous();
  const double* a = adv.data_ptr<double>();
  double* mp = m.data_ptr<double>();
  for (int64_t k = 0; k < K; ++k) {
    const torch::Tensor rows = minibatch_rows[static_cast<size_t>(k)].to(torch::kCPU).contiguous();
    const int64_t* r = rows.data_ptr<int64_t>();
    for (int64_t i = 0; i < rows.numel(); ++i) {
      mp[3 * k + 1] += a[r[i]];
      mp[3 * k + 2] += a[r[i]] * a[r[i]];
    }
    mp[3 * k] = static_cast<double>(rows.numel());
  }
  group_->all_reduce_sum(m, "the advantages' minibatch moments");
  for (int64_t k = 0; k < K; ++k) {
    const double n = mp[3 * k], mean = mp[3 * k + 1] / n;
    if (n <= 1) {  // as a minibatch of one row: not normalised
      out.push_back({0.0, 1.0});
      continue;
    }
    const double var = std::max(0.0, (mp[3 * k + 2] - n * mean * mean) / (n - 1));
    out.push_back({mean, 1.0 / (std::sqrt(var) + 1e-8)});
  }
  return out;
}

torch::Tensor PpoAgent::observe(const VecObs& obs, bool update_normalizer) {
  torch::Tensor x = adapter_.encode(obs).to(runtime_device());
  if (!config_.normalize_observations) return x;
  if (update_normalizer) this->update_normalizer(x);
  return normalizer_->normalize(x);
}

int64_t PpoAgent::iterate(ScalarWriter& log, int64_t step_base) {
  if (config_.anneal_lr) {
    const double frac = 1.0 - static_cast<double>(updates_) / static_cast<double>(total_updates_);
    optimizer_->set_lr(config_.lr * std::max(frac, 0.0));
  }
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  Rollout r = collect(log, step_base);
  const auto t1 = clock::now();
  const PpoStats stats = update(r);
  rollout_seconds_ += std::chrono::duration<double>(t1 - t0).count();
  update_seconds_ += std::chrono::duration<double>(clock::now() - t1).count();
  ++updates_;
  const int64_t step = step_base + interactions_per_iteration();
  for (const auto& [k, v] : stats.values) log.write(step, tag_ + k, v);
  return interactions_per_iteration();
}

namespace {
bool aliases(const torch::Tensor& x, const VecObs& obs) {
  for (const auto& v : obs.views)
    if (x.is_alias_of(v)) return true;
  return false;
}
}  // namespace

PpoAgent::Rollout PpoAgent::collect(ScalarWriter& log, int64_t step_base) {
  c10::InferenceMode inference;  // cheaper dispatch than NoGradGuard; rollout tensors are only read later
  const int64_t T = config_.horizon, N = env_->num_envs();
  const auto dev = runtime_device();
  std::vector<torch::Tensor> obs, actions, logps, values;
  std::vector<std::vector<torch::Tensor>> states(4);
  // The env's outputs (CPU) are written straight into [T, N] buffers and
  // moved to the device once: per-step tensor ops cost more than the
  // Cartpole step itself.
  const auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  torch::Tensor rewards = torch::empty({T, N}, f32), terms = torch::empty({T, N}, f32),
                ends = torch::empty({T, N}, f32), starts = torch::empty({T, N}, torch::kBool),
                trunc_values = torch::zeros({T, N}, f32);
  float* rewards_p = rewards.data_ptr<float>();
  float* terms_p = terms.data_ptr<float>();
  float* ends_p = ends.data_ptr<float>();
  bool* starts_p = starts.data_ptr<bool>();
  float* trunc_values_p = trunc_values.data_ptr<float>();
  // The fused path writes actions, log-probs and values straight into
  // [T, N] buffers too (no tensor per step).
  torch::Tensor fused_actions, fused_logps, fused_values;
  const Space& action_space = env_->action_space();
  const int64_t A = action_space.is_discrete() ? 1 : action_space.flat_size();
  if (fused_) {
    fused_->prepare_act();
    fused_actions = action_space.is_discrete() ? torch::empty({T, N}, torch::kInt64) : torch::empty({T, N, A}, f32);
    fused_logps = torch::empty({T, N}, f32);
    fused_values = torch::empty({T, N}, f32);
  }
  // Two [N] flags in turn: one is starts_ (read this step), the other is written.
  const torch::Tensor ended_flags[2] = {torch::empty({N}, torch::kBool), torch::empty({N}, torch::kBool)};
  // Data-parallel: each rank normalises with its own running statistics
  // during the rollout; at its end all ranks merge (one all-reduce).
  std::vector<torch::Tensor> normalizer_at_start;
  if (group_ && config_.normalize_observations)
    normalizer_at_start = {normalizer_->mean.clone(), normalizer_->var.clone(), normalizer_->count.clone()};
  for (int64_t t = 0; t < T; ++t) {
    const torch::Tensor x = observe(obs_, /*update_normalizer=*/true);
    if (config_.recurrent) {
      state_ = state_.reset_where(starts_.to(dev));
      states[0].push_back(state_.actor_h);
      states[1].push_back(state_.actor_c);
      states[2].push_back(state_.critic_h);
      states[3].push_back(state_.critic_c);
    }
    torch::Tensor action, log_prob, value;
    const VecStep* step = nullptr;
    if (fused_) {
      void* a = action_space.is_discrete() ? static_cast<void*>(fused_actions.data_ptr<int64_t>() + t * N)
                                           : static_cast<void*>(fused_actions.data_ptr<float>() + t * N * A);
      fused_->act_into(x, /*deterministic=*/false, a, fused_logps.data_ptr<float>() + t * N,
                       fused_values.data_ptr<float>() + t * N, generator_);
      // The env's own buffers, no copy: s.obs stays valid through the next
      // step, which is all obs_ needs. Box actions are read as rows where
      // they lie; the VecEnv converts Discrete ones.
      if (observer_ || action_space.is_discrete()) action = fused_actions[t];
      step = action_space.is_discrete() ? &env_->step_in_place(action)
                                        : &env_->step_in_place(static_cast<const float*>(a));
    } else {
      auto [dist, v] = model_->forward(x, config_.recurrent ? &state_ : nullptr);
      action = dist.sample(generator_for(generator_, x.device())), log_prob = dist.log_prob(action), value = v;
      step = &env_->step_in_place(action);
    }
    const VecStep& s = *step;
    if (observer_) observer_(obs_, action, s);

    // A truncated episode's last state is not terminal: bootstrap from the
    // value of its final observation (computed with the state it ended in).
    const float* rew = s.reward.data_ptr<float>();
    const bool* term = s.terminated.data_ptr<bool>();
    const bool* trunc = s.truncated.data_ptr<bool>();
    const bool* was_start = starts_.data_ptr<bool>();
    const torch::Tensor& ended = ended_flags[t % 2];
    bool* ended_p = ended.data_ptr<bool>();
    bool any_truncated = false;
    for (int64_t n = 0, i = t * N; n < N; ++n, ++i) {
      ended_p[n] = term[n] || trunc[n];
      rewards_p[i] = rew[n];
      terms_p[i] = term[n] ? 1.f : 0.f;
      ends_p[i] = ended_p[n] ? 1.f : 0.f;
      starts_p[i] = was_start[n];
      any_truncated = any_truncated || (trunc[n] && !term[n]);
    }
    if (any_truncated) {
      RecurrentState after = state_;
      const torch::Tensor v =
          model_->value(observe(s.final_obs, false), config_.recurrent ? &after : nullptr).to(torch::kCPU);
      for (int64_t n = 0; n < N; ++n)
        if (trunc[n] && !term[n]) trunc_values_p[t * N + n] = v.data_ptr<float>()[n];
    }
    // The step after next overwrites the env's buffer that x may be a view of.
    obs.push_back(aliases(x, obs_) ? x.clone() : x);
    if (!fused_) {
      actions.push_back(action);
      logps.push_back(log_prob);
      values.push_back(value);
    }
    for (const auto& e : s.episodes) {
      const int64_t step = step_base + (t + 1) * N * world_;
      log.write(step, tag_ + "episode_return", e.ret);
      log.write(step, tag_ + "episode_length", static_cast<double>(e.length));
    }
    obs_ = s.obs;
    starts_ = ended;
  }
  if (!normalizer_at_start.empty()) merge_rollout_normalizer(normalizer_at_start);
  Rollout r;
  r.obs = torch::stack(obs);
  r.actions = fused_ ? fused_actions : torch::stack(actions);
  r.log_probs = fused_ ? fused_logps : torch::stack(logps);
  r.values = fused_ ? fused_values : torch::stack(values);
  r.rewards = rewards.to(dev);
  r.terminated = terms.to(dev);
  r.ended = ends.to(dev);
  r.starts = starts.to(dev);
  for (auto& s : states)
    if (!s.empty()) r.states.push_back(torch::stack(s));

  // V(s_{t+1}) for every row: the next row's value, the final observation's
  // value where truncated, and past the horizon the value of the current obs.
  RecurrentState tail = state_.reset_where(starts_.to(dev));
  const torch::Tensor last_value = model_->value(observe(obs_, false), config_.recurrent ? &tail : nullptr);
  torch::Tensor next = torch::cat({r.values.slice(0, 1), last_value.unsqueeze(0)}, 0);
  r.next_values = torch::where(r.ended > 0, trunc_values.to(dev), next);
  r.advantages = gae_advantages(r.rewards, r.values, r.next_values, r.terminated, r.ended, config_.gamma,
                                config_.gae_lambda)
                     .to(dev);
  r.returns = r.advantages + r.values;
  return r;
}

torch::Tensor ppo_minibatch_loss(const ActionDist& dist, const torch::Tensor& new_values, const PpoMinibatch& mb,
                                 const PpoConfig& config, std::map<std::string, double>& acc,
                                 const AdvantageNorm* norm) {
  torch::Tensor adv = mb.advantages;
  if (config.normalize_advantages && norm != nullptr) adv = (adv - norm->mean) * norm->scale;
  else if (config.normalize_advantages && adv.numel() > 1) adv = (adv - adv.mean()) / (adv.std() + 1e-8);
  const torch::Tensor logp = dist.log_prob(mb.actions);
  const torch::Tensor log_ratio = logp - mb.old_log_probs;
  const torch::Tensor ratio = log_ratio.exp();
  const torch::Tensor pg_loss = ppo_policy_loss(log_ratio, adv, config.clip);
  const torch::Tensor v_loss =
      ppo_value_loss(new_values, mb.old_values, mb.returns, config.clip_value_loss ? config.clip : 0.0);
  const torch::Tensor entropy = dist.entropy().mean();
  {
    torch::NoGradGuard g;
    acc["policy_loss"] += pg_loss.item<double>();
    acc["value_loss"] += v_loss.item<double>();
    acc["entropy"] += entropy.item<double>();
    acc["approx_kl"] += ((ratio - 1) - log_ratio).mean().item<double>();
    acc["clip_fraction"] += ((ratio - 1).abs() > config.clip).to(torch::kFloat32).mean().item<double>();
  }
  return pg_loss - config.entropy_coef * entropy + config.value_coef * v_loss;
}

torch::Tensor PpoAgent::minibatch_loss(const ActionDist& dist, const torch::Tensor& new_values, const Rollout& r,
                                       const torch::Tensor& rows, std::map<std::string, double>& acc,
                                       const AdvantageNorm* norm) {
  // `rows` index the rollout flattened to [T*N] (time-major).
  auto flat = [&](const torch::Tensor& x) { return x.reshape({-1}).index_select(0, rows); };
  const torch::Tensor actions =
      r.actions.dim() == 2 ? flat(r.actions) : r.actions.reshape({-1, r.actions.size(2)}).index_select(0, rows);
  return ppo_minibatch_loss(dist, new_values, {actions, flat(r.log_probs), flat(r.values), flat(r.advantages), flat(r.returns)},
                            config_, acc, norm);
}

PpoStats PpoAgent::update(const Rollout& r) {
  const int64_t T = config_.horizon, N = env_->num_envs(), M = T * N;
  // Data-parallel: this rank's shard of each minibatch (read_ppo_config checks it divides).
  const int64_t minibatch_size = config_.minibatch_size / world_;
  const auto dev = runtime_device();
  std::map<std::string, double> acc;
  int64_t minibatches = 0, epochs_run = 0;
  double grad_norm = 0;
  const GradientClip clip{config_.max_grad_norm, 0.0};
  const torch::Tensor flat_advantages = r.advantages.reshape({M});
  // The fused path's flat views of the rollout, built once for all epochs.
  torch::Tensor flat_obs, flat_actions, flat_rest;
  if (fused_) {
    flat_obs = r.obs.reshape({M, -1});
    flat_actions = r.actions.dim() == 2 ? r.actions.reshape({M}) : r.actions.reshape({M, -1});
    flat_rest =  // old log-prob, old value, advantage, return: one gather per minibatch
        torch::stack({r.log_probs.reshape({M}), r.values.reshape({M}), r.advantages.reshape({M}),
                      r.returns.reshape({M})},
                     1);
  } else if (!config_.recurrent) {
    flat_obs = r.obs.reshape({M, -1});
  }
  // The recurrent path's whole sequences of `bptt` steps per env, each
  // starting from the LSTM state the rollout had there (truncated BPTT).
  const int64_t L = config_.bptt, S = config_.recurrent ? T / L : 0, K = S * N;
  auto seq = [&](const torch::Tensor& x) {  // [T, N, ...] -> [L, S*N, ...]
    std::vector<int64_t> shape{S, L, N};
    for (int64_t d = 2; d < x.dim(); ++d) shape.push_back(x.size(d));
    auto y = x.reshape(shape).transpose(0, 1);
    std::vector<int64_t> out{L, K};
    for (int64_t d = 2; d < x.dim(); ++d) out.push_back(x.size(d));
    return y.reshape(out);
  };
  torch::Tensor obs_seq, starts_seq, t_idx;
  std::vector<torch::Tensor> init;  // [K, H]: the state at each sequence's first step
  if (config_.recurrent) {
    obs_seq = seq(r.obs);
    starts_seq = seq(r.starts);
    for (const auto& st : r.states) init.push_back(st.reshape({S, L, N, -1}).select(1, 0).reshape({K, -1}));
    t_idx = torch::arange(L, torch::TensorOptions().dtype(torch::kInt64).device(dev));
  }
  for (int64_t epoch = 0; epoch < config_.epochs; ++epoch) {
    // This epoch's minibatches as rows of the rollout flattened to [T*N]
    // (time-major); the recurrent path also keeps each one's sequences.
    std::vector<torch::Tensor> rows_of, sequences_of;
    if (!config_.recurrent) {
      torch::Tensor perm = shuffle_ ? shuffle_(M) : torch::randperm(M, generator_, torch::TensorOptions().dtype(torch::kInt64));
      if (!fused_) perm = perm.to(dev);
      for (int64_t start = 0; start < M; start += minibatch_size)
        rows_of.push_back(perm.slice(0, start, std::min(M, start + minibatch_size)));
    } else {
      const int64_t per_mb = std::max<int64_t>(1, minibatch_size / L);
      const torch::Tensor perm =
          (shuffle_ ? shuffle_(K) : torch::randperm(K, generator_, torch::TensorOptions().dtype(torch::kInt64))).to(dev);
      for (int64_t start = 0; start < K; start += per_mb) {
        const torch::Tensor ks = perm.slice(0, start, std::min(K, start + per_mb));
        // Row of (t, k) in [T*N]: (s*L + t)*N + n with k = s*N + n.
        const torch::Tensor s_of = ks.div(N, "floor"), n_of = ks.remainder(N);
        sequences_of.push_back(ks);
        rows_of.push_back(((s_of.unsqueeze(0) * L + t_idx.unsqueeze(1)) * N + n_of.unsqueeze(0)).reshape({-1}));
      }
    }
    const std::vector<AdvantageNorm> norms = merged_advantage_norms(flat_advantages, rows_of);
    double epoch_kl = 0;
    int64_t epoch_mbs = 0;
    for (size_t k = 0; k < rows_of.size(); ++k) {
      const torch::Tensor& rows = rows_of[k];
      const AdvantageNorm* norm = norms.empty() ? nullptr : &norms[k];
      const double kl_before = acc["approx_kl"];
      if (fused_) {
        // The same minibatches, losses and step; gradients by hand (ppo_fused.h).
        const torch::Tensor rest = flat_rest.index_select(0, rows);
        const double loss =
            fused_->loss_and_grad(flat_obs.index_select(0, rows), flat_actions.index_select(0, rows), rest.select(1, 0),
                                  rest.select(1, 1), rest.select(1, 2), rest.select(1, 3), acc, norm);
        grad_norm += gradient_step(*optimizer_, loss, clip);
      } else if (!config_.recurrent) {
        auto [dist, values] = model_->forward(flat_obs.index_select(0, rows));
        grad_norm += gradient_step(*optimizer_, minibatch_loss(dist, values, r, rows, acc, norm), clip);
      } else {
        const torch::Tensor& ks = sequences_of[k];
        RecurrentState st{init[0].index_select(0, ks), init[1].index_select(0, ks), init[2].index_select(0, ks),
                          init[3].index_select(0, ks)};
        auto [dist, values] = model_->forward_sequence(obs_seq.index_select(1, ks), starts_seq.index_select(1, ks), st);
        grad_norm += gradient_step(*optimizer_, minibatch_loss(dist, values, r, rows, acc, norm), clip);
      }
      epoch_kl += acc["approx_kl"] - kl_before;
      ++minibatches;
      ++epoch_mbs;
    }
    ++epochs_run;
    if (config_.target_kl > 0) {
      double kl = epoch_kl / static_cast<double>(epoch_mbs);
      if (group_) kl = group_->sum(kl, "the approximate KL (early stop)") / static_cast<double>(world_);
      if (kl > config_.target_kl) break;
    }
  }
  PpoStats stats;
  for (const auto& [k, v] : acc) stats.values[k] = v / static_cast<double>(minibatches);
  stats.values["grad_norm"] = grad_norm / static_cast<double>(minibatches);
  stats.values["explained_variance"] = explained_variance(r.values.reshape({-1}), r.returns.reshape({-1}));
  if (group_) {  // every rank's mean, in one all-reduce (the keys are the same on every rank)
    torch::Tensor v = torch::empty({static_cast<int64_t>(stats.values.size())}, torch::kFloat64);
    int64_t i = 0;
    for (const auto& [k, x] : stats.values) v[i++] = x;
    group_->all_reduce_mean(v, "the update's statistics");
    i = 0;
    for (auto& [k, x] : stats.values) x = v[i++].item<double>();
  }
  stats.values["epochs"] = static_cast<double>(epochs_run);
  stats.values["lr"] = optimizer_->lr();
  return stats;
}

torch::Tensor PpoPolicy::act(const VecObs& obs, bool deterministic) {
  torch::NoGradGuard no_grad;
  const torch::Tensor x = agent_.observe(obs, /*update_normalizer=*/false);
  if (agent_.config_.recurrent && (!state_.defined() || state_.actor_h.size(0) != x.size(0)))
    state_ = agent_.model_->initial_state(x.size(0));
  auto [dist, value] = agent_.model_->forward(x, agent_.config_.recurrent ? &state_ : nullptr);
  (void)value;
  return (deterministic ? dist.mode() : dist.sample()).to(torch::kCPU);
}

void PpoPolicy::to_script(PolicyScript& s) {
  const ObservationAdapter& adapter = agent_.adapter_;
  std::vector<std::string> views;
  for (size_t j = 0; j < s.view_spaces().size(); ++j) views.push_back("views[" + std::to_string(j) + "].reshape(n, -1).float()");
  std::string x;
  if (adapter.kind == ObservationAdapter::Kind::Custom) {
    if (!s.representation)
      throw std::invalid_argument("a PPO policy on a learned representation cannot be exported without it");
    x = s.representation(s, views);
  } else {
    x = s.adapted(adapter, views);
  }
  if (agent_.config_.normalize_observations) x = s.normalized("obs", *agent_.normalizer_, x);
  ActorCriticImpl& model = *agent_.model_;
  if (agent_.config_.recurrent) {
    // The actor's LSTM cell in front of its trunk, its (h, c) carried between calls.
    torch::nn::LSTMCellImpl& cell = *model.actor_lstm;
    const int64_t width = model.options.lstm_hidden();
    const int h = s.add_state(width), c = s.add_state(width);
    const auto [h2, c2] = s.lstm_cell("actor_lstm", cell.weight_ih, cell.weight_hh, cell.bias_ih, cell.bias_hh, x,
                                      s.state_in(h), s.state_in(c));
    s.set_state_out(h, h2);
    s.set_state_out(c, c2);
    x = h2;
  }
  const std::string features = s.mlp("actor", *model.actor_trunk, x);
  if (model.options.discrete()) {
    s.returns("torch.argmax(" + s.linear("logits", *model.categorical->logits, features) + ", -1)");
  } else {
    s.returns(s.linear("mean", *model.gaussian->mean, features));  // the Gaussian's mode
  }
}

void PpoPolicy::episode_start(const torch::Tensor& starts) {
  if (!agent_.config_.recurrent) return;
  if (!state_.defined() || state_.actor_h.size(0) != starts.size(0))
    state_ = agent_.model_->initial_state(starts.size(0));
  else
    state_ = state_.reset_where(starts.to(runtime_device()));
}

void PpoAgent::save(CheckpointWriter& ckpt, const std::string& prefix) {
  ckpt.add_module(prefix + "model", *model_);
  ckpt.add_module(prefix + "normalizer", *normalizer_);
  optimizer_->save(ckpt, prefix + "optimizer");
  ckpt.add_counter(prefix + "updates", updates_);
  ckpt.add_json(prefix + "env", env_->save_state());
  for (size_t j = 0; j < obs_.views.size(); ++j) ckpt.add_tensor(prefix + "obs." + std::to_string(j), obs_.views[j]);
  ckpt.add_tensor(prefix + "obs.present", obs_.present);
  ckpt.add_tensor(prefix + "obs.active", obs_.active);
  ckpt.add_tensor(prefix + "starts", starts_);
  ckpt.add_tensor(prefix + "generator", generator_.get_state());
  if (state_.defined()) {
    ckpt.add_tensor(prefix + "state.actor_h", state_.actor_h);
    ckpt.add_tensor(prefix + "state.actor_c", state_.actor_c);
    ckpt.add_tensor(prefix + "state.critic_h", state_.critic_h);
    ckpt.add_tensor(prefix + "state.critic_c", state_.critic_c);
  }
}

void PpoAgent::load(CheckpointReader& ckpt, const std::string& prefix) {
  const auto dev = runtime_device();
  ckpt.load_module(prefix + "model", *model_);
  ckpt.load_module(prefix + "normalizer", *normalizer_);
  optimizer_->load(ckpt, prefix + "optimizer");
  updates_ = ckpt.counter(prefix + "updates");
  env_->load_state(ckpt.json_value(prefix + "env"));
  for (size_t j = 0; j < obs_.views.size(); ++j) obs_.views[j] = ckpt.tensor(prefix + "obs." + std::to_string(j));
  obs_.present = ckpt.tensor(prefix + "obs.present");
  obs_.active = ckpt.tensor(prefix + "obs.active");
  starts_ = ckpt.tensor(prefix + "starts");
  // Checkpoints from before agents had generators of their own: the seeded one goes on.
  if (ckpt.has_tensor(prefix + "generator")) generator_.set_state(ckpt.tensor(prefix + "generator"));
  if (state_.defined())
    state_ = {ckpt.tensor(prefix + "state.actor_h").to(dev), ckpt.tensor(prefix + "state.actor_c").to(dev),
              ckpt.tensor(prefix + "state.critic_h").to(dev), ckpt.tensor(prefix + "state.critic_c").to(dev)};
}

AgentRecipe ppo_agent_recipe(const PpoConfig& config) {
  AgentRecipe r;
  r.description = describe_update_path(config);
  // Data-parallel: this rank's shard of the run's envs (PpoAgent::set_data_parallel).
  const auto group = data_parallel_group();
  r.num_envs = config.num_envs / (group ? group->world_size() : 1);
  r.observed_spaces = [](const std::vector<Space>& views) { return views; };
  // Its rollouts live one iteration: it stores what the adapter gives and needs no ReplayEncoding.
  r.make = [config](const ObservationAdapter& adapter, std::unique_ptr<VecEnv> env, int64_t total,
                    const std::string& tag, uint64_t seed, std::optional<ReplayEncoding>) -> std::unique_ptr<Agent> {
    return std::make_unique<PpoAgent>(config, adapter, std::move(env), total, tag, seed);
  };
  return r;
}

}  // namespace mvrl
