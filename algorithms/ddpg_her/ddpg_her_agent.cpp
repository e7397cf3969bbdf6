#include "algorithms/ddpg_her/ddpg_her_agent.h"

#include <chrono>
#include <stdexcept>

#include "algorithms/gradient_step.h"
#include "algorithms/policy_export.h"
#include "algorithms/rl_math.h"
#include "core/device.h"
#include "core/rng.h"
#include "core/torch_generator.h"
#include "envs/registry.h"

namespace mvrl {

std::vector<Space> observation_part_spaces(const std::vector<Space>& view_spaces, int64_t goal_dim) {
  std::vector<Space> out;
  for (const auto& s : view_spaces) {
    if (s.is_discrete() || s.flat_size() <= 2 * goal_dim)
      throw std::invalid_argument("DDPG+HER: a view of a goal env must be a Box with more than " +
                                  std::to_string(2 * goal_dim) + " entries ([observation, achieved, desired]), got " +
                                  s.describe());
    out.push_back(Space::box({s.flat_size() - 2 * goal_dim}, -kInf, kInf));
  }
  return out;
}

GoalObs split_goal_obs(const VecObs& obs, const ObservationAdapter& adapter, int64_t G) {
  const int64_t n = obs.present.size(0);
  VecObs parts;
  parts.present = obs.present;
  parts.active = obs.active;
  auto achieved = torch::zeros({n, G}), desired = torch::zeros({n, G});
  const auto present = obs.present.to(torch::kFloat32);
  for (size_t j = 0; j < obs.views.size(); ++j) {
    const auto v = obs.views[j].reshape({n, -1});
    const int64_t d = v.size(1) - 2 * G;
    parts.views.push_back(v.narrow(1, 0, d));
    const auto w = present.select(1, static_cast<int64_t>(j)).unsqueeze(1);
    achieved += w * v.narrow(1, d, G);
    desired += w * v.narrow(1, d + G, G);
  }
  const auto count = present.sum(1, /*keepdim=*/true).clamp_min(1.0);
  return {adapter.encode(parts), achieved / count, desired / count};
}

torch::Tensor DdpgHerPolicy::act(const VecObs& obs, bool deterministic) {
  torch::NoGradGuard no_grad;
  const GoalObs g = split_goal_obs(obs, agent_.adapter_, agent_.goal_dim_);
  return agent_.to_env_actions(agent_.actions(g.obs, g.desired, !deterministic)).to(torch::kCPU);
}

void DdpgHerPolicy::to_script(PolicyScript& s) {
  DdpgHerAgent& a = agent_;
  const bool learned = a.adapter_.kind == ObservationAdapter::Kind::Custom;
  if (learned && !s.representation)
    throw std::invalid_argument("a DDPG+HER policy on a learned representation cannot be exported without it");
  const int64_t G = a.goal_dim_;
  // split_goal_obs: each view is [observation part, achieved, desired]; the
  // desired goal is the mean over the views present, summed in view order.
  std::vector<std::string> parts;
  std::string desired = s.let("g", "torch.zeros([n, " + std::to_string(G) + "])");
  for (size_t j = 0; j < s.view_spaces().size(); ++j) {
    const int64_t d = s.view_spaces()[j].flat_size() - 2 * G;
    const std::string v = s.let("v", "views[" + std::to_string(j) + "].reshape(n, -1).float()");
    parts.push_back(v + "[:, 0:" + std::to_string(d) + "]");
    desired = s.let("g", desired + " + present[:, " + std::to_string(j) + ":" + std::to_string(j + 1) + "].float() * " +
                             v + "[:, " + std::to_string(d + G) + ":" + std::to_string(d + 2 * G) + "]");
  }
  desired = s.let("g", desired + " / torch.clamp(present.float().sum(1, keepdim=True), min=1.0)");
  const std::string c = script_number(a.config_.clip_obs);
  auto clipped = [&](const std::string& x) { return s.let("x", "torch.clamp(" + x + ", -" + c + ", " + c + ")"); };
  // MV-PT's latent of the observation parts where the adapter is the model's.
  const std::string features = learned ? s.representation(s, parts) : s.adapted(a.adapter_, parts);
  const std::string obs_in = s.normalized("obs", *a.obs_norm_, clipped(features));
  const std::string goal_in = s.normalized("goal", *a.goal_norm_, clipped(desired));
  const std::string u = s.let("u", "torch.tanh(" + s.mlp("actor", *a.actor_, "torch.cat([" + obs_in + ", " + goal_in + "], 1)") + ")");
  const std::string low = s.tensor("action_low", a.action_low_), high = s.tensor("action_high", a.action_high_);
  s.returns(low + " + (" + u + " + 1.0) * 0.5 * (" + high + " - " + low + ")");  // to_env_actions
}

DdpgHerAgent::DdpgHerAgent(const DdpgHerConfig& c, ObservationAdapter adapter, std::shared_ptr<const Env> goal_env,
                           std::unique_ptr<VecEnv> env, int64_t total_interactions, std::string tag, uint64_t seed,
                           std::optional<ReplayEncoding> replay)
    : config_(c), adapter_(std::move(adapter)), replay_(std::move(replay)), env_proto_(std::move(goal_env)),
      env_(std::move(env)),
      tag_(std::move(tag)), policy_(*this), generator_(make_cpu_generator(derive_seed(seed, RngStream::kAgent))) {
  goal_env_ = env_proto_ ? as_goal_env(*env_proto_) : nullptr;
  if (!goal_env_) throw std::invalid_argument("DDPG+HER needs a goal-conditioned env (e.g. parking)");
  const Space& as = env_->action_space();
  if (as.is_discrete()) throw std::invalid_argument("DDPG+HER needs a Box action space, got " + as.describe());
  for (size_t i = 0; i < as.low.size(); ++i)
    if (!std::isfinite(as.low[i]) || !std::isfinite(as.high[i]))
      throw std::invalid_argument("DDPG+HER needs a bounded action space, got " + as.describe());
  goal_dim_ = goal_env_->goal_dim();
  action_dim_ = as.flat_size();
  action_low_ = torch::tensor(as.low);
  action_high_ = torch::tensor(as.high);
  steps_per_cycle_ = c.steps_per_cycle > 0 ? c.steps_per_cycle : env_->spec().max_episode_steps;
  if (steps_per_cycle_ <= 0)
    throw std::invalid_argument("DDPG+HER: the env has no episode length; set steps_per_cycle");
  const int64_t in = adapter_.dim() + goal_dim_;
  auto mlp = [&](int64_t inputs, int64_t outputs) {
    return Mlp(MlpOptions(inputs, c.hidden, outputs).activation(c.activation).orthogonal_init(false));
  };
  actor_ = mlp(in, action_dim_);
  critic_ = mlp(in + action_dim_, 1);
  actor_target_ = std::dynamic_pointer_cast<MlpImpl>(actor_->clone());
  critic_target_ = std::dynamic_pointer_cast<MlpImpl>(critic_->clone());
  const double eps = c.norm_eps * c.norm_eps;  // std >= norm_eps, as Baselines' Normalizer
  obs_norm_ = ObsNormalizer(ObsNormalizerOptions(adapter_.dim()).clip(c.clip_range).epsilon(eps));
  goal_norm_ = ObsNormalizer(ObsNormalizerOptions(goal_dim_).clip(c.clip_range).epsilon(eps));
  const auto dev = runtime_device();
  for (torch::nn::Module* m : std::initializer_list<torch::nn::Module*>{
           actor_.get(), critic_.get(), actor_target_.get(), critic_target_.get(), obs_norm_.get(), goal_norm_.get()})
    m->to(dev);
  actor_opt_ = std::make_unique<FlatAdam>(actor_->parameters(), FlatAdamOptions{c.actor_lr});
  critic_opt_ = std::make_unique<FlatAdam>(critic_->parameters(), FlatAdamOptions{c.critic_lr});
  // No bigger than this agent will ever fill.
  const int64_t capacity = std::max<int64_t>(1, std::min(c.buffer_size, total_interactions + interactions_per_cycle()));
  buffer_ = std::make_unique<HerReplayBuffer>(capacity, stored_adapter().dim(), goal_dim_, action_dim_);
  obs_ = env_->reset(seed);
  pending_.resize(static_cast<size_t>(env_->num_envs()));
  if (auto group = data_parallel_group()) set_data_parallel(std::move(group), seed);
}

void DdpgHerAgent::set_data_parallel(std::shared_ptr<DataParallelGroup> group, uint64_t seed) {
  group_ = std::move(group);
  world_ = group_ ? group_->world_size() : 1;
  actor_opt_->set_data_parallel(group_);  // rank 0's parameters on every rank
  critic_opt_->set_data_parallel(group_);
  if (!group_) return;
  // Rank r > 0 explores and samples from a generator of its own (rank 0's is a one-process run's).
  if (group_->rank() > 0) generator_ = make_cpu_generator(derive_seed(seed, RngStream::kAgent, static_cast<uint64_t>(group_->rank())));
  {
    torch::NoGradGuard no_grad;
    polyak_update(*actor_target_, *actor_, 0.0);  // a copy
    polyak_update(*critic_target_, *critic_, 0.0);
  }
  obs_ = env_->reset(seed, static_cast<int64_t>(group_->rank()) * env_->num_envs());
  pending_.assign(static_cast<size_t>(env_->num_envs()), Pending{});
}

void DdpgHerAgent::merge_normalizer(ObsNormalizer& norm, std::vector<torch::Tensor>& rows, const char* what) {
  const int64_t d = norm->options.dim();
  torch::Tensor m = torch::zeros({1 + 2 * d}, torch::kFloat64);
  if (!rows.empty()) {
    const torch::Tensor x = torch::cat(rows).to(torch::kCPU, torch::kFloat64).reshape({-1, d});
    m[0] = static_cast<double>(x.size(0));
    m.slice(0, 1, 1 + d).copy_(x.sum(0));
    m.slice(0, 1 + d).copy_((x * x).sum(0));
  }
  rows.clear();
  group_->all_reduce_sum(m, what);
  const double n = m[0].item<double>();
  if (n <= 0) return;
  const torch::Tensor mean = m.slice(0, 1, 1 + d) / n;
  const torch::Tensor var = (m.slice(0, 1 + d) / n - mean * mean).clamp_min(0.0);
  norm->update_moments(n, mean.to(norm->mean.device()), var.to(norm->mean.device()));
}

torch::Tensor DdpgHerAgent::input(const torch::Tensor& obs, const torch::Tensor& goal) const {
  const double c = config_.clip_obs;
  const auto dev = runtime_device();
  return torch::cat({obs_norm_->normalize(obs.to(dev).clamp(-c, c)), goal_norm_->normalize(goal.to(dev).clamp(-c, c))}, 1);
}

torch::Tensor DdpgHerAgent::actions(const torch::Tensor& obs, const torch::Tensor& goal, bool explore,
                                    c10::optional<at::Generator> generator) {
  torch::NoGradGuard no_grad;
  auto u = torch::tanh(actor_->forward(input(obs, goal))).to(torch::kCPU);
  if (!explore) return u;
  // Baselines: Gaussian noise, clip, then with probability random_eps a uniform action.
  const auto f = torch::TensorOptions().dtype(torch::kFloat32);
  u = (u + config_.noise_eps * torch::randn(u.sizes(), generator, f)).clamp(-1.0, 1.0);
  const auto random = torch::rand(u.sizes(), generator, f) * 2.0 - 1.0;
  const auto pick = (torch::rand({u.size(0), 1}, generator, f) < config_.random_eps).to(torch::kFloat32);
  return u + pick * (random - u);
}

json DdpgHerAgent::details() const { return {{"replay_row_dim", buffer_->obs_dim()}}; }

torch::Tensor DdpgHerAgent::to_env_actions(const torch::Tensor& unit) const {
  return action_low_ + (unit + 1.0) * 0.5 * (action_high_ - action_low_);
}

void DdpgHerAgent::collect_step() {
  const GoalObs cur = split_goal_obs(obs_, stored_adapter(), goal_dim_);
  const torch::Tensor u = actions(features(cur.obs), cur.desired, /*explore=*/true, generator_);
  const torch::Tensor env_action = to_env_actions(u);
  VecStep s = env_->step(env_action);
  if (step_observer_) step_observer_(obs_, env_action, s);
  GoalObs next = split_goal_obs(s.obs, stored_adapter(), goal_dim_);
  // An episode's last transition ends in its final observation, not the next episode's first.
  const auto ended = (s.terminated | s.truncated);
  if (!s.episodes.empty()) {
    const GoalObs fin = split_goal_obs(s.final_obs, stored_adapter(), goal_dim_);
    const auto e = ended.unsqueeze(1);
    next = {torch::where(e, fin.obs, next.obs), torch::where(e, fin.achieved, next.achieved),
            torch::where(e, fin.desired, next.desired)};
  }
  for (int i = 0; i < env_->num_envs(); ++i) {
    Pending& p = pending_[static_cast<size_t>(i)];
    p.obs.push_back(cur.obs[i]);
    p.obs_next.push_back(next.obs[i]);
    p.achieved.push_back(cur.achieved[i]);
    p.achieved_next.push_back(next.achieved[i]);
    p.goal.push_back(cur.desired[i]);
    p.action.push_back(u[i]);
  }
  for (const auto& e : s.episodes) finish_episode(e.env, episode_success(*env_, e.env));
  obs_ = std::move(s.obs);
}

void DdpgHerAgent::finish_episode(int env, double success) {
  Pending& p = pending_[static_cast<size_t>(env)];
  HerEpisode e{torch::stack(p.obs), torch::stack(p.obs_next), torch::stack(p.achieved), torch::stack(p.achieved_next),
               torch::stack(p.goal), torch::stack(p.action)};
  buffer_->store_episode(e);
  // The normalisers see what updates will see: observations, and goals both desired and achieved.
  torch::Tensor obs_rows = features(e.obs).clamp(-config_.clip_obs, config_.clip_obs).to(runtime_device());
  torch::Tensor goal_rows = torch::cat({e.goal, e.achieved_next}).clamp(-config_.clip_obs, config_.clip_obs).to(runtime_device());
  if (group_) {  // merged with the other ranks' at the end of the cycle
    obs_norm_rows_.push_back(obs_rows);
    goal_norm_rows_.push_back(goal_rows);
  } else {
    obs_norm_->update(obs_rows);
    goal_norm_->update(goal_rows);
  }
  period_["episodes"] += 1;
  period_["success"] += success > 0 ? 1.0 : 0.0;
  period_["episode_length"] += static_cast<double>(p.obs.size());
  p = Pending{};
  if (observer_) observer_(e);
}

namespace {
// Parameters that take no gradient while it lives, whatever happens inside.
class FrozenParameters {
 public:
  explicit FrozenParameters(torch::nn::Module& m) : params_(m.parameters()) {
    for (auto& p : params_) p.requires_grad_(false);
  }
  ~FrozenParameters() {
    for (auto& p : params_) p.requires_grad_(true);
  }
  FrozenParameters(const FrozenParameters&) = delete;
  FrozenParameters& operator=(const FrozenParameters&) = delete;

