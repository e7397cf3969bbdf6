// MV-PT (paper algorithm 2): cross-view policy transfer through the learned
// multi-view model, written once over any Agent (agent.h): PPO ("mv-pt") and
// DDPG+HER for goal tasks ("mv-pt-ddpg-her", the paper's figure 5d).
//   1. Random rollouts observed in every view (D_rand; paper: 20 for Cartpole).
//   2. Fit the multi-view model (a VAE per view, the shared LSTM memory) on
//      what the agent observes of each view (DDPG+HER: the observation part;
//      the goals stay in the hidden-state frame, untouched by the views, and
//      enter the agent beside the latent).
//   3. The agent learns on the inferred latent s_t of the policy view: its
//      observation adapter is the model's encoder. An off-policy agent's
//      replay stores the raw observation part and encodes it when read
//      (ReplayEncoding), so the encoder can keep learning under it. The
//      agent's episodes join the data (D_RL, line 4) and the model keeps
//      training on them: `model_iterations` learner iterations every
//      `model_every` interactions (0: after every agent iteration).
//   4. In any other view the same policy acts on s_t inferred by that view's
//      encoder (the adapter picks the encoder by the scheduled view).
//   Optional, not in the paper (`target_policy_episodes` K > 0): after each
//   agent iteration the policy also runs K episodes for every other view and
//   that view's frames join the data, so the target encoders see states
//   near the policy's (with 100 random rollouts only they do not, and the
//   transfer fails on Hopper). `target_episodes_act_in` "target": the
//   policy acts in that view; "policy": it acts in the policy view while
//   the other view is recorded alongside.
// interactions() counts every env step: random rollouts and the agent's.
// Data-parallel (WORLD_SIZE > 1): each rank gathers its share of the random
// rollouts (as many as rollouts r, r + W, ... of the count, from seeds of
// its own; rank 0's are the serial run's first), runs its agent's rank
// (PPO: its shard of the envs, as DD-PPO; DDPG+HER: its own rollouts),
// records target_policy_episodes of its own (so W times the serial run's
// per iteration), and fits the one model on its data (each rank draws 1/W
// of every minibatch; gradients averaged); every count is the sum over
// ranks, so interactions() is the run's on every rank.
#include <chrono>

#include "algorithms/agent.h"
#include "algorithms/ddpg_her/ddpg_her_agent.h"
#include "algorithms/mv_pt/latent_model.h"
#include "algorithms/mv_pt/random_rollouts.h"
#include "algorithms/policy_export.h"
#include "algorithms/ppo/ppo_agent.h"
#include "algorithms/trainer.h"
#include "algorithms/trainer_support.h"
#include "core/distributed.h"

namespace mvrl {

namespace {

struct MvPtConfig {
  std::string method;  // "mv-pt" or "mv-pt-ddpg-her", for messages
  AgentRecipe agent;   // the policy learner
  int64_t random_rollouts = 20;  // episodes with the policy view
  int64_t target_rollouts = -1;  // episodes with the other views (-1: random_rollouts)
  int64_t policy_view = 0;
  int64_t pretrain_iterations = 100;  // learner iterations on the random rollouts
  int64_t model_iterations = 2;       // learner iterations per refit
  // Interactions between model refits (0: after every agent iteration; a
  // DDPG+HER iteration is a cycle, one interaction with one-step cycles).
  int64_t model_every = 0;
  // What the policy trains on: the posterior mean of s_t, or a draw from
  // q(s_t | o_t) (the policy then sees the encoder's uncertainty, which covers
  // part of the gap between two views' encoders). Test episodes use the mean.
  enum class PolicyLatent { kMean, kSample };
  PolicyLatent policy_latent = PolicyLatent::kSample;
  LatentModelOptions model;
  // Off (the paper): the agent's episodes hold the policy view only, so the
  // other views' encoders see nothing but the random rollouts. On (a
  // diagnostic, not few-shot): every view is recorded during the agent's
  // rollouts and the model trains on all of them.
  bool record_all_views = false;
  int64_t target_policy_episodes = 0;  // per other view and agent iteration (0: the paper)
  // Who acts in the target episodes: the target view's own policy (through
  // its encoder), or the policy view's, with every view recorded.
  enum class TargetActor { kTarget, kPolicy };
  TargetActor target_episodes_act_in = TargetActor::kTarget;
  // Not in the paper (0 = never): from this many interactions on the model
  // stops training (and no target episodes are recorded), so the latent
  // the policy reads stops moving under it.
  int64_t freeze_model_at = 0;
  // After the freeze, keep recording target episodes and run the
  // correspondence steps alone (model_iterations x correspondence_updates
  // per refit): the target views' encoders follow the policy's new states
  // while the latent the policy reads stays put.
  bool align_after_freeze = false;

