// MV-MB (paper algorithm 1): model predictive control in the learned
// multi-view model. Random rollouts first (D_rand), then per iteration: fit
// the model on everything gathered, run one training episode (at most
// `episode_steps` steps) in which every step infers s_t from the available
// view, plans an action sequence through the memory with the configured
// planner scored by the env's TaskModel on the decoded task-view
// observation, executes the first action and advances the memory; the
// episode joins the data (D_RL). Data-parallel over ranks as MV-PT is
// (mvrl_model_based with WORLD_SIZE > 1; docs/scaling.md).
#include <chrono>
#include <cstdlib>
#include <iostream>

#include "algorithms/mv_mb/latent_dynamics.h"
#include "algorithms/mv_pt/random_rollouts.h"
#include "algorithms/trainer.h"
#include "core/distributed.h"

namespace mvrl {

namespace {

struct MvMbConfig {
  int64_t random_rollouts = 5;
  int64_t episode_steps = 40;  // the paper's training rollouts: at most 40 steps (0: the env's limit)
  int64_t task_view = 0;       // the view whose decoder gives the task's observation
  int64_t pretrain_iterations = 50;  // learner iterations on the random rollouts
  int64_t model_iterations = 10;     // learner iterations after each training episode
  int64_t diagnostic_horizon = 10;   // open-loop prediction error logged after every fit (0: off)
  // "episode": plan from the memory carried through the episode (the paper's
  // h_t); "reset": plan every step from a fresh memory, as the learner trains
  // it (windows of learner.length steps from a zero state), for tasks whose
  // single observation is the full state.
  enum class PlanMemory { kEpisode, kReset };
  PlanMemory plan_memory = PlanMemory::kEpisode;
  TaskReward task_reward = TaskReward::kTask;  // what the planner scores: the env's reward or a dense surrogate
  Imagination imagination = Imagination::mean;  // how planned rollouts advance (latent_dynamics.h)
  LatentModelOptions model;
  json planner = json::object();
};

// Acts by MPC: one planner and one memory state per env row.
class MpcPolicy : public Policy {
 public:
  MpcPolicy(LatentModel& model, const MvMbConfig& c, const Space& action_space, TaskModel task)
      : model_(model), dynamics_(model, c.task_view, c.imagination), c_(c), space_(action_space), task_(std::move(task)) {}

  torch::Tensor act(const VecObs& obs, bool /*deterministic*/) override {
    torch::NoGradGuard no_grad;
    const int64_t n = obs.present.size(0);
    ensure(n);
    // The filtering posterior reads the memory carried through the episode.
    const torch::Tensor z = model_.infer(obs, c_.task_view, false, memory_.h);
    if (c_.plan_memory == MvMbConfig::PlanMemory::kReset) memory_ = model_.model()->memory->initial_state(n);
    const torch::Tensor states = dynamics_.pack(z, memory_);
    std::vector<torch::Tensor> actions;
    double predicted = 0;
    for (int64_t i = 0; i < n; ++i) {
      const Plan p = planners_[static_cast<size_t>(i)]->plan(dynamics_, states[i], task_);
      actions.push_back(p.actions[0]);
      predicted += p.predicted_return;
    }
    last_predicted_ = predicted / static_cast<double>(n);
    const torch::Tensor a = torch::stack(actions);
    model_.model()->memory->step(z, a, memory_);  // h_{t+1} from (s_t, a_t)
    ++plans_;
    return a;
  }

  void episode_start(const torch::Tensor& starts) override {
    const int64_t n = starts.size(0);
    ensure(n);
    const torch::Tensor keep = (~starts.to(torch::kBool)).to(torch::kFloat32).unsqueeze(1);
    memory_ = {memory_.h * keep, memory_.c * keep};
    for (int64_t i = 0; i < n; ++i)
      if (starts[i].item<bool>()) planners_[static_cast<size_t>(i)]->reset();
  }

  double last_predicted_return() const { return last_predicted_; }
  int64_t plans() const { return plans_; }

 private:
  void ensure(int64_t n) {
    if (static_cast<int64_t>(planners_.size()) == n) return;
    planners_.clear();
    for (int64_t i = 0; i < n; ++i) {
      ConfigReader r(c_.planner, "mv-mb.planner");
      planners_.push_back(make_planner(r, space_));
    }
    memory_ = model_.model()->memory->initial_state(n);
  }