 private:
  std::vector<torch::Tensor> params_;
};
}  // namespace

std::map<std::string, double> DdpgHerAgent::update() {
  const auto dev = runtime_device();
  const HerBatch b = buffer_->sample(config_.batch_size, config_.replay_strategy, config_.replay_k, *goal_env_, generator_);
  const auto x = input(features(b.obs), b.goal), x_next = input(features(b.obs_next), b.goal);
  const auto action = b.action.to(dev), reward = b.reward.to(dev).unsqueeze(1);
  torch::Tensor target;
  {
    torch::NoGradGuard no_grad;
    const auto next_action = torch::tanh(actor_target_->forward(x_next));
    const auto next_q = critic_target_->forward(torch::cat({x_next, next_action}, 1));
    // Rewards are <= 0, so returns lie in [-clip_return, 0].
    target = (reward + config_.gamma * next_q).clamp(-config_.clip_return, 0.0);
  }
  const auto q = critic_->forward(torch::cat({x, action}, 1));
  const auto critic_loss = (q - target).pow(2).mean();
  gradient_step(*critic_opt_, critic_loss, GradientClip{});
  torch::Tensor actor_loss;
  {
    // The actor's loss reaches the critic's weights too, but their
    // gradients would be thrown away (the critic's step zeroes them first):
    // without them the backward pass skips a sixth of the update's matrix
    // products. The actor's gradient is the same.
    const FrozenParameters frozen(*critic_);
    const auto pi = torch::tanh(actor_->forward(x));
    const auto q_pi = critic_->forward(torch::cat({x, pi}, 1));
    actor_loss = -q_pi.mean() + config_.action_l2 * pi.pow(2).mean();
    gradient_step(*actor_opt_, actor_loss, GradientClip{});
  }
  ++updates_;
  return {{"critic_loss", critic_loss.item<double>()},
          {"actor_loss", actor_loss.item<double>()},
          {"q", q.mean().item<double>()},
          {"relabelled", b.relabelled.to(torch::kFloat32).mean().item<double>()}};
}

void DdpgHerAgent::update_targets() {
  polyak_update(*actor_target_, *actor_, config_.polyak);
  polyak_update(*critic_target_, *critic_, config_.polyak);
}

int64_t DdpgHerAgent::iterate(ScalarWriter& log, int64_t step_base) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  {
    torch::NoGradGuard no_grad;
    for (int64_t t = 0; t < steps_per_cycle_; ++t) collect_step();
  }
  const auto t1 = clock::now();
  bool ready = buffer_->size() > 0;
  if (group_) {
    merge_normalizer(obs_norm_, obs_norm_rows_, "the observation normaliser's new statistics");
    merge_normalizer(goal_norm_, goal_norm_rows_, "the goal normaliser's new statistics");
    ready = !group_->any(!ready, "whether every buffer holds an episode");  // the ranks update together
  }
  if (ready) {
    for (int64_t k = 0; k < config_.batches; ++k) {
      for (const auto& [name, v] : update()) period_[name] += v;
      period_["updates"] += 1;
    }
    update_targets();
  }
  rollout_seconds_ += std::chrono::duration<double>(t1 - t0).count();
  update_seconds_ += std::chrono::duration<double>(clock::now() - t1).count();
  ++cycles_;
  const int64_t step = step_base + interactions_per_cycle();
  if (cycles_ % config_.cycles == 0) {
    const double n = std::max(1.0, period_["updates"]), eps = std::max(1.0, period_["episodes"]);
    for (const char* k : {"critic_loss", "actor_loss", "q", "relabelled"}) log.write(step, tag_ + k, period_[k] / n);
    if (period_["episodes"] > 0) {
      log.write(step, tag_ + "success", period_["success"] / eps);
      log.write(step, tag_ + "episode_length", period_["episode_length"] / eps);
    }
    log.write(step, tag_ + "buffer_transitions", static_cast<double>(buffer_->size()));
    period_.clear();
  }
  return interactions_per_cycle();
}