  int64_t other_rollouts() const { return target_rollouts < 0 ? random_rollouts : target_rollouts; }
  bool sample_latent() const { return policy_latent == PolicyLatent::kSample; }
};

// An episode with each view's frames cut to the leading `dims` entries (what
// the agent observes of it); unchanged where they are the whole frame.
Episode observed_part(Episode e, const std::vector<int64_t>& dims) {
  for (size_t v = 0; v < dims.size(); ++v)
    if (e.frames[v].defined() && e.frames[v].size(1) != dims[v])
      e.frames[v] = e.frames[v].narrow(1, 0, dims[v]).contiguous();
  return e;
}

// The policy the trainer exposes: the agent's, with the latent tracked
// through the episode by its own tracker (the filtering posterior's memory).
class TrackedPolicy : public Policy {
 public:
  TrackedPolicy(Policy& inner, LatentTracker& tracker, LatentTracker*& active)
      : inner_(inner), tracker_(tracker), active_(active) {}
  torch::Tensor act(const VecObs& obs, bool deterministic) override {
    LatentTracker* before = active_;
    active_ = &tracker_;
    const torch::Tensor a = inner_.act(obs, deterministic);
    active_ = before;
    tracker_.advance(a);
    return a;
  }
  void episode_start(const torch::Tensor& starts) override {
    tracker_.restart(starts);
    inner_.episode_start(starts);
  }
  void to_script(PolicyScript& script) override {
    const LatentModel& model = tracker_.model();
    const int64_t preferred = tracker_.preferred();
    script.representation = [&model, preferred](PolicyScript& s, const std::vector<std::string>& views) {
      return model.to_script(s, preferred, views);
    };
    inner_.to_script(script);
  }

 private:
  Policy& inner_;
  LatentTracker& tracker_;
  LatentTracker*& active_;
};

class MvPtTrainer : public Trainer {
 public:
  MvPtTrainer(const MvPtConfig& c, const TrainerContext& ctx) : c_(c), ctx_(ctx), probe_(make_multi_view_env(ctx.env, ViewSchedule::all())) {
    const Space& actions = probe_->action_space();
    const std::vector<Space> observed = c.agent.observed_spaces(probe_->view_spaces());
    observed_dims_ = flat_sizes(observed);
    buffer_ = std::make_unique<EpisodeBuffer>(observed_dims_, actions.is_discrete(), actions.dim());
    model_ = std::make_unique<LatentModel>(c.model, observed, actions);
    train_tracker_ = std::make_unique<LatentTracker>(*model_, c.policy_view);
    test_tracker_ = std::make_unique<LatentTracker>(*model_, c.policy_view);
    active_ = train_tracker_.get();
    if (const auto group = data_parallel_group(); group && group->world_size() > 1) {
      group_ = group;
      model_->set_data_parallel(group);  // before the agent's own broadcast, in the same order on every rank
    }
    // The policy acts on the policy view either way (infer prefers it).
    auto vec = make_training_vec_env(
        ctx_.env, c.record_all_views ? ViewSchedule::all() : ViewSchedule::fixed(static_cast<int>(c.policy_view)),
        c.agent.num_envs);
    recorder_ = std::make_unique<EpisodeRecorder>(vec->num_envs(), vec->num_views());
    auto adapter = ObservationAdapter::function(
        [this](const VecObs& obs) { return active_->infer(obs, training_ && c_.sample_latent()); },
        model_->latent_dim());
    ReplayEncoding replay{ObservationAdapter::single(observed, static_cast<int>(c.policy_view)),
                          [this](const torch::Tensor& rows) {
                            return model_->infer(c_.policy_view, rows, training_ && c_.sample_latent());
                          }};
    agent_ = c.agent.make(adapter, std::move(vec), ctx.total_interactions, "train/",
                          derive_seed(ctx.seed, RngStream::kTrainEnvs), std::move(replay));
    agent_->set_step_observer([this](const VecObs& obs, const torch::Tensor& a, const VecStep& s) {
      for (Episode& e : recorder_->observe(obs, a, s)) buffer_->add(observed_part(std::move(e), observed_dims_));
      // A truncated episode's value bootstrap then reads its final
      // observation with a fresh memory (an approximation of the filter).
      train_tracker_->advance(a);
      train_tracker_->restart(s.terminated.logical_or(s.truncated));
    });
    test_policy_ = std::make_unique<TrackedPolicy>(agent_->policy(), *test_tracker_, active_);
    if (c.target_policy_episodes > 0)
      for (int v = 0; v < probe_->num_views(); ++v)
        if (v != c.policy_view)
          target_envs_.push_back(make_training_vec_env(
              ctx_.env, c_.target_episodes_act_in == MvPtConfig::TargetActor::kTarget ? ViewSchedule::fixed(v) : ViewSchedule::all(),
              1));
  }

