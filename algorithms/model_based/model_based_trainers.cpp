// The learned-dynamics baselines of table 1 as Trainers: "pilco" (GP on the
// first view), "pilco-aug" (one GP on all views concatenated) and "mlp-mb"
// (the MLP on the first view). Each collects training rollouts of at most
// `rollout_steps` interactions (random for the first `random_rollouts`, then
// MPC in the current model), refits the model after every rollout, and acts
// by MPC: plan in the model with the shared planner, execute the first
// action, replan.
#include <chrono>
#include <memory>

#include "algorithms/model_based/gp_dynamics.h"
#include "algorithms/model_based/mlp_dynamics.h"
#include "algorithms/planning/planner.h"
#include "algorithms/trainer.h"

namespace mvrl {

namespace {

// A LearnedDynamics seen by the planner. The model's state is the chosen
// views concatenated; the task reads the first view's part of it.
class LearnedDynamicsModel : public DynamicsModel {
 public:
  LearnedDynamicsModel(LearnedDynamics& m, int64_t obs_dim) : m_(m), obs_dim_(obs_dim) {}
  torch::Tensor step(const torch::Tensor& state, const torch::Tensor& action) override {
    const torch::Tensor a = action.dim() == 1 ? action.to(torch::kFloat32).unsqueeze(1) : action;
    return m_.predict(state, a);
  }
  torch::Tensor observation(const torch::Tensor& state) override { return state.slice(1, 0, obs_dim_); }

 private:
  LearnedDynamics& m_;
  int64_t obs_dim_;
};

struct ModelBasedOptions {
  std::vector<int64_t> views;
  int64_t rollout_steps = 40;
  int64_t random_rollouts = 1;
};

class ModelBasedTrainer;

class MpcPolicy : public Policy {
 public:
  explicit MpcPolicy(ModelBasedTrainer& t) : t_(t) {}
  torch::Tensor act(const VecObs& obs, bool deterministic) override;
  // The planner's warm start belongs to one episode (tests run one env at a time).
  void episode_start(const torch::Tensor& starts) override;

 private:
  ModelBasedTrainer& t_;
};

class ModelBasedTrainer : public Trainer {
 public:
  ModelBasedTrainer(ModelBasedOptions o, std::unique_ptr<LearnedDynamics> model, std::unique_ptr<Planner> planner,
                    TaskModel task, const TrainerContext& ctx)
      : o_(std::move(o)),
        env_(make_multi_view_env(ctx.env, ViewSchedule::all())),
        model_(std::move(model)),
        planner_(std::move(planner)),
        task_(std::move(task)),
        dynamics_(*model_, env_->view_spaces().at(0).flat_size()),
        policy_(*this),
        seed_(ctx.seed) {}

  int64_t interactions() const override { return interactions_; }
  int64_t training_rollouts() const override { return rollouts_; }

  void train_until(int64_t target, ScalarWriter& log) override {
    while (interactions_ < target) {
      const double ret = collect_rollout();
      log.write(interactions_, "train/rollout_return", ret);
      const auto t0 = std::chrono::steady_clock::now();
      const json stats = model_->fit(data_);
      fit_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      for (const auto& [k, v] : stats.items())
        if (v.is_number()) log.write(interactions_, "train/model_" + k, v.get<double>());
    }
  }

  Policy& policy_for_view(int) override { return policy_; }
  // The model reads its views from a full observation, whichever is tested.
  ViewSchedule eval_schedule(int) const override { return ViewSchedule::all(); }

  json timing() const override { return {{"planning_s", planning_s_}, {"fit_s", fit_s_}}; }
  void save(CheckpointWriter&) override {
    throw std::runtime_error("model-based trainers do not checkpoint (runs are minutes long)");
  }
  void load(CheckpointReader&) override { throw std::runtime_error("model-based trainers do not checkpoint"); }

  // One state [S] from row i of a batch of observations.
  torch::Tensor model_state(const std::vector<torch::Tensor>& views, int64_t i) const {
    std::vector<torch::Tensor> parts;
    for (int64_t v : o_.views) parts.push_back(views.at(static_cast<size_t>(v))[i].reshape({-1}));
    return torch::cat(parts);
  }

  void reset_planner() { planner_->reset(); }

  // The first planned action, as VecEnv takes one row: int64 [] or float [A].
  torch::Tensor mpc_action(const torch::Tensor& state) {
    torch::NoGradGuard no_grad;
    const auto t0 = std::chrono::steady_clock::now();
    const Plan p = planner_->plan(dynamics_, state, task_);
    planning_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return p.actions[0];
  }

