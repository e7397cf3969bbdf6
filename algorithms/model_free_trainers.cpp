// The paper's two model-free methods, written once over any Agent
// (agent.h) and registered for PPO and DDPG+HER:
//   per view ("ppo", "ddpg-her"): one independent agent per view (the
//     baseline); agents take turns, interactions are their sum, and each
//     view's count is its own agent's.
//   MV-MF ("mv-mf", "mv-mf-ddpg-her"): one agent on the concatenation of all
//     views (observation augmentation). Under the env's schedule "all" every
//     view is seen every step; under a one-view-per-step schedule the other
//     slots are zeros and the present mask is appended.
#include "algorithms/agent.h"
#include "algorithms/ddpg_her/ddpg_her_agent.h"
#include "algorithms/obs_adapter.h"
#include "algorithms/ppo/ppo_agent.h"
#include "algorithms/trainer.h"
#include "algorithms/trainer_support.h"

namespace mvrl {

namespace {

class PerViewTrainer : public Trainer {
 public:
  PerViewTrainer(const AgentRecipe& recipe, const TrainerContext& ctx) : about_(recipe.description) {
    const int nv = static_cast<int>(ctx.env.view_names.size());
    const int64_t per_agent = std::max<int64_t>(1, ctx.total_interactions / nv);
    for (int v = 0; v < nv; ++v) {
      auto vec = make_training_vec_env(ctx.env, ViewSchedule::fixed(v), recipe.num_envs);
      const auto adapter = ObservationAdapter::single(recipe.observed_spaces(vec->view_spaces()), v);
      agents_.push_back(recipe.make(adapter, std::move(vec), per_agent,
                                    "train/" + ctx.env.view_names[static_cast<size_t>(v)] + "/",
                                    derive_seed(ctx.seed, RngStream::kTrainEnvs, static_cast<uint64_t>(v)), std::nullopt));
    }
  }

  int64_t interactions() const override { return interactions_; }
  std::vector<int64_t> view_interactions(int) const override {
    std::vector<int64_t> n;
    for (const auto& a : agents_) n.push_back(a->interactions());
    return n;
  }
  void train_until(int64_t target, ScalarWriter& log) override {
    // Agents take turns, so all have the same experience at every evaluation.
    while (interactions_ < target)
      for (auto& a : agents_) interactions_ += a->iterate(log, interactions_);
  }
  Policy& policy_for_view(int view) override { return agents_.at(static_cast<size_t>(view))->policy(); }
  json timing() const override {
    std::vector<const Agent*> all;
    for (const auto& a : agents_) all.push_back(a.get());
    return agents_timing(all);
  }
  std::string description() const override { return about_; }
  void save(CheckpointWriter& ckpt) override {
    ckpt.add_counter("interactions", interactions_);
    for (size_t v = 0; v < agents_.size(); ++v) agents_[v]->save(ckpt, "agent" + std::to_string(v) + ".");
  }
  void load(CheckpointReader& ckpt) override {
    interactions_ = ckpt.counter("interactions");
    for (size_t v = 0; v < agents_.size(); ++v) agents_[v]->load(ckpt, "agent" + std::to_string(v) + ".");
  }

 private:
  std::vector<std::unique_ptr<Agent>> agents_;
  int64_t interactions_ = 0;
  std::string about_;
};

class MultiViewTrainer : public Trainer {
 public:
  MultiViewTrainer(const AgentRecipe& recipe, const TrainerContext& ctx, bool indicator)
      : all_views_(ctx.env.schedule.kind == ViewSchedule::Kind::All), about_(recipe.description) {
    auto vec = make_training_vec_env(ctx.env, ctx.env.schedule, recipe.num_envs);
    const auto adapter = ObservationAdapter::concat(recipe.observed_spaces(vec->view_spaces()), indicator);
    agent_ = recipe.make(adapter, std::move(vec), ctx.total_interactions, "train/",
                         derive_seed(ctx.seed, RngStream::kTrainEnvs), std::nullopt);
  }

  int64_t interactions() const override { return interactions_; }
  void train_until(int64_t target, ScalarWriter& log) override {
    while (interactions_ < target) interactions_ += agent_->iterate(log, interactions_);
  }
  Policy& policy_for_view(int) override { return agent_->policy(); }
  ViewSchedule eval_schedule(int view) const override {
    return all_views_ ? ViewSchedule::all() : ViewSchedule::fixed(view);
  }
  json timing() const override { return agent_->timing().to_json(); }
  std::string description() const override { return about_; }
  void save(CheckpointWriter& ckpt) override {
    ckpt.add_counter("interactions", interactions_);
    agent_->save(ckpt, "agent.");
  }
  void load(CheckpointReader& ckpt) override {
    interactions_ = ckpt.counter("interactions");
    // MV-MF with DDPG+HER saved its agent as "agent0." before the two were one trainer.
    agent_->load(ckpt, ckpt.has("counter.agent.updates") ? "agent." : "agent0.");
  }

 private:
  std::unique_ptr<Agent> agent_;
  bool all_views_;
  std::string about_;
  int64_t interactions_ = 0;
};

// The present mask matters whenever a slot can be empty.
bool read_view_indicator(ConfigReader& section, const TrainerContext& ctx) {
  const bool default_indicator = ctx.env.schedule.kind != ViewSchedule::Kind::All || ctx.env.schedule.dropout > 0;
  return section.boolean("view_indicator", default_indicator);
}

}  // namespace

std::unique_ptr<Trainer> make_ppo_trainer(ConfigReader& section, const TrainerContext& ctx) {
  const AgentRecipe recipe = ppo_agent_recipe(read_ppo_config(section));
  section.finish();
  return std::make_unique<PerViewTrainer>(recipe, ctx);
}

std::unique_ptr<Trainer> make_mvmf_trainer(ConfigReader& section, const TrainerContext& ctx) {
  const AgentRecipe recipe = ppo_agent_recipe(read_ppo_config(section));
  const bool indicator = read_view_indicator(section, ctx);
  section.finish();
  return std::make_unique<MultiViewTrainer>(recipe, ctx, indicator);
}

std::unique_ptr<Trainer> make_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx) {
  const AgentRecipe recipe = ddpg_her_agent_recipe(read_ddpg_her_config(section), ctx.env);
  section.finish();
  return std::make_unique<PerViewTrainer>(recipe, ctx);
}

std::unique_ptr<Trainer> make_mvmf_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx) {
  const AgentRecipe recipe = ddpg_her_agent_recipe(read_ddpg_her_config(section), ctx.env);
  const bool indicator = read_view_indicator(section, ctx);
  section.finish();
  return std::make_unique<MultiViewTrainer>(recipe, ctx, indicator);
}

}  // namespace mvrl