void DdpgHerAgent::save(CheckpointWriter& ckpt, const std::string& prefix) {
  ckpt.add_module(prefix + "actor", *actor_);
  ckpt.add_module(prefix + "critic", *critic_);
  ckpt.add_module(prefix + "actor_target", *actor_target_);
  ckpt.add_module(prefix + "critic_target", *critic_target_);
  ckpt.add_module(prefix + "obs_norm", *obs_norm_);
  ckpt.add_module(prefix + "goal_norm", *goal_norm_);
  actor_opt_->save(ckpt, prefix + "actor_opt");
  critic_opt_->save(ckpt, prefix + "critic_opt");
  buffer_->save(ckpt, prefix + "buffer.");
  ckpt.add_counter(prefix + "cycles", cycles_);
  ckpt.add_tensor(prefix + "generator", generator_.get_state());
  ckpt.add_counter(prefix + "updates", updates_);
  ckpt.add_json(prefix + "period", period_);
  ckpt.add_json(prefix + "env", env_->save_state());
  for (size_t j = 0; j < obs_.views.size(); ++j) ckpt.add_tensor(prefix + "obs." + std::to_string(j), obs_.views[j]);
  ckpt.add_tensor(prefix + "obs.present", obs_.present);
  ckpt.add_tensor(prefix + "obs.active", obs_.active);
  for (size_t i = 0; i < pending_.size(); ++i) {
    const Pending& p = pending_[i];
    const std::string k = prefix + "pending." + std::to_string(i) + ".";
    ckpt.add_counter(k + "length", static_cast<int64_t>(p.obs.size()));
    if (p.obs.empty()) continue;
    ckpt.add_tensor(k + "obs", torch::stack(p.obs));
    ckpt.add_tensor(k + "obs_next", torch::stack(p.obs_next));
    ckpt.add_tensor(k + "achieved", torch::stack(p.achieved));
    ckpt.add_tensor(k + "achieved_next", torch::stack(p.achieved_next));
    ckpt.add_tensor(k + "goal", torch::stack(p.goal));
    ckpt.add_tensor(k + "action", torch::stack(p.action));
  }
}

