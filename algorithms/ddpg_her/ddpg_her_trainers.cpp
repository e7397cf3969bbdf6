// The parking methods on top of DdpgHerAgent, shaped as the PPO ones
// (algorithms/ppo/ppo_trainers.cpp):
//   "ddpg-her":       one independent agent per view (the baseline); agents
//                     take cycles in turn, interactions are their sum.
//   "mv-mf-ddpg-her": one agent on the concatenation of the views'
//                     observation parts (MV-MF); the goals, which the views do
//                     not touch, enter once.
#include "algorithms/ddpg_her/ddpg_her_agent.h"
#include "algorithms/trainer.h"
#include "algorithms/trainer_support.h"

namespace mvrl {

namespace {

std::shared_ptr<const Env> goal_env(const EnvConfig& env) {
  std::shared_ptr<const Env> e = make_env(env.name, env.options);
  const GoalEnv* g = as_goal_env(*e);
  if (!g) throw ConfigError("env.name: DDPG+HER needs a goal-conditioned env (parking), got \"" + env.name + "\"");
  return e;
}

class DdpgHerTrainer : public Trainer {
 public:
  // concat: one agent over all views (MV-MF); otherwise one per view.
  DdpgHerTrainer(const DdpgHerConfig& cfg, const TrainerContext& ctx, bool concat, bool indicator)
      : concat_(concat), all_views_(ctx.env.schedule.kind == ViewSchedule::Kind::All) {
    const auto proto = goal_env(ctx.env);
    const int64_t G = as_goal_env(*proto)->goal_dim();
    const int nv = static_cast<int>(ctx.env.view_names.size());
    if (concat) {
      auto vec = make_training_vec_env(ctx.env, ctx.env.schedule, cfg.rollouts);
      auto adapter = ObservationAdapter::concat(observation_part_spaces(vec->view_spaces(), G), indicator);
      agents_.push_back(std::make_unique<DdpgHerAgent>(cfg, adapter, proto, std::move(vec), ctx.total_interactions,
                                                       "train/", derive_seed(ctx.seed, RngStream::kTrainEnvs)));
      return;
    }
    const int64_t per_agent = std::max<int64_t>(1, ctx.total_interactions / nv);
    for (int v = 0; v < nv; ++v) {
      auto vec = make_training_vec_env(ctx.env, ViewSchedule::fixed(v), cfg.rollouts);
      auto adapter = ObservationAdapter::single(observation_part_spaces(vec->view_spaces(), G), v);
      agents_.push_back(std::make_unique<DdpgHerAgent>(cfg, adapter, proto, std::move(vec), per_agent,
                                                       "train/" + ctx.env.view_names[static_cast<size_t>(v)] + "/",
                                                       derive_seed(ctx.seed, RngStream::kTrainEnvs, static_cast<uint64_t>(v))));
    }
  }

  int64_t interactions() const override { return interactions_; }

  void train_until(int64_t target, ScalarWriter& log) override {
    while (interactions_ < target)
      for (auto& a : agents_) interactions_ += a->cycle(log, interactions_);
  }

  Policy& policy_for_view(int view) override {
    return agents_.at(concat_ ? 0 : static_cast<size_t>(view))->policy();
  }
  ViewSchedule eval_schedule(int view) const override {
    return concat_ && all_views_ ? ViewSchedule::all() : ViewSchedule::fixed(view);
  }
  json timing() const override { return agents_timing(agents_); }

  void save(CheckpointWriter& ckpt) override {
    ckpt.add_counter("interactions", interactions_);
    for (size_t v = 0; v < agents_.size(); ++v) agents_[v]->save(ckpt, "agent" + std::to_string(v) + ".");
  }
  void load(CheckpointReader& ckpt) override {
    interactions_ = ckpt.counter("interactions");
    for (size_t v = 0; v < agents_.size(); ++v) agents_[v]->load(ckpt, "agent" + std::to_string(v) + ".");
  }

 private:
  std::vector<std::unique_ptr<DdpgHerAgent>> agents_;
  bool concat_, all_views_;
  int64_t interactions_ = 0;
};

}  // namespace

std::unique_ptr<Trainer> make_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx) {
  const DdpgHerConfig cfg = read_ddpg_her_config(section);
  section.finish();
  return std::make_unique<DdpgHerTrainer>(cfg, ctx, /*concat=*/false, /*indicator=*/false);
}

std::unique_ptr<Trainer> make_mvmf_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx) {
  const DdpgHerConfig cfg = read_ddpg_her_config(section);
  const bool default_indicator = ctx.env.schedule.kind != ViewSchedule::Kind::All || ctx.env.schedule.dropout > 0;
  const bool indicator = section.boolean("view_indicator", default_indicator);
  section.finish();
  return std::make_unique<DdpgHerTrainer>(cfg, ctx, /*concat=*/true, indicator);
}

}  // namespace mvrl