  LatentModel& model_;
  LatentDynamics dynamics_;
  MvMbConfig c_;
  Space space_;
  TaskModel task_;
  std::vector<std::unique_ptr<Planner>> planners_;
  MemoryState memory_;
  double last_predicted_ = 0;
  int64_t plans_ = 0;
};

class MvMbTrainer : public Trainer {
 public:
  MvMbTrainer(const MvMbConfig& c, const TrainerContext& ctx)
      : c_(c), ctx_(ctx), train_env_(ctx.env), probe_(make_multi_view_env(ctx.env)),
        buffer_(flat_sizes(probe_->view_spaces()), probe_->action_space().is_discrete(), probe_->action_space().dim()),
        model_(c.model, probe_->view_spaces(), probe_->action_space()),
        task_(make_task_model(ctx.env.name, c.task_reward)) {
    if (c.episode_steps > 0) train_env_.options["max_episode_steps"] = c.episode_steps;
    vec_ = std::make_unique<VecEnv>([this] { return make_multi_view_env(train_env_); }, 1, 1);
    recorder_ = std::make_unique<EpisodeRecorder>(1, vec_->num_views());
    policy_ = std::make_unique<MpcPolicy>(model_, c_, vec_->action_space(), task_);
    eval_policy_ = std::make_unique<MpcPolicy>(model_, c_, vec_->action_space(), task_);
    if (const auto group = data_parallel_group(); group && group->world_size() > 1) {
      group_ = group;
      model_.set_data_parallel(group);  // rank 0's parameters on every rank, averaged gradients from now on
    }
  }

  int64_t interactions() const override { return interactions_; }
  int64_t training_rollouts() const override { return started_ ? c_.random_rollouts + iterations_ : 0; }

  void train_until(int64_t target, ScalarWriter& log) override {
    using clock = std::chrono::steady_clock;
    // Data-parallel (WORLD_SIZE > 1): every rank gathers its share of the
    // random rollouts and runs a training episode of its own per round (rank
    // 0's seeds are a one-process run's), and the model fits on every rank's
    // data with averaged gradients; interactions and rollouts count every
    // rank's, so all ranks take the same rounds.
    const uint64_t rank = group_ ? static_cast<uint64_t>(group_->rank()) : 0;
    if (!started_) {
      // Random rollouts under the same step cap as the training ones (the paper: at most 40 steps each).
      interactions_ += gather_random_rollouts(train_env_, c_.random_rollouts, c_.random_rollouts, c_.task_view,
                                              derive_seed(ctx_.seed, RngStream::kRandomRollouts, rank << 32), buffer_,
                                              group_.get());
      model_.set_scaling(buffer_);
      const auto t0 = clock::now();
      log_model(log, model_.fit(buffer_, c_.pretrain_iterations));
      model_seconds_ += std::chrono::duration<double>(clock::now() - t0).count();
      obs_ = vec_->reset(derive_seed(ctx_.seed, RngStream::kMpcEnv, rank << 32));
      starts_ = torch::ones({1}, torch::kBool);
      started_ = true;
    }
    while (interactions_ < target) {
      // One training episode by MPC (on each rank), then refit on all data.
      const auto t0 = clock::now();
      bool ended = false;
      double predicted = 0;
      int64_t steps = 0;
      while (!ended) {
        policy_->episode_start(starts_);
        const torch::Tensor a = policy_->act(obs_, true);
        predicted += policy_->last_predicted_return();
        VecStep s = vec_->step(a);
        ++steps;
        for (Episode& e : recorder_->observe(obs_, a, s)) buffer_.add(std::move(e));
        for (const auto& e : s.episodes) {
          log.write(interactions_ + steps, "train/episode_return", e.ret);
          log.write(interactions_ + steps, "train/episode_length", static_cast<double>(e.length));
        }
        ended = s.terminated[0].item<bool>() || s.truncated[0].item<bool>();
        starts_ = s.terminated | s.truncated;
        obs_ = std::move(s.obs);
      }
      interactions_ += group_ ? static_cast<int64_t>(group_->sum(static_cast<double>(steps), "the episodes' steps")) : steps;
      iterations_ += group_ ? group_->world_size() : 1;
      log.write(interactions_, "train/predicted_return", predicted / static_cast<double>(steps));
      const auto t1 = clock::now();
      log_model(log, model_.fit(buffer_, c_.model_iterations));
      plan_seconds_ += std::chrono::duration<double>(t1 - t0).count();
      model_seconds_ += std::chrono::duration<double>(clock::now() - t1).count();
    }
  }

  Policy& policy_for_view(int) override { return *eval_policy_; }

  json timing() const override {
    return {{"plan_and_act_s", plan_seconds_},
            {"model_update_s", model_seconds_},
            {"iterations", iterations_},
            {"model_updates", model_.updates()},
            {"plans", policy_->plans()}};
  }

  void save(CheckpointWriter& ckpt) override {
    // Saved between episodes (train_until returns after one ends).
    ckpt.add_counter("interactions", interactions_);
    ckpt.add_counter("iterations", iterations_);
    ckpt.add_counter("started", started_ ? 1 : 0);
    model_.save(ckpt, "mvm.");
    buffer_.save(ckpt, "data.");
    if (started_) ckpt.add_json("env", vec_->save_state());
    for (size_t j = 0; j < obs_.views.size(); ++j) ckpt.add_tensor("obs." + std::to_string(j), obs_.views[j]);
    if (started_) {
      ckpt.add_tensor("obs.present", obs_.present);
      ckpt.add_tensor("obs.active", obs_.active);
    }
  }

