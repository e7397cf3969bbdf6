// MV-PT for goal tasks (parking, the paper's figure 5d): algorithm 2 with
// DDPG+HER as the policy learner. The multi-view model learns the views'
// observation parts (the goals stay in the hidden-state frame, untouched by
// the views, and enter DDPG+HER beside the latent as in the other parking
// methods); DDPG+HER in the policy view acts on s_t inferred from that
// view's observation part; test episodes in view j infer s_t with view j's
// encoder.
//   As algorithm 2 (line 4) the model trains on D_rand and D_RL: every
//   episode the agent stores joins the model's data (its policy-view frames
//   and actions), and `model_iterations` learner iterations run every
//   `model_every` interactions (0: after every DDPG+HER cycle). So that the
//   encoder can keep learning, the HER buffer stores the policy view's raw
//   observation part and encodes it at sample time (ReplayEncoding).
#include <chrono>

#include "algorithms/ddpg_her/ddpg_her_agent.h"
#include "algorithms/mv_pt/mv_pt_settings.h"
#include "algorithms/mv_pt/random_rollouts.h"
#include "algorithms/trainer.h"
#include "algorithms/trainer_support.h"
#include "core/distributed.h"

namespace mvrl {

namespace {

struct MvPtDdpgConfig : MvPtSettings {
  DdpgHerConfig ddpg;
  // Interactions between model refits (0: after every DDPG+HER cycle; with
  // one-step cycles that is a refit per interaction).
  int64_t model_every = 0;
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
      : c_(c), ctx_(ctx), proto_(make_goal_env(ctx.env, "mv-pt-ddpg-her")) {
    const GoalEnv* g = as_goal_env(*proto_);
    auto vec = make_training_vec_env(ctx_.env, ViewSchedule::fixed(static_cast<int>(c.policy_view)), c.ddpg.rollouts);
    parts_ = observation_part_spaces(vec->view_spaces(), g->goal_dim());
    for (const auto& s : parts_) part_dims_.push_back(s.flat_size());
    action_dim_ = vec->action_space().flat_size();
    model_ = std::make_unique<LatentModel>(c.model, parts_, vec->action_space());
    if (const auto group = data_parallel_group(); group && group->world_size() > 1) {
      group_ = group;
      model_->set_data_parallel(group);  // before the agent's own broadcast, in the same order on every rank
    }
    auto adapter = ObservationAdapter::function(
        [this](const VecObs& obs) { return model_->infer(obs, c_.policy_view, training_ && c_.sample_latent()); },
        model_->latent_dim());
    ReplayEncoding replay{ObservationAdapter::single(parts_, static_cast<int>(c.policy_view)),
                          [this](const torch::Tensor& rows) {
                            return model_->infer(c_.policy_view, rows, training_ && c_.sample_latent());
                          }};
    agent_ = std::make_unique<DdpgHerAgent>(c.ddpg, adapter, proto_, std::move(vec), ctx.total_interactions, "train/",
                                            derive_seed(ctx.seed, RngStream::kTrainEnvs), std::move(replay));
    agent_->set_episode_observer([this](const HerEpisode& e) { add_to_model_data(e); });
  }

  int64_t interactions() const override { return interactions_; }
  // The policy view sees every interaction; another view only the
  // transitions the model holds of it (its random rollouts).
  std::vector<int64_t> view_interactions(int num_views) const override {
    std::vector<int64_t> n;
    for (int v = 0; v < num_views; ++v)
      n.push_back(v == c_.policy_view                             ? interactions_
                  : static_cast<size_t>(v) < data_totals_.size() ? data_totals_[static_cast<size_t>(v)]
                                                                    : 0);
    return n;
  }

