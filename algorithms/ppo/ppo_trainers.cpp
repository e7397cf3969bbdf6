// The paper's two model-free methods on top of PpoAgent:
//   "ppo":   one independent agent per view (the baseline); interactions are
//            the sum over agents, the curve the mean of their test returns.
//   "mv-mf": one agent on the concatenation of all views (observation
//            augmentation). Under the env's schedule "all" every view is seen
//            every step; under a one-view-per-step schedule the other slots
//            are zeros and the present mask is appended.
#include "algorithms/ppo/ppo_agent.h"
#include "algorithms/trainer.h"
#include "algorithms/trainer_support.h"

namespace mvrl {

namespace {

json ppo_timing_one(const PpoAgent& a) {
  return {{"rollout_s", a.rollout_seconds()},
          {"update_s", a.update_seconds()},
          {"updates", a.updates()},
          {"seconds_per_update", a.updates() ? a.update_seconds() / static_cast<double>(a.updates()) : 0.0}};
}

class PerViewPpoTrainer : public Trainer {
 public:
  PerViewPpoTrainer(const PpoConfig& cfg, const TrainerContext& ctx) : about_(describe_update_path(cfg)) {
    const int nv = static_cast<int>(ctx.env.view_names.size());
    const int64_t per_agent = std::max<int64_t>(1, ctx.total_interactions / nv);
    for (int v = 0; v < nv; ++v) {
      auto vec = make_training_vec_env(ctx.env, ViewSchedule::fixed(v), cfg.num_envs);
      auto adapter = ObservationAdapter::single(vec->view_spaces(), v);
      agents_.push_back(std::make_unique<PpoAgent>(cfg, adapter, std::move(vec), per_agent,
                                                   "train/" + ctx.env.view_names[static_cast<size_t>(v)] + "/",
                                                   derive_seed(ctx.seed, RngStream::kTrainEnvs, static_cast<uint64_t>(v))));
    }
  }

  int64_t interactions() const override { return interactions_; }
  std::vector<int64_t> view_interactions(int) const override {
    std::vector<int64_t> n;
    for (const auto& a : agents_) n.push_back(a->updates() * a->interactions_per_iteration());
    return n;
  }

  void train_until(int64_t target, ScalarWriter& log) override {
    // Agents take turns, so all have the same experience at every evaluation.
    while (interactions_ < target) {
      for (auto& a : agents_) interactions_ += a->iterate(log, interactions_);
    }
  }

  Policy& policy_for_view(int view) override { return agents_.at(static_cast<size_t>(view))->policy(); }
  json timing() const override { return agents_timing(agents_); }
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
  std::vector<std::unique_ptr<PpoAgent>> agents_;
  int64_t interactions_ = 0;
  std::string about_;
};

class MultiViewPpoTrainer : public Trainer {
 public:
  MultiViewPpoTrainer(const PpoConfig& cfg, const TrainerContext& ctx, bool indicator)
      : all_views_(ctx.env.schedule.kind == ViewSchedule::Kind::All), about_(describe_update_path(cfg)) {
    auto vec = make_training_vec_env(ctx.env, ctx.env.schedule, cfg.num_envs);
    auto adapter = ObservationAdapter::concat(vec->view_spaces(), indicator);
    agent_ = std::make_unique<PpoAgent>(cfg, adapter, std::move(vec), ctx.total_interactions, "train/",
                                        derive_seed(ctx.seed, RngStream::kTrainEnvs));
  }

  int64_t interactions() const override { return interactions_; }
  void train_until(int64_t target, ScalarWriter& log) override {
    while (interactions_ < target) interactions_ += agent_->iterate(log, interactions_);
  }
  Policy& policy_for_view(int) override { return agent_->policy(); }
  json timing() const override { return ppo_timing_one(*agent_); }
  std::string description() const override { return about_; }
  ViewSchedule eval_schedule(int view) const override {
    return all_views_ ? ViewSchedule::all() : ViewSchedule::fixed(view);
  }
  void save(CheckpointWriter& ckpt) override {
    ckpt.add_counter("interactions", interactions_);
    agent_->save(ckpt, "agent.");
  }
  void load(CheckpointReader& ckpt) override {
    interactions_ = ckpt.counter("interactions");
    agent_->load(ckpt, "agent.");
  }

 private:
  std::unique_ptr<PpoAgent> agent_;
  bool all_views_;
  std::string about_;
  int64_t interactions_ = 0;
};

}  // namespace

std::unique_ptr<Trainer> make_ppo_trainer(ConfigReader& section, const TrainerContext& ctx) {
  const PpoConfig cfg = read_ppo_config(section);
  section.finish();
  return std::make_unique<PerViewPpoTrainer>(cfg, ctx);
}

std::unique_ptr<Trainer> make_mvmf_trainer(ConfigReader& section, const TrainerContext& ctx) {
  const PpoConfig cfg = read_ppo_config(section);
  // The present mask matters whenever a slot can be empty.
  const bool default_indicator =
      ctx.env.schedule.kind != ViewSchedule::Kind::All || ctx.env.schedule.dropout > 0;
  const bool indicator = section.boolean("view_indicator", default_indicator);
  section.finish();
  return std::make_unique<MultiViewPpoTrainer>(cfg, ctx, indicator);
}

}  // namespace mvrl