  int64_t interactions() const override { return interactions_; }
  // The policy view sees every interaction; another view only the
  // transitions the model holds of it (its random rollouts, target episodes).
  std::vector<int64_t> view_interactions(int num_views) const override {
    std::vector<int64_t> n;
    for (int v = 0; v < num_views; ++v)
      n.push_back(v == c_.policy_view ? interactions_
                  : static_cast<size_t>(v) < view_totals_.size() ? view_totals_[static_cast<size_t>(v)]
                                                                  : 0);
    return n;
  }

  void train_until(int64_t target, ScalarWriter& log) override {
    using clock = std::chrono::steady_clock;
    if (!started_) {
      const auto t0 = clock::now();
      const uint64_t rank = group_ ? static_cast<uint64_t>(group_->rank()) : 0;
      const Space& actions = probe_->action_space();
      const std::vector<int64_t> full_dims = flat_sizes(probe_->view_spaces());
      EpisodeBuffer full(full_dims, actions.is_discrete(), actions.dim());
      EpisodeBuffer& into = full_dims == observed_dims_ ? *buffer_ : full;
      random_steps_ = gather_random_rollouts(ctx_.env, c_.random_rollouts, c_.other_rollouts(), c_.policy_view,
                                             derive_seed(ctx_.seed, RngStream::kRandomRollouts, rank << 32), into,
                                             group_.get());
      if (&into == &full)
        for (const Episode& e : full.episodes()) buffer_->add(observed_part(e, observed_dims_));
      interactions_ += random_steps_;
      const auto t1 = clock::now();
      model_->set_scaling(*buffer_);
      log_model(log, model_->fit(*buffer_, c_.pretrain_iterations));
      random_seconds_ += std::chrono::duration<double>(t1 - t0).count();
      model_seconds_ += std::chrono::duration<double>(clock::now() - t1).count();
      log.write(interactions_, "train/random_interactions", static_cast<double>(random_steps_));
      started_ = true;
      count_view_data();
    }
    while (interactions_ < target) {
      const int64_t before = interactions_;
      training_ = true;
      interactions_ += agent_->iterate(log, interactions_);
      training_ = false;
      // A refit whenever the count passes a multiple of model_every (a pure
      // function of the count, so a resumed run refits where the first did).
      const bool refit = c_.model_every == 0 || interactions_ / c_.model_every > before / c_.model_every;
      const bool frozen = c_.freeze_model_at > 0 && interactions_ >= c_.freeze_model_at;
      if (!refit || (frozen && !c_.align_after_freeze)) {
        count_view_data();
        continue;
      }
      if (!target_envs_.empty()) interactions_ += record_target_episodes(log);
      const auto t0 = clock::now();
      if (frozen) {
        // Only the other views' encoders move, toward the frozen policy view.
        const auto s = model_->correspond(*buffer_, c_.model_iterations * c_.model.correspondence_updates);
        if (s.updates > 0) log.write(interactions_, "model/L_c", s.loss);
      } else {
        log_model(log, model_->fit(*buffer_, c_.model_iterations));
      }
      model_seconds_ += std::chrono::duration<double>(clock::now() - t0).count();
      count_view_data();
    }
  }