void DdpgHerAgent::load(CheckpointReader& ckpt, const std::string& prefix) {
  ckpt.load_module(prefix + "actor", *actor_);
  ckpt.load_module(prefix + "critic", *critic_);
  ckpt.load_module(prefix + "actor_target", *actor_target_);
  ckpt.load_module(prefix + "critic_target", *critic_target_);
  ckpt.load_module(prefix + "obs_norm", *obs_norm_);
  ckpt.load_module(prefix + "goal_norm", *goal_norm_);
  actor_opt_->load(ckpt, prefix + "actor_opt");
  critic_opt_->load(ckpt, prefix + "critic_opt");
  buffer_->load(ckpt, prefix + "buffer.");
  cycles_ = ckpt.counter(prefix + "cycles");
  // Checkpoints from before agents had generators of their own: the seeded one goes on.
  if (ckpt.has_tensor(prefix + "generator")) generator_.set_state(ckpt.tensor(prefix + "generator"));
  updates_ = ckpt.counter(prefix + "updates");
  period_ = ckpt.json_value(prefix + "period").get<std::map<std::string, double>>();
  env_->load_state(ckpt.json_value(prefix + "env"));
  for (size_t j = 0; j < obs_.views.size(); ++j) obs_.views[j] = ckpt.tensor(prefix + "obs." + std::to_string(j));
  obs_.present = ckpt.tensor(prefix + "obs.present");
  obs_.active = ckpt.tensor(prefix + "obs.active");
  for (size_t i = 0; i < pending_.size(); ++i) {
    Pending& p = pending_[i];
    p = Pending{};
    const std::string k = prefix + "pending." + std::to_string(i) + ".";
    if (ckpt.counter(k + "length") == 0) continue;
    auto rows = [&](const char* name) {
      const auto t = ckpt.tensor(k + name);
      std::vector<torch::Tensor> v;
      for (int64_t r = 0; r < t.size(0); ++r) v.push_back(t[r]);
      return v;
    };
    p.obs = rows("obs");
    p.obs_next = rows("obs_next");
    p.achieved = rows("achieved");
    p.achieved_next = rows("achieved_next");
    p.goal = rows("goal");
    p.action = rows("action");
  }
}

