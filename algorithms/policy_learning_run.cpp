#include <algorithm>
#include <cstdio>

#include "algorithms/evaluation.h"
#include "algorithms/policy_learning_detail.h"
#include "algorithms/trainer.h"
#include "core/checkpoint.h"
#include "core/device.h"
#include "core/rng.h"
#include "core/run_dir.h"
#include "core/run_loop.h"

namespace mvrl::policy_learning {

namespace {
// Far beyond any run, and far from int64 overflow in the loop's arithmetic.
constexpr double kMaxInteractions = 1e15;
}  // namespace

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

namespace {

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

}  // namespace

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
    torch::manual_seed(rank_seed(static_cast<uint64_t>(seed), rank));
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
  out.trained = std::max<int64_t>(0, trainer.interactions() - result.resumed_from);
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

}  // namespace mvrl::policy_learning