  Policy& policy_for_view(int) override { return *test_policy_; }

  json timing() const override {
    const AgentTiming a = agent_->timing();
    const double total_s = a.rollout_s + a.update_s + model_seconds_ + random_seconds_;
    json t = {{"random_rollout_s", random_seconds_},
              {"model_data_transitions", view_totals_.empty() ? transitions_per_view(*buffer_, nullptr) : view_totals_},
              {"rollout_s", a.rollout_s},
              {"policy_update_s", a.update_s},
              {"model_update_s", model_seconds_},
              {"policy_updates", a.updates},
              {"model_updates", model_->updates()},
              {"random_interactions", random_steps_},
              {"target_policy_interactions", target_steps_},
              {"policy_seconds_per_update", a.updates ? a.update_s / static_cast<double>(a.updates) : 0.0},
              {"model_updates_per_s", model_seconds_ > 0 ? static_cast<double>(model_->updates()) / model_seconds_ : 0.0},
              {"interactions_per_s", total_s > 0 ? static_cast<double>(interactions_) / total_s : 0.0}};
    t.update(agent_->details());
    return t;
  }

  std::string description() const override { return c_.agent.description; }

  void save(CheckpointWriter& ckpt) override {
    // With the episodes still running (recorder.), so that a resumed run's
    // data is the uninterrupted run's.
    ckpt.add_counter("interactions", interactions_);
    ckpt.add_counter("random_steps", random_steps_);
    ckpt.add_counter("started", started_ ? 1 : 0);
    ckpt.add_counter("target_calls", target_calls_);
    ckpt.add_counter("target_steps", target_steps_);
    agent_->save(ckpt, "agent.");
    model_->save(ckpt, "mvm.");
    buffer_->save(ckpt, "data.");
    train_tracker_->save(ckpt, "tracker.");
    if (group_) ckpt.add_tensor("data_parallel.view_totals", torch::tensor(view_totals_, torch::kInt64));
    recorder_->save(ckpt, "recorder.");
  }

  void load(CheckpointReader& ckpt) override {
    interactions_ = ckpt.counter("interactions");
    random_steps_ = ckpt.counter("random_steps");
    started_ = ckpt.counter("started") != 0;
    // Checkpoints from before target_policy_episodes (and mv-pt-ddpg-her's) have neither counter.
    target_calls_ = ckpt.has("counter.target_calls") ? ckpt.counter("target_calls") : 0;
    target_steps_ = ckpt.has("counter.target_steps") ? ckpt.counter("target_steps") : 0;
    agent_->load(ckpt, "agent.");
    model_->load(ckpt, "mvm.");
    // mv-pt-ddpg-her wrote no data before its random rollouts.
    if (started_ || ckpt.has_tensor("data.lengths")) buffer_->load(ckpt, "data.");
    train_tracker_->load(ckpt, "tracker.");
    // One process: its own data (such checkpoints hold no totals).
    view_totals_ = transitions_per_view(*buffer_, nullptr);
    // mv-pt-ddpg-her named the data-parallel totals "data_totals" before the two were one trainer.
    const std::string totals = ckpt.has_tensor("data_totals") ? "data_totals" : "data_parallel.view_totals";
    if (group_ && ckpt.has_tensor(totals)) {
      const torch::Tensor t = ckpt.tensor(totals);
      for (int64_t v = 0; v < t.numel() && v < static_cast<int64_t>(view_totals_.size()); ++v)
        view_totals_[static_cast<size_t>(v)] = t[v].item<int64_t>();
    }
    // Checkpoints from before the recorder was saved (and mv-pt-ddpg-her's,
    // whose agent recorded its own episodes): the episodes running then join
    // the data from the resumed step on, a contiguous part of each.
    recorder_->load(ckpt, "recorder.");
  }

