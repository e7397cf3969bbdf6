#include "algorithms/policy_learning.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <csignal>
#include <fstream>
#include <thread>

#include "algorithms/evaluation.h"
#include "algorithms/trainer.h"
#include "core/checkpoint.h"
#include "core/device.h"
#include "core/distributed.h"
#include "core/plot.h"
#include "core/run_dir.h"
#include "core/run_loop.h"
#include "core/signals.h"
#include "core/worker_pool.h"

namespace mvrl {

namespace {

namespace fs = std::filesystem;

// Far beyond any run, and far from int64 overflow in the loop's arithmetic.
constexpr double kMaxInteractions = 1e15;

struct EvalConfig {
  int64_t every = 0;
  int episodes = 10;
  int num_envs = 5;
  bool deterministic = true;
};

// Sensor robustness after training: test episodes with every view observed
// while view `view`'s sensor fails with probability p per step.
struct RobustnessConfig {
  int view = 0;
  std::vector<double> p;  // empty: not run
  SensorFailure failure = SensorFailure::kZeros;
  int episodes = 10;
};

struct Experiment {
  std::string name;
  std::vector<int64_t> seeds;
  int threads = 1;
  std::string device;
  EnvConfig env;
  std::vector<std::string> methods;
  std::map<std::string, json> method_sections;  // raw, validated per run
  int64_t total_interactions = 0;
  double env_threshold = 0;  // the env's reward threshold, or "solved_return"
  double solved_success = 0;  // > 0: solved once every view's test success rate reaches it
  EvalConfig eval;
  int64_t checkpoint_every = 0;
  double checkpoint_minutes = 10;  // also a checkpoint whenever this much time has passed (0: off)
  bool plot = true;
  bool plot_logx = false;  // interactions on a log axis (the paper's figure 5)
  RobustnessConfig robustness;
  json resolved;
};

Experiment read_experiment(const json& config) {
  ConfigReader c(config);
  Experiment e;
  e.name = read_run_name(c);
  c.string("label", std::string());  // ignored here; plots read it
  e.seeds = c.integers("seeds", {0}, Range::at_least(0));
  if (e.seeds.empty()) c.fail("seeds", "expected at least one seed");
  e.threads = static_cast<int>(c.integer("threads", hardware_threads(), Range::closed(1, 256)));
  e.device = c.string("device", std::string("cpu"));
  auto env = c.object("env");
  e.env = read_env_config(env);
  e.methods = c.strings("methods", {"random"}, trainer_methods());
  if (e.methods.empty()) c.fail("methods", "expected at least one method");
  e.total_interactions = c.integer("total_interactions", Range::closed(1, kMaxInteractions));
  e.env_threshold = c.number("solved_return", make_env(e.env.name, e.env.options)->spec().reward_threshold);
  e.solved_success = c.number("solved_success", 0.0, Range::closed(0, 1));
  auto ev = c.object_or_empty("eval");
  e.eval.every = ev.integer("every", std::max<int64_t>(1, e.total_interactions / 10), Range::at_least(1));
  e.eval.episodes = static_cast<int>(ev.integer("episodes", 10, Range::closed(1, 100000)));
  e.eval.num_envs = static_cast<int>(ev.integer("num_envs", 5, Range::closed(1, 4096)));
  e.eval.deterministic = ev.boolean("deterministic", true);
  ev.finish();
  e.checkpoint_every = c.integer("checkpoint_every", 0, Range::at_least(0));
  e.checkpoint_minutes = c.number("checkpoint_minutes", 10.0, Range::at_least(0));
  e.plot = c.boolean("plot", true);
  e.plot_logx = c.boolean("plot_logx", false);
  if (c.has("robustness")) {
    auto rb = c.object("robustness");
    const double nv = static_cast<double>(e.env.view_names.size());
    e.robustness.view = static_cast<int>(rb.integer("view", 0, Range::closed(0, nv - 1)));
    e.robustness.p = rb.numbers("p", {0.0, 0.25, 0.5, 0.75, 1.0}, Range::closed(0, 1));
    e.robustness.failure = rb.choice("failure", e.robustness.failure, sensor_failure_names());
    e.robustness.episodes = static_cast<int>(rb.integer("episodes", 10, Range::closed(1, 100000)));
    rb.finish();
  }
  // Each method's own section, by the method's name ("ppo": {...}).
  for (const auto& m : e.methods) {
    auto sec = c.object_or_empty(m);
    e.method_sections[m] = config.contains(m) ? config[m] : json::object();
    (void)sec;  // validated when the trainer is built; resolved there
  }
  // Sections of methods left out of "methods" (--set methods=["ppo"] on a
  // comparison config) are accepted and not run.
  for (const auto& m : trainer_methods())
    if (config.contains(m) && !e.method_sections.count(m)) c.ignore(m);
  c.finish();
  e.resolved = c.resolved();
  return e;
}

struct RunOutcome {
  json summary;
  bool stopped = false;
  bool failed = false;  // a non-finite loss; summary says where
};

// What the evaluations of one run have found so far; checkpointed with it.
struct EvalRecord {
  // next_eval: the step of the next regular evaluation; last_eval_step: the
  // step of the last one done (the final evaluation at total_interactions
  // need not fall on a multiple of eval.every).
  int64_t next_eval = 0, last_eval_step = -1;
  json last_eval = json::object(), last_success = json::object();
  int64_t solved_at = -1, solved_target_view = -1;
  // Per view: the first evaluation at the threshold in that view, in both
  // counts (every interaction, and that view's own: view_interactions()).
  json view_solved = json::object();
  double solved_wall = -1;

