// The "random" method: a uniform random policy that learns nothing. It is
// the floor every learning curve is read against, and exercises the whole
// experiment pipeline (envs, views, logging, evaluation, plots) on its own.
#include "algorithms/trainer.h"

namespace mvrl {

namespace {

class RandomTrainer : public Trainer {
 public:
  explicit RandomTrainer(const TrainerContext& ctx)
      : vec_([&] { return make_multi_view_env(ctx.env); }, ctx.env.num_envs, ctx.env.threads),
        policy_(vec_.action_space()) {
    obs_ = vec_.reset(derive_seed(ctx.seed, RngStream::kRandomPolicyEnvs));
  }

  int64_t interactions() const override { return interactions_; }

  void train_until(int64_t target, ScalarWriter& log) override {
    torch::NoGradGuard no_grad;
    while (interactions_ < target) {
      VecStep s = vec_.step(policy_.act(obs_, false));
      interactions_ += vec_.num_envs();
      for (const auto& e : s.episodes) {
        log.write(interactions_, "train/episode_return", e.ret);
        log.write(interactions_, "train/episode_length", static_cast<double>(e.length));
      }
      obs_ = std::move(s.obs);
    }
  }

  Policy& policy_for_view(int) override { return policy_; }
  // The envs' states and the observations acted on next, so a resumed run
  // continues the same episodes (actions come from torch's generator, which
  // the experiment saves).
  void save(CheckpointWriter& ckpt) override {
    ckpt.add_counter("interactions", interactions_);
    ckpt.add_json("env", vec_.save_state());
    for (size_t j = 0; j < obs_.views.size(); ++j) ckpt.add_tensor("obs." + std::to_string(j), obs_.views[j]);
    ckpt.add_tensor("obs.present", obs_.present);
    ckpt.add_tensor("obs.active", obs_.active);
  }
  void load(CheckpointReader& ckpt) override {
    interactions_ = ckpt.counter("interactions");
    // Checkpoints from before the env state was saved restart the episodes.
    if (!ckpt.has("json.env")) return;
    vec_.load_state(ckpt.json_value("env"));
    for (size_t j = 0; j < obs_.views.size(); ++j) obs_.views[j] = ckpt.tensor("obs." + std::to_string(j));
    obs_.present = ckpt.tensor("obs.present");
    obs_.active = ckpt.tensor("obs.active");
  }

 private:
  VecEnv vec_;
  RandomPolicy policy_;
  VecObs obs_;
  int64_t interactions_ = 0;
};

}  // namespace

std::unique_ptr<Trainer> make_random_trainer(ConfigReader& section, const TrainerContext& ctx) {
  section.finish();
  return std::make_unique<RandomTrainer>(ctx);
}

}  // namespace mvrl