 private:
  // K whole episodes of the current policy for each other view (only that
  // view observed, or every view with the policy acting in its own), into
  // the data; returns their env steps.
  int64_t record_target_episodes(ScalarWriter& log) {
    int64_t steps = 0;
    for (size_t k = 0; k < target_envs_.size(); ++k) {
      VecEnv& env = *target_envs_[k];
      EpisodeRecorder recorder(env.num_envs(), env.num_views());
      // Rank r > 0 (data-parallel) resets from seeds of its own, past every single-process call's.
      const uint64_t rank = group_ ? static_cast<uint64_t>(group_->rank()) : 0;
      VecObs obs = env.reset(derive_seed(ctx_.seed, RngStream::kEpisodeResets,
                                         static_cast<uint64_t>(target_calls_) * 64 + k + (rank << 32)));
      int64_t episodes = 0;
      test_policy_->episode_start(torch::ones({env.num_envs()}, torch::kBool));
      while (episodes < c_.target_policy_episodes) {
        const torch::Tensor a = test_policy_->act(obs, false);
        VecStep s = env.step(a);
        test_policy_->episode_start(s.terminated.logical_or(s.truncated));
        ++steps;
        for (Episode& e : recorder.observe(obs, a, s)) {
          buffer_->add(observed_part(std::move(e), observed_dims_));
          ++episodes;
        }
        obs = std::move(s.obs);
      }
    }
    ++target_calls_;
    if (group_) steps = static_cast<int64_t>(group_->sum(static_cast<double>(steps), "the target episodes' steps"));
    target_steps_ += steps;
    log.write(interactions_ + steps, "train/target_policy_interactions", static_cast<double>(target_steps_));
    return steps;
  }

  // Every view's transitions in the model's data, all ranks' when data-parallel (the ranks are in step here).
  void count_view_data() { view_totals_ = transitions_per_view(*buffer_, group_.get()); }

  void log_model(ScalarWriter& log, const ModelStats& stats) {
    for (const auto& [k, v] : stats) log.write(interactions_, "model/" + k, v);
  }

