// MV-PT for goal tasks (parking, the paper's figure 5d): algorithm 2 with
// DDPG+HER as the policy learner. The multi-view model learns the views'
// observation parts (the goals stay in the hidden-state frame, untouched by
// the views, and enter DDPG+HER beside the latent as in the other parking
// methods); DDPG+HER in the policy view acts on s_t inferred from that
// view's observation part; test episodes in view j infer s_t with view j's
// encoder.
//   Unlike the PPO variant the model trains on the random rollouts only
//   (pretrain_iterations, then model_iterations after every DDPG+HER cycle on
//   the same data): the HER buffer stores latents, so the policy's
//   transitions are not recorded as frames.
#include <chrono>

#include "algorithms/ddpg_her/ddpg_her_agent.h"
#include "algorithms/mv_pt/mv_pt_settings.h"
#include "algorithms/mv_pt/random_rollouts.h"
#include "algorithms/trainer.h"
#include "algorithms/trainer_support.h"

namespace mvrl {

namespace {

struct MvPtDdpgConfig : MvPtSettings {
  DdpgHerConfig ddpg;
};

// The random rollouts with each view's frames cut to its observation part.
EpisodeBuffer observation_parts(const EpisodeBuffer& full, const std::vector<int64_t>& dims, int64_t action_dim) {
  EpisodeBuffer out(dims, /*discrete=*/false, action_dim);  // DDPG+HER acts in a box
  for (const Episode& e : full.episodes()) {
    Episode cut{{}, e.actions};
    for (size_t v = 0; v < dims.size(); ++v)
      cut.frames.push_back(e.frames[v].defined() ? e.frames[v].narrow(1, 0, dims[v]).contiguous() : torch::Tensor());
    out.add(std::move(cut));
  }
  return out;
}

class MvPtDdpgHerTrainer : public Trainer {
 public:
  MvPtDdpgHerTrainer(const MvPtDdpgConfig& c, const TrainerContext& ctx)
      : c_(c), ctx_(ctx), proto_(make_env(ctx.env.name, ctx.env.options)) {
    const GoalEnv* g = as_goal_env(*proto_);
    if (!g) throw ConfigError("env.name: mv-pt-ddpg-her needs a goal-conditioned env (parking), got \"" +
                              ctx.env.name + "\"");
    auto vec = make_training_vec_env(ctx_.env, ViewSchedule::fixed(static_cast<int>(c.policy_view)), c.ddpg.rollouts);
    parts_ = observation_part_spaces(vec->view_spaces(), g->goal_dim());
    for (const auto& s : parts_) part_dims_.push_back(s.flat_size());
    action_dim_ = vec->action_space().flat_size();
    model_ = std::make_unique<LatentModel>(c.model, parts_, vec->action_space());
    auto adapter = ObservationAdapter::function(
        [this](const VecObs& obs) { return model_->infer(obs, c_.policy_view, training_ && c_.sample_latent()); },
        model_->latent_dim());
    agent_ = std::make_unique<DdpgHerAgent>(c.ddpg, adapter, proto_, std::move(vec), ctx.total_interactions, "train/",
                                            derive_seed(ctx.seed, 31));
  }

  int64_t interactions() const override { return interactions_; }

  void train_until(int64_t target, ScalarWriter& log) override {
    using clock = std::chrono::steady_clock;
    if (!started_) {
      const auto t0 = clock::now();
      std::vector<int64_t> full_dims;
      auto probe = make_multi_view_env(ctx_.env, ViewSchedule::all());
      for (const auto& s : probe->view_spaces()) full_dims.push_back(s.flat_size());
      EpisodeBuffer full(full_dims, false, action_dim_);
      random_steps_ = gather_random_rollouts(ctx_.env, c_.random_rollouts, c_.other_rollouts(), c_.policy_view,
                                             derive_seed(ctx_.seed, 41), full);
      interactions_ += random_steps_;
      data_ = std::make_unique<EpisodeBuffer>(observation_parts(full, part_dims_, action_dim_));
      const auto t1 = clock::now();
      model_->set_scaling(*data_);
      log_model(log, model_->fit(*data_, c_.pretrain_iterations));
      random_seconds_ += std::chrono::duration<double>(t1 - t0).count();
      model_seconds_ += std::chrono::duration<double>(clock::now() - t1).count();
      log.write(interactions_, "train/random_interactions", static_cast<double>(random_steps_));
      started_ = true;
    }
    while (interactions_ < target) {
      training_ = true;
      interactions_ += agent_->cycle(log, interactions_);
      training_ = false;
      if (c_.model_iterations > 0) {
        const auto t0 = clock::now();
        log_model(log, model_->fit(*data_, c_.model_iterations));
        model_seconds_ += std::chrono::duration<double>(clock::now() - t0).count();
      }
    }
  }

  Policy& policy_for_view(int) override { return agent_->policy(); }

  json timing() const override {
    json t = agents_timing(std::vector<const DdpgHerAgent*>{agent_.get()});
    t["random_rollout_s"] = random_seconds_;
    t["model_update_s"] = model_seconds_;
    t["model_updates"] = model_->updates();
    t["random_interactions"] = random_steps_;
    return t;
  }

  void save(CheckpointWriter& ckpt) override {
    ckpt.add_counter("interactions", interactions_);
    ckpt.add_counter("random_steps", random_steps_);
    ckpt.add_counter("started", started_ ? 1 : 0);
    agent_->save(ckpt, "agent.");
    model_->save(ckpt, "mvm.");
    if (data_) data_->save(ckpt, "data.");
  }

  void load(CheckpointReader& ckpt) override {
    interactions_ = ckpt.counter("interactions");
    random_steps_ = ckpt.counter("random_steps");
    started_ = ckpt.counter("started") != 0;
    agent_->load(ckpt, "agent.");
    model_->load(ckpt, "mvm.");
    if (started_) {
      data_ = std::make_unique<EpisodeBuffer>(part_dims_, false, action_dim_);
      data_->load(ckpt, "data.");
    }
  }

 private:
  void log_model(ScalarWriter& log, const ModelStats& stats) {
    for (const auto& [k, v] : stats) log.write(interactions_, "model/" + k, v);
  }

  MvPtDdpgConfig c_;
  TrainerContext ctx_;
  std::shared_ptr<const Env> proto_;
  std::vector<Space> parts_;         // the views' observation parts (what the model learns)
  std::vector<int64_t> part_dims_;
  int64_t action_dim_ = 0;
  std::unique_ptr<LatentModel> model_;
  std::unique_ptr<EpisodeBuffer> data_;
  std::unique_ptr<DdpgHerAgent> agent_;
  bool started_ = false;
  bool training_ = false;
  int64_t interactions_ = 0, random_steps_ = 0;
  double random_seconds_ = 0, model_seconds_ = 0;
};

}  // namespace

std::unique_ptr<Trainer> make_mvpt_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx) {
  MvPtDdpgConfig c;
  static_cast<MvPtSettings&>(c) = read_mv_pt_settings(section, ctx.env);
  auto ddpg = section.object_or_empty("ddpg-her");
  c.ddpg = read_ddpg_her_config(ddpg);
  ddpg.finish();
  section.finish();
  return std::make_unique<MvPtDdpgHerTrainer>(c, ctx);
}

}  // namespace mvrl