  void train_until(int64_t target, ScalarWriter& log) override {
    using clock = std::chrono::steady_clock;
    if (!started_) {
      const auto t0 = clock::now();
      std::vector<int64_t> full_dims;
      auto probe = make_multi_view_env(ctx_.env, ViewSchedule::all());
      for (const auto& s : probe->view_spaces()) full_dims.push_back(s.flat_size());
      EpisodeBuffer full(full_dims, false, action_dim_);
      const uint64_t rank = group_ ? static_cast<uint64_t>(group_->rank()) : 0;
      random_steps_ = gather_random_rollouts(ctx_.env, c_.random_rollouts, c_.other_rollouts(), c_.policy_view,
                                             derive_seed(ctx_.seed, RngStream::kRandomRollouts, rank << 32), full,
                                             group_.get());
      interactions_ += random_steps_;
      data_ = std::make_unique<EpisodeBuffer>(observation_parts(full, part_dims_, action_dim_));
      data_totals_ = transitions_per_view(*data_, group_.get());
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
      const int64_t before = interactions_;
      interactions_ += agent_->iterate(log, interactions_);
      training_ = false;
      if (group_) data_totals_ = transitions_per_view(*data_, group_.get());  // the ranks are in step here
      // A refit whenever the count passes a multiple of model_every (a pure
      // function of the count, so a resumed run refits where the first did).
      const bool refit = c_.model_every == 0 || interactions_ / c_.model_every > before / c_.model_every;
      if (c_.model_iterations > 0 && refit) {
        const auto t0 = clock::now();
        log_model(log, model_->fit(*data_, c_.model_iterations));
        model_seconds_ += std::chrono::duration<double>(clock::now() - t0).count();
      }
    }
  }

  Policy& policy_for_view(int) override { return agent_->policy(); }

  json timing() const override {
    json t = agent_->timing().to_json();
    t["random_rollout_s"] = random_seconds_;
    t["model_update_s"] = model_seconds_;
    t["model_updates"] = model_->updates();
    t["random_interactions"] = random_steps_;
    std::vector<int64_t> data;  // transitions the model can train on, per view
    for (int64_t v = 0; v < static_cast<int64_t>(part_dims_.size()); ++v) data.push_back(data_ ? data_->transitions(v) : 0);
    if (group_ && data_totals_.size() == data.size()) data = data_totals_;  // every rank's
    t["model_data_transitions"] = data;
    t["replay_row_dim"] = agent_->buffer().obs_dim();
    return t;
  }

  void save(CheckpointWriter& ckpt) override {
    ckpt.add_counter("interactions", interactions_);
    ckpt.add_counter("random_steps", random_steps_);
    ckpt.add_counter("started", started_ ? 1 : 0);
    agent_->save(ckpt, "agent.");
    model_->save(ckpt, "mvm.");
    if (data_) data_->save(ckpt, "data.");
    if (group_ && !data_totals_.empty()) ckpt.add_tensor("data_totals", torch::tensor(data_totals_, torch::kInt64));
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
      data_totals_.clear();
      // One process (its checkpoints hold no counts): its own data.
      if (ckpt.has_tensor("data_totals")) {
        const torch::Tensor t = ckpt.tensor("data_totals");
        for (int64_t v = 0; v < t.numel(); ++v) data_totals_.push_back(t[v].item<int64_t>());
      } else {
        for (int64_t v = 0; v < data_->num_views(); ++v) data_totals_.push_back(data_->transitions(v));
      }
    }
  }

 private:
  // D_RL: the stored episode's policy-view frames (rows and the last next
  // row) and its actions in the env's units, as the random rollouts hold them.
  void add_to_model_data(const HerEpisode& e) {
    Episode ep;
    ep.frames.resize(part_dims_.size());
    ep.frames[static_cast<size_t>(c_.policy_view)] = torch::cat({e.obs, e.obs_next.slice(0, -1)}).contiguous();
    ep.actions = agent_->to_env_actions(e.action).contiguous();
    data_->add(std::move(ep));
  }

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
  std::shared_ptr<DataParallelGroup> group_;  // data-parallel ranks (null: one process)
  std::vector<int64_t> data_totals_;          // each view's transitions in the model data, over every rank
};

}  // namespace

std::unique_ptr<Trainer> make_mvpt_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx) {
  MvPtDdpgConfig c;
  static_cast<MvPtSettings&>(c) = read_mv_pt_settings(section, ctx.env);
  auto ddpg = section.object_or_empty("ddpg-her");
  c.ddpg = read_ddpg_her_config(ddpg);
  ddpg.finish();
  c.model_every = section.integer("model_every", c.model_every, Range::at_least(0));
  // The replay encodes stored rows one by one, without the memory state a
  // filtering posterior reads.
  if (c.model.filtering_posterior)
    section.fail("model.filtering_posterior", "mv-pt-ddpg-her encodes replayed rows without their history; "
                                              "the filtering posterior is for mv-pt and mv-mb");
  section.finish();
  return std::make_unique<MvPtDdpgHerTrainer>(c, ctx);
}

}  // namespace mvrl