  void save(CheckpointWriter& ck) const {
    ck.add_counter("next_eval", next_eval);
    ck.add_counter("last_eval_step", last_eval_step);
    ck.add_json("last_eval", last_eval);
    ck.add_json("last_success", last_success);
    ck.add_counter("solved_at", solved_at);
    ck.add_json("view_solved", view_solved);
    ck.add_counter("solved_target_view", solved_target_view);
    ck.add_json("solved_wall", solved_wall);
  }
  void load(CheckpointReader& ck, int64_t interactions) {
    next_eval = ck.counter("next_eval");
    // Checkpoints from before last_eval_step were written right after an evaluation.
    last_eval_step = ck.has("counter.last_eval_step") ? ck.counter("last_eval_step") : interactions;
    last_eval = ck.json_value("last_eval");
    if (ck.has("json.last_success")) last_success = ck.json_value("last_success");
    solved_at = ck.counter("solved_at");
    if (ck.has("json.view_solved")) view_solved = ck.json_value("view_solved");
    if (ck.has("counter.solved_target_view")) solved_target_view = ck.counter("solved_target_view");
    solved_wall = ck.json_value("solved_wall").get<double>();
  }
};

// One method and seed: a trainer, trained one iteration at a time and
// tested in every view every eval.every interactions.
class PolicyLearningJob : public RunJob {
 public:
  // `evaluates` false: a data-parallel rank > 0, which only keeps rank 0's
  // evaluation cadence (rank 0 tests, logs and decides "solved").
  PolicyLearningJob(const Experiment& x, std::unique_ptr<Trainer> trainer, int64_t seed, bool evaluates = true)
      : x_(x), trainer_(std::move(trainer)), seed_(static_cast<uint64_t>(seed)), evaluates_(evaluates) {}

  Trainer& trainer() { return *trainer_; }
  const EvalRecord& record() const { return record_; }

  int64_t progress() const override { return trainer_->interactions(); }
  bool finished() const override { return trainer_->interactions() >= x_.total_interactions; }
  void advance(ScalarWriter& log) override {
    trainer_->train_until(trainer_->interactions() + 1, log);
    note_.clear();
  }
  bool evaluation_due() const override {
    const int64_t i = trainer_->interactions();
    return i >= record_.next_eval || (i >= x_.total_interactions && record_.last_eval_step < i);
  }
  bool evaluate(ScalarWriter& log, const RunClock& clock) override;
  std::string progress_note() const override { return note_; }
  std::string description() const override { return trainer_->description(); }
  std::string finish_note() const override {
    if (!evaluates_) return "done (rank 0 evaluates)";
    return "eval " + (record_.last_eval.contains("mean") ? record_.last_eval["mean"].dump() : "-");
  }
  void save(CheckpointWriter& ck) override {
    trainer_->save(ck);
    record_.save(ck);
  }
  void load(CheckpointReader& ck) override {
    trainer_->load(ck);
    record_.load(ck, trainer_->interactions());
  }