  void load(CheckpointReader& ckpt) override {
    interactions_ = ckpt.counter("interactions");
    iterations_ = ckpt.counter("iterations");
    started_ = ckpt.counter("started") != 0;
    model_.load(ckpt, "mvm.");
    buffer_.load(ckpt, "data.");
    if (!started_) return;
    vec_->load_state(ckpt.json_value("env"));
    obs_.views.resize(static_cast<size_t>(vec_->num_views()));
    for (size_t j = 0; j < obs_.views.size(); ++j) obs_.views[j] = ckpt.tensor("obs." + std::to_string(j));
    obs_.present = ckpt.tensor("obs.present");
    obs_.active = ckpt.tensor("obs.active");
    starts_ = torch::ones({1}, torch::kBool);
  }

 private:
  void log_model(ScalarWriter& log, const ModelStats& stats) {
    for (const auto& [k, v] : stats) log.write(interactions_, "model/" + k, v);
    const int64_t H = c_.diagnostic_horizon;
    if (H <= 0) return;
    const LatentModel::OpenLoopError e = model_.open_loop_error(buffer_, c_.task_view, H, 256);
    if (!e.model.defined()) return;
    const std::string h = std::to_string(H);
    log.write(interactions_, "model/reconstruction_rmse", e.reconstruction.mean().item<double>());
    log.write(interactions_, "model/open_loop_rmse_1", e.model[0].mean().item<double>());
    log.write(interactions_, "model/open_loop_rmse_" + h, e.model[H - 1].mean().item<double>());
    log.write(interactions_, "model/hold_rmse_" + h, e.hold[H - 1].mean().item<double>());
    if (std::getenv("MVRL_DEBUG_MODEL"))
      std::cerr << "recon " << e.reconstruction << "\nstep1 " << e.model[0] << "\nstepH " << e.model[H - 1] << "\nhold " << e.hold[H - 1] << "\n";
  }

  MvMbConfig c_;
  TrainerContext ctx_;
  EnvConfig train_env_;
  std::unique_ptr<MultiViewEnv> probe_;
  EpisodeBuffer buffer_;
  LatentModel model_;
  TaskModel task_;
  std::unique_ptr<VecEnv> vec_;
  std::unique_ptr<EpisodeRecorder> recorder_;
  std::unique_ptr<MpcPolicy> policy_, eval_policy_;
  VecObs obs_;
  torch::Tensor starts_;
  bool started_ = false;
  int64_t interactions_ = 0, iterations_ = 0;
  double plan_seconds_ = 0, model_seconds_ = 0;
  std::shared_ptr<DataParallelGroup> group_;  // data-parallel ranks (null: one process)
};

}  // namespace

std::unique_ptr<Trainer> make_mvmb_trainer(ConfigReader& section, const TrainerContext& ctx) {
  MvMbConfig c;
  const int64_t views = static_cast<int64_t>(ctx.env.view_names.size());
  c.random_rollouts = section.integer("random_rollouts", c.random_rollouts, Range::closed(1, 1 << 20));
  if (const auto group = data_parallel_group(); group && c.random_rollouts < group->world_size())
    section.fail("random_rollouts", "must be at least WORLD_SIZE=" + std::to_string(group->world_size()) +
                                        " (every data-parallel rank gathers its share), got " +
                                        std::to_string(c.random_rollouts));
  c.episode_steps = section.integer("episode_steps", c.episode_steps, Range::at_least(0));
  c.task_view = section.integer("task_view", c.task_view, Range::closed(0, static_cast<double>(views - 1)));
  c.pretrain_iterations = section.integer("pretrain_iterations", c.pretrain_iterations, Range::at_least(0));
  c.model_iterations = section.integer("model_iterations", c.model_iterations, Range::at_least(0));
  c.diagnostic_horizon = section.integer("diagnostic_horizon", c.diagnostic_horizon, Range::closed(0, 1000));
  c.plan_memory = section.choice("plan_memory", c.plan_memory,
                                 {{"episode", MvMbConfig::PlanMemory::kEpisode}, {"reset", MvMbConfig::PlanMemory::kReset}});
  c.task_reward = section.choice("task_reward", c.task_reward, task_reward_names());
  c.imagination = section.choice("imagination", c.imagination, imagination_names());
  auto model = section.object_or_empty("model");
  c.model = read_latent_model_options(model);
  model.finish();
  // Validated now (a bad planner fails before the run), kept resolved for the policies.
  auto planner = section.object_or_empty("planner");
  make_planner(planner, make_multi_view_env(ctx.env)->action_space());
  c.planner = planner.resolved();
  section.finish();
  make_task_model(ctx.env.name, c.task_reward);  // an env without a task model cannot be planned in
  return std::make_unique<MvMbTrainer>(c, ctx);
}

}  // namespace mvrl