  MvPtConfig c_;
  TrainerContext ctx_;
  std::unique_ptr<MultiViewEnv> probe_;  // spaces only
  std::vector<int64_t> observed_dims_;   // what the agent observes of each view: the model's views
  std::unique_ptr<EpisodeBuffer> buffer_;
  std::unique_ptr<LatentModel> model_;
  // The filtering posterior's memory: of the agent's rollouts, and of test
  // and target episodes; the adapter reads the active one.
  std::unique_ptr<LatentTracker> train_tracker_, test_tracker_;
  LatentTracker* active_ = nullptr;
  std::unique_ptr<TrackedPolicy> test_policy_;
  std::unique_ptr<EpisodeRecorder> recorder_;
  std::unique_ptr<Agent> agent_;
  std::vector<std::unique_ptr<VecEnv>> target_envs_;  // one per other view (target_policy_episodes > 0)
  int64_t target_calls_ = 0, target_steps_ = 0;
  std::shared_ptr<DataParallelGroup> group_;  // data-parallel ranks (null: one process)
  std::vector<int64_t> view_totals_;          // count_view_data()
  bool started_ = false;
  bool training_ = false;  // inside an agent iteration (collection and update), not a test episode
  int64_t interactions_ = 0, random_steps_ = 0;
  double random_seconds_ = 0, model_seconds_ = 0;
};

// The keys every MV-PT reads beside its agent's subsection (read by the caller).
MvPtConfig read_mv_pt_config(ConfigReader& section, const TrainerContext& ctx, AgentRecipe agent,
                             const std::string& method) {
  MvPtConfig c;
  c.method = method;
  c.agent = std::move(agent);
  const EnvConfig& env = ctx.env;
  const int64_t views = static_cast<int64_t>(env.view_names.size());
  c.random_rollouts = section.integer("random_rollouts", c.random_rollouts, Range::closed(1, 1 << 20));
  c.target_rollouts = section.integer("target_rollouts", c.target_rollouts, Range::closed(-1, 1 << 20));
  c.policy_view = section.integer("policy_view", c.policy_view, Range::closed(0, static_cast<double>(views - 1)));
  c.pretrain_iterations = section.integer("pretrain_iterations", c.pretrain_iterations, Range::at_least(0));
  c.model_iterations = section.integer("model_iterations", c.model_iterations, Range::at_least(0));
  c.model_every = section.integer("model_every", c.model_every, Range::at_least(0));
  c.policy_latent = section.choice("policy_latent", c.policy_latent,
                                   {{"mean", MvPtConfig::PolicyLatent::kMean}, {"sample", MvPtConfig::PolicyLatent::kSample}});
  auto model = section.object_or_empty("model");
  c.model = read_latent_model_options(model);
  model.finish();
  c.record_all_views = section.boolean("record_all_views", c.record_all_views);
  c.target_policy_episodes = section.integer("target_policy_episodes", c.target_policy_episodes, Range::closed(0, 1000));
  c.target_episodes_act_in = section.choice("target_episodes_act_in", c.target_episodes_act_in,
                                           {{"target", MvPtConfig::TargetActor::kTarget}, {"policy", MvPtConfig::TargetActor::kPolicy}});
  c.freeze_model_at = section.integer("freeze_model_at", c.freeze_model_at, Range::at_least(0));
  c.align_after_freeze = section.boolean("align_after_freeze", c.align_after_freeze);
  if (c.align_after_freeze && (c.freeze_model_at == 0 || c.model.correspondence_updates == 0))
    section.fail("align_after_freeze", "needs freeze_model_at > 0 and model.correspondence_updates > 0");
  // An off-policy agent's replay encodes stored rows one by one, without the
  // memory state a filtering posterior reads.
  if (c.agent.off_policy && c.model.filtering_posterior)
    section.fail("model.filtering_posterior", method + " encodes replayed rows without their history; "
                                                       "the filtering posterior is for mv-pt and mv-mb");
  // Data-parallel: every rank gathers its share of the random rollouts, and fits on its own data.
  if (const auto group = data_parallel_group(); group && group->world_size() > 1) {
    const int64_t world = group->world_size();
    if (c.random_rollouts < world)
      section.fail("random_rollouts", "must be at least WORLD_SIZE=" + std::to_string(world) +
                                          " (every data-parallel rank gathers its share), got " +
                                          std::to_string(c.random_rollouts));
    if (c.other_rollouts() > 0 && c.other_rollouts() < world)
      section.fail("target_rollouts", "must be 0 or at least WORLD_SIZE=" + std::to_string(world) +
                                          " (every data-parallel rank gathers its share), got " +
                                          std::to_string(c.other_rollouts()));
  }
  if (env.schedule.dropout > 0 || env.schedule.kind != ViewSchedule::Kind::All)
    section.fail("policy_view", method + " trains its policy in one view; give the env the schedule \"all\" without "
                                         "dropout (test schedules come from the evaluation)");
  section.finish();
  return c;
}

}  // namespace

std::unique_ptr<Trainer> make_mvpt_trainer(ConfigReader& section, const TrainerContext& ctx) {
  auto ppo = section.object_or_empty("ppo");
  AgentRecipe agent = ppo_agent_recipe(read_ppo_config(ppo));
  ppo.finish();
  return std::make_unique<MvPtTrainer>(read_mv_pt_config(section, ctx, std::move(agent), "mv-pt"), ctx);
}

std::unique_ptr<Trainer> make_mvpt_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx) {
  auto ddpg = section.object_or_empty("ddpg-her");
  AgentRecipe agent = ddpg_her_agent_recipe(read_ddpg_her_config(ddpg), ctx.env);
  ddpg.finish();
  return std::make_unique<MvPtTrainer>(read_mv_pt_config(section, ctx, std::move(agent), "mv-pt-ddpg-her"), ctx);
}

}  // namespace mvrl