std::shared_ptr<const Env> make_goal_env(const EnvConfig& env, const std::string& method) {
  std::shared_ptr<const Env> proto = make_env(env.name, env.options);
  if (!as_goal_env(*proto))
    throw ConfigError("env.name: " + method + " needs a goal-conditioned env (parking), got \"" + env.name + "\"");
  return proto;
}

AgentRecipe ddpg_her_agent_recipe(const DdpgHerConfig& config, const EnvConfig& env) {
  std::shared_ptr<const Env> proto = make_goal_env(env, "DDPG+HER");
  const int64_t goal_dim = as_goal_env(*proto)->goal_dim();
  AgentRecipe r;
  r.num_envs = config.rollouts;
  r.off_policy = true;
  r.observed_spaces = [goal_dim](const std::vector<Space>& views) { return observation_part_spaces(views, goal_dim); };
  r.make = [config, proto](const ObservationAdapter& adapter, std::unique_ptr<VecEnv> vec, int64_t total,
                           const std::string& tag, uint64_t seed,
                           std::optional<ReplayEncoding> replay) -> std::unique_ptr<Agent> {
    return std::make_unique<DdpgHerAgent>(config, adapter, proto, std::move(vec), total, tag, seed, std::move(replay));
  };
  return r;
}

}  // namespace mvrl