 private:
  double collect_rollout() {
    const Space& space = env_->action_space();
    MultiViewObs obs = env_->reset(derive_seed(seed_, RngStream::kEpisodeResets, static_cast<uint64_t>(rollouts_)));
    const bool random = rollouts_ < o_.random_rollouts;
    planner_->reset();
    double ret = 0.0;
    std::vector<torch::Tensor> s, a, s_next;
    for (int64_t t = 0; t < o_.rollout_steps; ++t) {
      const torch::Tensor state = model_state(as_tensors(obs), 0);
      torch::Tensor action;
      if (random)
        action = space.is_discrete() ? torch::randint(space.n, {}, torch::kLong)
                                     : torch::rand({space.flat_size()}) * (to_tensor(space.high) - to_tensor(space.low)) +
                                           to_tensor(space.low);
      else
        action = mpc_action(state);
      const torch::Tensor af = action.to(torch::kFloat32).reshape({-1});
      MultiViewStep step = env_->step(Vec(af.data_ptr<float>(), af.data_ptr<float>() + af.numel()));
      ++interactions_;
      ret += step.reward;
      s.push_back(state);
      a.push_back(af);
      s_next.push_back(model_state(as_tensors(step.obs), 0));
      obs = std::move(step.obs);
      if (step.terminated || step.truncated) break;
    }
    ++rollouts_;
    data_.append(torch::stack(s), torch::stack(a), torch::stack(s_next));
    return ret;
  }

  static torch::Tensor to_tensor(const Vec& v) { return torch::tensor(std::vector<float>(v.begin(), v.end())); }
  static std::vector<torch::Tensor> as_tensors(const MultiViewObs& o) {
    std::vector<torch::Tensor> out;
    for (const Vec& v : o.views) out.push_back(to_tensor(v).unsqueeze(0));
    return out;
  }

  ModelBasedOptions o_;
  std::unique_ptr<MultiViewEnv> env_;
  std::unique_ptr<LearnedDynamics> model_;
  std::unique_ptr<Planner> planner_;
  TaskModel task_;
  LearnedDynamicsModel dynamics_;
  MpcPolicy policy_;
  Transitions data_;
  uint64_t seed_;
  int64_t interactions_ = 0, rollouts_ = 0;
  double planning_s_ = 0.0, fit_s_ = 0.0;
};

torch::Tensor MpcPolicy::act(const VecObs& obs, bool) {
  std::vector<torch::Tensor> actions;
  for (int64_t i = 0; i < obs.views.at(0).size(0); ++i) actions.push_back(t_.mpc_action(t_.model_state(obs.views, i)));
  return torch::stack(actions);
}

void MpcPolicy::episode_start(const torch::Tensor& starts) {
  if (starts.any().item<bool>()) t_.reset_planner();
}

enum class ModelKind { Gp, Mlp };

std::unique_ptr<Trainer> make_model_based(ConfigReader& c, const TrainerContext& ctx, ModelKind kind, bool all_views) {
  ModelBasedOptions o;
  const int64_t num_views = static_cast<int64_t>(ctx.env.view_names.size());
  std::vector<int64_t> def_views{0};
  if (all_views)
    for (int64_t v = 1; v < num_views; ++v) def_views.push_back(v);
  o.views = c.integers("views", def_views, Range::closed(0, static_cast<double>(num_views - 1)));
  if (o.views.empty() || o.views.front() != 0)
    c.fail("views", "expected the first view first (the task's reward reads it)");
  o.rollout_steps = c.integer("rollout_steps", 40, Range::at_least(1));
  o.random_rollouts = c.integer("random_rollouts", 1, Range::at_least(1));
  const TaskReward task_reward = c.choice("task_reward", TaskReward::kTask, task_reward_names());
  auto model_section = c.object_or_empty(kind == ModelKind::Gp ? "gp" : "mlp");
  auto planner_section = c.object_or_empty("planner");
  c.finish();

  auto env = make_multi_view_env(ctx.env, ViewSchedule::all());
  int64_t state_dim = 0;
  for (int64_t v : o.views) state_dim += env->view_spaces().at(static_cast<size_t>(v)).flat_size();
  const Space& action_space = env->action_space();
  const int64_t action_dim = action_space.is_discrete() ? 1 : action_space.flat_size();
  std::unique_ptr<LearnedDynamics> model;
  if (kind == ModelKind::Gp)
    model = std::make_unique<GpDynamics>(state_dim, action_dim, read_gp_dynamics_options(model_section));
  else
    model = std::make_unique<MlpDynamics>(state_dim, action_dim, read_mlp_dynamics_options(model_section));
  model_section.finish();
  std::unique_ptr<Planner> planner = make_planner(planner_section, action_space);
  return std::make_unique<ModelBasedTrainer>(o, std::move(model), std::move(planner), make_task_model(ctx.env.name, task_reward), ctx);
}

}  // namespace

std::unique_ptr<Trainer> make_pilco_trainer(ConfigReader& c, const TrainerContext& ctx) {
  return make_model_based(c, ctx, ModelKind::Gp, false);
}
std::unique_ptr<Trainer> make_pilco_aug_trainer(ConfigReader& c, const TrainerContext& ctx) {
  return make_model_based(c, ctx, ModelKind::Gp, true);
}
std::unique_ptr<Trainer> make_mlp_mb_trainer(ConfigReader& c, const TrainerContext& ctx) {
  return make_model_based(c, ctx, ModelKind::Mlp, false);
}

}  // namespace mvrl