 private:
  const Experiment& x_;
  std::unique_ptr<Trainer> trainer_;
  uint64_t seed_;
  bool evaluates_;
  EvalRecord record_;
  std::string note_;
};

// One evaluation: test episodes in every view. Its rows are written
// together at the end, so a stop in the middle leaves none of them (and
// the resumed run evaluates again).
bool PolicyLearningJob::evaluate(ScalarWriter& log, const RunClock& clock) {
  const int64_t step = trainer_->interactions();
  if (!evaluates_) {  // rank 0 decided it is due (RunLoop); this rank keeps the cadence
    record_.last_eval_step = step;
    record_.next_eval = (step / x_.eval.every + 1) * x_.eval.every;
    return true;
  }
  const int nv = static_cast<int>(x_.env.view_names.size());
  // Stochastic test policies draw from torch's generator: a stop in the
  // middle puts it back, so the checkpoint holds the state the evaluation
  // started from and the resumed run draws the same actions.
  auto generator = at::detail::getDefaultCPUGenerator();
  const torch::Tensor generator_state = generator.get_state();
  std::vector<std::pair<std::string, double>> rows;
  EvalRecord next = record_;
  double sum = 0, success_sum = 0, success_min = 1;
  int success_views = 0;
  const std::vector<int64_t> counts = trainer_->view_interactions(nv);
  const int64_t target_view = *std::min_element(counts.begin(), counts.end());
  rows.push_back({"count/target_view_interactions", static_cast<double>(target_view)});
  for (int v = 0; v < nv; ++v) {
    // The same test episodes at every evaluation, so curves compare like with like.
    const uint64_t eval_seed = derive_seed(seed_, RngStream::kEvalEnvs, static_cast<uint64_t>(v));
    EvalResult r = mvrl::evaluate(trainer_->policy_for_view(v), x_.env, trainer_->eval_schedule(v), x_.eval.episodes,
                                  eval_seed, x_.eval.num_envs, x_.eval.deterministic);
    if (r.interrupted) {
      generator.set_state(generator_state);
      return false;
    }
    const std::string& name = x_.env.view_names[static_cast<size_t>(v)];
    rows.push_back({"eval/return/" + name, r.mean_return()});
    rows.push_back({"count/view_interactions/" + name, static_cast<double>(counts[v])});
    next.last_eval[name] = r.mean_return();
    const bool view_ok = x_.solved_success > 0 ? !r.successes.empty() && r.success_rate() >= x_.solved_success
                                               : x_.env_threshold != 0 && r.mean_return() >= x_.env_threshold;
    if (view_ok && !next.view_solved.contains(name))
      next.view_solved[name] = {{"interactions", step}, {"view_interactions", counts[v]}};
    sum += r.mean_return();
    // Goal-conditioned envs (parking) also report the test success rate.
    if (!r.successes.empty()) {
      rows.push_back({"eval/success/" + name, r.success_rate()});
      next.last_success[name] = r.success_rate();
      success_sum += r.success_rate();
      success_min = std::min(success_min, r.success_rate());
      ++success_views;
    }
  }
  rows.push_back({"eval/return/mean", sum / nv});
  next.last_eval["mean"] = sum / nv;
  if (success_views == nv) {
    rows.push_back({"eval/success/mean", success_sum / nv});
    next.last_success["mean"] = success_sum / nv;
  }
  for (const auto& [tag, value] : rows) log.write(step, tag, value);
  // The first evaluation at the env's "solved" return (CartPole-v0: 195).
  // With "solved_success" (parking: 0.9), the first with that success rate in every view instead.
  const bool solved = x_.solved_success > 0 ? success_views == nv && success_min >= x_.solved_success
                                            : x_.env_threshold != 0 && sum / nv >= x_.env_threshold;
  if (next.solved_at < 0 && solved) {
    next.solved_at = step;
    next.solved_target_view = target_view;
    next.solved_wall = clock.seconds();
  }
  // Each step is evaluated once, however far a training iteration overshoots.
  next.last_eval_step = step;
  next.next_eval = (step / x_.eval.every + 1) * x_.eval.every;
  record_ = std::move(next);
  note_ = "eval " + std::to_string(sum / nv);
  return true;
}

RunOutcome run_one(const Experiment& x, const std::string& method, int64_t seed, const std::string& dir,
                   bool resume) {
  // The run's own config: the experiment's (with every method's section
  // resolved), narrowed to this method and seed.
  json run_config = x.resolved;
  run_config.erase("seeds");
  run_config.erase("methods");
  run_config["seed"] = seed;
  run_config["method"] = method;
  // The plot legend: the experiment's label names a one-method experiment; with several methods it names none of them.
  if (!run_config.contains("label") || run_config["label"] == "" || x.methods.size() > 1) run_config["label"] = method;

  RunLoopOptions options;
  options.dir = dir;
  options.resume = resume;
  options.kind = "policy_learning";
  options.config = run_config;
  options.label = x.name + " " + method + " seed " + std::to_string(seed);
  options.total = x.total_interactions;
  options.checkpoint_every = x.checkpoint_every;
  options.checkpoint_minutes = x.checkpoint_minutes;
  // Data-parallel: rank r > 0 keeps its shard of the state (its envs) in
  // its own directory under the run's, and draws its own actions.
  options.group = data_parallel_group();
  const int rank = options.group ? options.group->rank() : 0;
  if (rank > 0) {
    options.dir = dir + "/rank_" + std::to_string(rank);
    options.label += " rank " + std::to_string(rank);
  }
  PolicyLearningJob* job = nullptr;
  RunLoop loop(options, [&]() -> std::unique_ptr<RunJob> {
    torch::manual_seed(rank == 0 ? static_cast<uint64_t>(seed)
                                 : derive_seed(static_cast<uint64_t>(seed), RngStream::kDataParallelRank,
                                               static_cast<uint64_t>(rank)));
    ConfigReader section(x.method_sections.at(method), method);
    auto built = std::make_unique<PolicyLearningJob>(
        x, make_trainer(method, section, TrainerContext{x.env, static_cast<uint64_t>(seed), x.total_interactions}),
        seed, /*evaluates=*/rank == 0);
    job = built.get();
    return built;
  });
  const RunLoopResult result = loop.run();
  Trainer& trainer = job->trainer();
  const EvalRecord& record = job->record();
  RunOutcome out;
  if (rank > 0) {  // rank 0 writes the run's summary
    out.stopped = result.status == RunLoopResult::Status::kStopped;
    out.failed = result.status == RunLoopResult::Status::kFailed;
    return out;
  }
  if (result.status == RunLoopResult::Status::kFailed) {
    // This seed stops here; its last good checkpoint stays for inspection.
    std::fprintf(stderr, "%s seed %lld: %s (at %lld interactions; last checkpoint: %s)\n", method.c_str(),
                 static_cast<long long>(seed), result.error.c_str(), static_cast<long long>(trainer.interactions()),
                 result.last_checkpoint.empty() ? "none" : result.last_checkpoint.c_str());
    out.failed = true;
    out.summary = {{"method", method},
                   {"seed", seed},
                   {"status", "failed"},
                   {"error", result.error},
                   {"failed_at_interactions", trainer.interactions()},
                   {"last_checkpoint", result.last_checkpoint.empty() ? json(nullptr) : json(result.last_checkpoint)},
                   {"final_eval_return", record.last_eval},
                   {"final_eval_success", record.last_success}};
    write_json_atomic(loop.run_dir().summary_file(), out.summary);
    return out;
  }
  out.stopped = result.status == RunLoopResult::Status::kStopped;
  const int nv = static_cast<int>(x.env.view_names.size());
  json robustness = nullptr;
  if (!out.stopped && !x.robustness.p.empty()) {
    // Every view observed, one sensor failing; per-view agents act with the
    // failing view's agent (it has no other sensor to fall back on).
    robustness = {{"view", x.env.view_names[static_cast<size_t>(x.robustness.view)]},
                  {"failure", choice_name(x.robustness.failure, sensor_failure_names())}, {"p", x.robustness.p}, {"return", json::array()}};
    for (double p : x.robustness.p) {
      ViewSchedule sched = ViewSchedule::all();
      sched.dropout = p;
      sched.dropout_views = {x.robustness.view};
      sched.failure = x.robustness.failure;
      const uint64_t rs = derive_seed(static_cast<uint64_t>(seed), RngStream::kRobustnessEval);
      EvalResult r = evaluate(trainer.policy_for_view(x.robustness.view), x.env, sched, x.robustness.episodes, rs,
                              x.eval.num_envs, x.eval.deterministic);
      if (r.interrupted) {  // stopped before the summary: the resumed run redoes this part
        out.stopped = true;
        return out;
      }
      robustness["return"].push_back(r.mean_return());
    }
    std::fprintf(stderr, "robustness (%s failing, p -> return): %s\n", robustness["view"].get<std::string>().c_str(),
                 robustness["return"].dump().c_str());
  }
  // This session's training speed (rollouts + updates, evaluation excluded).
  const double training_seconds = loop.clock().session_seconds() - result.eval_seconds;
  const double training_rate =
      training_seconds > 0 ? static_cast<double>(trainer.interactions() - result.resumed_from) / training_seconds : 0.0;
  const bool solved = record.solved_at >= 0;
  out.summary = {{"method", method},
                 {"seed", seed},
                 {"status", "done"},
                 {"interactions", trainer.interactions()},
                 {"wall_time_s", loop.clock().seconds()},
                 {"final_eval_return", record.last_eval},
                 {"final_eval_success", record.last_success},
                 {"reward_threshold", x.env_threshold},
                 {"eval_time_s", result.eval_seconds},
                 {"training_interactions_per_s", training_rate},
                 {"timing", trainer.timing()},
                 {"solved_at_interactions", solved ? json(record.solved_at) : json(nullptr)},
                 // The same in the fewest interactions any one view was observed in (the few-shot count).
                 {"solved_at_target_view_interactions", solved ? json(record.solved_target_view) : json(nullptr)},
                 {"threshold_per_view", record.view_solved},
                 {"view_interactions", trainer.view_interactions(nv)},
                 {"solved_at_wall_time_s", solved ? json(record.solved_wall) : json(nullptr)}};
  if (!robustness.is_null()) out.summary["robustness"] = robustness;
  if (!out.stopped) write_json_atomic(loop.run_dir().summary_file(), out.summary);
  return out;
}

std::string run_dir_of(const std::string& root, const std::string& method, int64_t seed) {
  return root + "/" + method + "/seed_" + std::to_string(seed);
}

// Data-parallel training runs the PPO agents of "ppo" and "mv-mf" (DD-PPO,
// PpoAgent::set_data_parallel) and the DDPG+HER agents of "ddpg-her" and
// "mv-mf-ddpg-her" (DdpgHerAgent::set_data_parallel).
void check_data_parallel(const Experiment& x, const ExperimentArgs& args, const DistributedOptions& dist) {
  const std::string world = "WORLD_SIZE=" + std::to_string(dist.world_size);
  if (args.jobs > 1)
    throw std::invalid_argument("--jobs runs separate runs as processes; " + world +
                                " makes processes ranks of one run: use one or the other");
  for (const auto& m : x.methods)
    if (m != "ppo" && m != "mv-mf" && m != "ddpg-her" && m != "mv-mf-ddpg-her")
      throw std::invalid_argument("methods: \"" + m + "\" has no data-parallel training (" + world +
                                  "); it runs \"ppo\", \"mv-mf\", \"ddpg-her\" and \"mv-mf-ddpg-her\" "
                                  "(--set 'methods=[\"ppo\"]')");
}

// A data-parallel rank > 0: the same runs as rank 0, in lockstep with it
// (each run's collectives), keeping its shard in <run>/rank_<r>/. Rank 0
// holds the lock, writes the configs and summaries and aggregates.
int run_data_parallel_rank(const Experiment& x, const std::string& root, bool resume) {
  data_parallel_group()->barrier("the run directory opened by rank 0");
  install_stop_handler();
  for (const auto& m : x.methods)
    for (int64_t s : x.seeds) {
      const std::string dir = run_dir_of(root, m, s);
      // Rank 0 says which runs an earlier session finished (it holds their summaries).
      if (data_parallel_group()->from_main(0.0, "which runs are done") > 0) continue;
      const RunOutcome o = run_one(x, m, s, dir, resume);
      if (o.stopped) return 130;
    }
  return 0;
}

// One run of a --jobs parent, in its own process: the parent holds the run
// directory's lock and has written config.json. Exits 0 when the run is done
// or failed on a non-finite loss (its summary.json says which), 130 when stopped.
int run_worker(const Experiment& x, const std::string& root, const std::string& which) {
  const size_t colon = which.rfind(':');
  const std::string method = colon == std::string::npos ? "" : which.substr(0, colon);
  if (std::find(x.methods.begin(), x.methods.end(), method) == x.methods.end())
    throw std::invalid_argument("--worker " + which + ": expected METHOD:SEED with a method of the config");
  const int64_t seed = parse_int_flag("--worker", which.substr(colon + 1), INT64_MIN, INT64_MAX);
  if (std::find(x.seeds.begin(), x.seeds.end(), seed) == x.seeds.end())
    throw std::invalid_argument("--worker " + which + ": seed " + std::to_string(seed) + " is not in the config's seeds");
  install_stop_handler();
  stop_with_parent();
  const RunOutcome o = run_one(x, method, seed, run_dir_of(root, method, seed), /*resume=*/true);
  return o.stopped ? 130 : 0;
}

// --jobs: every run without a summary.json, as a child process of this
// executable (run_worker), at most `jobs` at a time. The caller then
// aggregates from the runs' summary.json files, as a resumed run does, so
// the experiment's summary and plots are those of a serial run.
int run_in_parallel(const Experiment& x, const std::string& root, int jobs) {
  std::vector<WorkerTask> tasks;
  const std::string exe = self_executable();
  for (const auto& m : x.methods)
    for (int64_t s : x.seeds) {
      const std::string dir = run_dir_of(root, m, s);
      if (fs::exists(dir + "/summary.json")) continue;
      fs::create_directories(dir);
      tasks.push_back({m + " seed " + std::to_string(s),
                       {exe, "--resume", root, "--worker", m + ":" + std::to_string(s)},
                       dir + "/worker.log"});
    }
  if (tasks.empty()) return 0;
  const unsigned cores = std::thread::hardware_concurrency();
  const int parallel = std::min<int>(jobs, static_cast<int>(tasks.size()));
  if (cores > 0 && static_cast<unsigned>(parallel * x.threads) > cores)
    std::fprintf(stderr, "warning: --jobs %d x threads %d = %d threads on %u cores: the runs will slow each other "
                 "(set \"threads\" to %u or fewer)\n", parallel, x.threads, parallel * x.threads, cores,
                 std::max(1u, cores / static_cast<unsigned>(parallel)));
  std::fprintf(stderr, "%zu run(s), %d at a time; each run's output is in its worker.log\n", tasks.size(), parallel);
  size_t done = 0;
  WorkerEvents events;
  events.started = [&](size_t i) {
    std::fprintf(stderr, "[jobs] started %s (%s)\n", tasks[i].label.c_str(), tasks[i].log_file.c_str());
  };
  events.finished = [&](size_t i, const WorkerOutcome& o) {
    ++done;
    std::string what = o.describe();
    if (o.exit_code == 130) what = "stopped, checkpoint written";
    else if (o.signal == SIGTERM && stop_requested()) what = "stopped while starting (nothing to keep)";
    else if (!o.ok()) what += "; last line of its log: " + last_line_of(tasks[i].log_file);
    std::fprintf(stderr, "[jobs %zu/%zu] %s: %s\n", done, tasks.size(), tasks[i].label.c_str(), what.c_str());
  };
  events.poll = [&](const std::vector<size_t>& running) {
    for (size_t i : running)
      std::fprintf(stderr, "[jobs] %s: %s\n", tasks[i].label.c_str(), last_line_of(tasks[i].log_file).c_str());
  };
  const std::vector<WorkerOutcome> outcomes = run_workers(tasks, jobs, events);
  int stopped = 0, broken = 0;
  for (size_t i = 0; i < tasks.size(); ++i) {
    if (!outcomes[i].started || outcomes[i].exit_code == 130 || outcomes[i].signal == SIGTERM) ++stopped;
    else if (!outcomes[i].ok()) ++broken;
  }
  if (broken > 0) {
    std::fprintf(stderr, "%d run(s) ended with an error (see their worker.log); the others are kept: continue with "
                 "--resume %s\n", broken, root.c_str());
    return 1;
  }
  if (stopped > 0) {
    std::fprintf(stderr, "stopped (%d run(s) not finished); continue with: --resume %s\n", stopped, root.c_str());
    return 130;
  }
  return 0;
}

}  // namespace

int run_policy_learning(const ExperimentArgs& args) {
  json config = load_experiment_config(args);
  Experiment x = read_experiment(config);
  const DistributedOptions dist = distributed_options_from_env();
  // A data-parallel rank's device is its machine's LOCAL_RANK-th GPU.
  if (dist.world_size > 1 && x.device == "cuda") x.device = "cuda:" + std::to_string(dist.local_rank);
  init_runtime(x.threads, x.device);

  const std::string root = !args.resume.empty() ? args.resume : (!args.out.empty() ? args.out : "runs/" + x.name);
  if (dist.world_size > 1) check_data_parallel(x, args, dist);
  if (dist.world_size > 1 && !args.check) {
    std::fprintf(stderr, "data-parallel: rank %d of %d, joining %s:%d\n", dist.rank, dist.world_size,
                 dist.master_addr.c_str(), dist.master_port);
    set_data_parallel_group(DataParallelGroup::connect(dist));
  }
  // Build every method once now, so a bad method section fails before any run starts.
  for (const auto& m : x.methods) {
    ConfigReader section(x.method_sections.at(m), m);
    make_trainer(m, section, TrainerContext{x.env, 0, x.total_interactions});
    x.resolved[m] = section.resolved();
  }
  if (args.check) {
    std::printf("%s: ok (%zu method(s) x %zu seed(s), %lld interactions each)\n", x.name.c_str(), x.methods.size(),
                x.seeds.size(), static_cast<long long>(x.total_interactions));
    return 0;
  }
  if (!args.worker.empty()) return run_worker(x, root, args.worker);
  if (dist.world_size > 1 && dist.rank > 0) return run_data_parallel_rank(x, root, !args.resume.empty());
  const auto lock = open_run_dir(root, !args.resume.empty(), args.overwrite);
  install_stop_handler();
  RunDir top(root);
  write_json_atomic(top.config_file(), x.resolved);
  // The other ranks write under the run directory only once it is opened (and, with --overwrite, emptied).
  if (const auto group = data_parallel_group()) group->barrier("the run directory opened by rank 0");
  std::fprintf(stderr, "%s: %zu method(s) x %zu seed(s), %lld interactions each, %zu views, writing %s\n",
               x.name.c_str(), x.methods.size(), x.seeds.size(), static_cast<long long>(x.total_interactions),
               x.env.view_names.size(), root.c_str());
  if (args.jobs > 1) {
    const int rc = run_in_parallel(x, root, args.jobs);
    if (rc != 0) return rc;
  }

  json summary = {{"name", x.name}, {"methods", json::object()}};
  std::vector<std::string> run_dirs;
  int failed_runs = 0;
  auto ok = [](const json& run_summary) { return run_summary.value("status", "done") != "failed"; };
  for (const auto& m : x.methods) {
    json finals = json::array(), successes = json::array(), failed = json::array();
    for (int64_t s : x.seeds) {
      const std::string dir = run_dir_of(root, m, s);
      json run_summary;
      // Done before: by an earlier session (--resume) or by a --jobs worker just now.
      const bool done = (!args.resume.empty() || args.jobs > 1) && fs::exists(dir + "/summary.json");
      if (const auto group = data_parallel_group()) (void)group->from_main(done ? 1.0 : 0.0, "which runs are done");
      if (done) {
        run_summary = load_json_file(dir + "/summary.json");
      } else {
        RunOutcome o = run_one(x, m, s, dir, !args.resume.empty());
        if (o.stopped) {
          std::fprintf(stderr, "stopped; continue with: --resume %s\n", root.c_str());
          return 130;
        }
        run_summary = o.summary;
      }
      if (!ok(run_summary)) {
        ++failed_runs;
        failed.push_back({{"seed", s}, {"error", run_summary.value("error", "")}});
        continue;
      }
      run_dirs.push_back(dir);
      finals.push_back(run_summary["final_eval_return"]);
      if (run_summary.contains("final_eval_success") && run_summary["final_eval_success"].contains("mean"))
        successes.push_back(run_summary["final_eval_success"]);
    }
    if (!failed.empty()) summary["methods"][m]["failed_seeds"] = failed;
    if (finals.empty()) continue;  // every seed failed: nothing to average
    if (!successes.empty()) {
      double sm = 0;
      for (const auto& f : successes) sm += f["mean"].get<double>();
      summary["methods"][m]["final_eval_success_mean"] = sm / static_cast<double>(successes.size());
      summary["methods"][m]["final_eval_success_per_seed"] = successes;
    }
    double mean = 0;
    for (const auto& f : finals) mean += f.value("mean", 0.0);
    mean /= static_cast<double>(finals.size());
    double var = 0;
    for (const auto& f : finals) var += std::pow(f.value("mean", 0.0) - mean, 2);
    std::vector<double> solved;
    for (const auto& d : run_dirs)
      if (d.rfind(root + "/" + m + "/", 0) == 0) {
        const json rs = load_json_file(d + "/summary.json");
        if (rs["solved_at_interactions"].is_number()) solved.push_back(rs["solved_at_interactions"].get<double>());
      }
    summary["methods"][m]["solved_seeds"] = solved.size();
    // Mean robustness curve over seeds (return against failure probability).
    json rob_mean = nullptr;
    int rob_runs = 0;
    for (const auto& d : run_dirs)
      if (d.rfind(root + "/" + m + "/", 0) == 0) {
        const json rs = load_json_file(d + "/summary.json");
        if (!rs.contains("robustness")) continue;
        if (rob_mean.is_null()) rob_mean = rs["robustness"];
        else
          for (size_t i = 0; i < rob_mean["return"].size(); ++i)
            rob_mean["return"][i] = rob_mean["return"][i].get<double>() + rs["robustness"]["return"][i].get<double>();
        ++rob_runs;
      }
    if (!rob_mean.is_null()) {
      for (auto& v : rob_mean["return"]) v = v.get<double>() / rob_runs;
      summary["methods"][m]["robustness_mean"] = rob_mean;
    }
    if (!solved.empty()) {
      double sm = 0;
      for (double v : solved) sm += v;
      summary["methods"][m]["solved_at_interactions_mean"] = sm / static_cast<double>(solved.size());
    }
    summary["methods"][m].update({{"final_eval_return_mean", mean},
                             {"final_eval_return_std", std::sqrt(var / static_cast<double>(finals.size()))},
                             {"per_seed", finals}});
  }
  if (x.plot) {
    PlotOptions opt;
    opt.tag_prefixes = {"eval/"};
    opt.output = top.plots_dir() + "/eval_return.png";
    opt.logx = x.plot_logx;
    opt.title = x.name + ": test return (and success, where reported) per view, mean and min-max over seeds";
    const std::string png = plot_runs(run_dirs, opt);
    if (!png.empty()) {
      summary["plots"] = {png};
      std::fprintf(stderr, "plot: %s\n", png.c_str());
    }
    // The paper's second count: against the interactions that included the
    // target view (MV-PT's few-shot cost; PPO per view: that view's agent).
    opt.x_tag = "count/target_view_interactions";
    opt.xlabel = "interactions that include the target view";
    opt.output = top.plots_dir() + "/eval_return_target_view.png";
    opt.title = x.name + ": test return against the interactions that included the target view";
    const std::string target_png = plot_runs(run_dirs, opt);
    if (!target_png.empty()) {
      summary["plots"].push_back(target_png);
      std::fprintf(stderr, "plot: %s\n", target_png.c_str());
    }
    opt.x_tag.clear();
    opt.xlabel = PlotOptions{}.xlabel;
    // Goal tasks (parking, figure 5d) are judged by success rate: its own plot on a 0-1 scale.
    bool any_success = false;
    for (const auto& [name, m] : summary["methods"].items()) any_success = any_success || m.contains("final_eval_success_mean");
    if (any_success) {
      opt.tag_prefixes = {"eval/success/"};
      opt.output = top.plots_dir() + "/eval_success.png";
      opt.title = x.name + ": test success rate per view, mean and min-max over seeds";
      const std::string success_png = plot_runs(run_dirs, opt);
      if (!success_png.empty()) {
        summary["plots"].push_back(success_png);
        std::fprintf(stderr, "plot: %s\n", success_png.c_str());
      }
    }
  }
  write_json_atomic(top.summary_file(), summary);
  std::printf("%s\n", summary.dump(2).c_str());
  if (failed_runs > 0) {
    std::fprintf(stderr, "%d run(s) stopped on a non-finite loss (see failed_seeds in %s)\n", failed_runs,
                 top.summary_file().c_str());
    return 3;
  }
  return 0;
}

}  // namespace mvrl
