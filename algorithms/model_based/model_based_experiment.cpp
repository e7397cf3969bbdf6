#include "algorithms/model_based/model_based_experiment.h"

#include <string>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "algorithms/evaluation.h"
#include "algorithms/trainer.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/run_dir.h"
#include "core/run_loop.h"
#include "core/runtime.h"
#include "core/scalars.h"
#include "core/signals.h"

namespace mvrl {

namespace {

// Table 1 of the paper (interactions until success on Cartpole).
const std::map<std::string, std::string>& paper_numbers() {
  static const std::map<std::string, std::string> m{
      {"pilco", "240"}, {"pilco-aug", "320"}, {"mlp-mb", "2334 ± 358"}, {"mv-mb", "381 ± 28"}};
  return m;
}

struct Experiment {
  std::string name;
  std::vector<int64_t> seeds;
  int threads = 1;
  EnvConfig env;
  std::vector<std::string> methods;
  std::map<std::string, json> sections;
  int64_t max_interactions = 0;
  int64_t rollout_cap = 40;  // the paper's "at most 40 steps" per training rollout: the rollouts x 40 count
  int64_t eval_every = 40;
  int eval_episodes = 5;
  std::vector<int64_t> eval_views;
  double threshold = 195;
  std::string results_markdown;
  json resolved;
};

Experiment read_experiment(const json& config) {
  ConfigReader c(config);
  Experiment e;
  e.name = read_run_name(c);
  e.seeds = c.integers("seeds", {0, 1, 2, 3, 4}, Range::at_least(0));
  if (e.seeds.empty()) c.fail("seeds", "expected at least one seed");
  e.threads = static_cast<int>(c.integer("threads", 1, Range::closed(1, 256)));
  auto env = c.object("env");
  e.env = read_env_config(env);
  e.methods = c.strings("methods", {"pilco", "pilco-aug", "mlp-mb"}, trainer_methods());
  if (e.methods.empty()) c.fail("methods", "expected at least one method");
  e.max_interactions = c.integer("max_interactions", 4000, Range::closed(1, 1e12));
  e.rollout_cap = c.integer("rollout_cap", e.rollout_cap, Range::closed(1, 1 << 20));
  e.threshold = c.number("solved_return", make_env(e.env.name, e.env.options)->spec().reward_threshold);
  auto ev = c.object_or_empty("eval");
  e.eval_every = ev.integer("every", 40, Range::at_least(1));
  e.eval_episodes = static_cast<int>(ev.integer("episodes", 5, Range::closed(1, 1000)));
  e.eval_views = ev.integers("views", {0}, Range::closed(0, static_cast<double>(e.env.view_names.size() - 1)));
  if (e.eval_views.empty()) ev.fail("views", "expected at least one view");
  ev.finish();
  e.results_markdown = c.string("results_markdown", std::string());
  for (const auto& m : e.methods) {
    c.object_or_empty(m);  // validated when the trainer is built
    e.sections[m] = config.contains(m) ? config[m] : json::object();
  }
  for (const auto& m : trainer_methods())  // sections of methods left out of "methods"
    if (config.contains(m) && !e.sections.count(m)) c.ignore(m);
  c.finish();
  e.resolved = c.resolved();
  return e;
}

// One method and seed: trained in chunks of eval.every interactions, each
// followed by test episodes, until the first successful evaluation.
class ModelBasedJob : public RunJob {
 public:
  // `group`: data-parallel ranks (null: one process); rank 0 tests and the
  // others take its result, so every rank agrees on "solved".
  ModelBasedJob(const Experiment& x, std::unique_ptr<Trainer> trainer, int64_t seed,
                std::shared_ptr<DataParallelGroup> group)
      : x_(x), trainer_(std::move(trainer)), seed_(static_cast<uint64_t>(seed)), group_(std::move(group)) {}

  Trainer& trainer() { return *trainer_; }
  int64_t solved_at() const { return solved_at_; }
  int64_t solved_rollouts() const { return solved_rollouts_; }
  double last_return() const { return last_; }

  int64_t progress() const override { return trainer_->interactions(); }
  bool finished() const override { return solved_at_ >= 0 || trainer_->interactions() >= x_.max_interactions; }
  void advance(ScalarWriter& log) override {
    trainer_->train_until(std::min(trainer_->interactions() + x_.eval_every, x_.max_interactions), log);
  }
  bool evaluation_due() const override { return trainer_->interactions() > last_eval_step_; }
  bool evaluate(ScalarWriter& log, const RunClock& clock) override;
  std::string progress_note() const override { return "eval " + std::to_string(last_); }
  std::string finish_note() const override {
    return solved_at_ >= 0 ? "solved at " + std::to_string(solved_at_) : "not solved";
  }
  // The mean test return over the views tested, its rows added to `rows`;
  // NaN when a stop interrupted the test episodes.
  double test(std::vector<std::pair<std::string, double>>& rows);
  // These runs are short, and the GP and MLP baselines keep no checkpoints.
  void save(CheckpointWriter&) override { throw std::logic_error("model-based runs keep no checkpoints"); }
  void load(CheckpointReader&) override { throw std::logic_error("model-based runs keep no checkpoints"); }

 private:
  const Experiment& x_;
  std::unique_ptr<Trainer> trainer_;
  uint64_t seed_;
  std::shared_ptr<DataParallelGroup> group_;
  int64_t last_eval_step_ = 0, solved_at_ = -1, solved_rollouts_ = -1;
  double last_ = 0;
};

bool ModelBasedJob::evaluate(ScalarWriter& log, const RunClock&) {
  const int64_t step = trainer_->interactions();
  std::vector<std::pair<std::string, double>> rows;
  const bool tests = !group_ || group_->rank() == 0;
  double mean = tests ? test(rows) : std::nan("");
  // Data-parallel: rank 0's result (NaN: interrupted) on every rank.
  if (group_) mean = group_->from_main(mean, "the evaluation's mean return");
  if (std::isnan(mean)) return false;
  last_ = mean;
  last_eval_step_ = step;
  if (tests) {
    rows.push_back({"eval/return/mean", last_});
    if (trainer_->training_rollouts() >= 0)
      rows.push_back({"train/rollouts", static_cast<double>(trainer_->training_rollouts())});
    for (const auto& [tag, value] : rows) log.write(step, tag, value);
  }
  if (last_ >= x_.threshold) {
    solved_at_ = step;
    solved_rollouts_ = trainer_->training_rollouts();
  }
  return true;
}

double ModelBasedJob::test(std::vector<std::pair<std::string, double>>& rows) {
  double sum = 0;
  // A method that reads every view at once (eval_schedule "all": PILCO-aug,
  // and the single-view baselines, which read their view from a full
  // observation) sees the same thing in every view: tested once.
  std::optional<double> all_views_return;
  for (int64_t v : x_.eval_views) {
    const int view = static_cast<int>(v);
    const ViewSchedule schedule = trainer_->eval_schedule(view);
    const bool sees_all = schedule.kind == ViewSchedule::Kind::All;
    if (!sees_all || !all_views_return) {
      // The same test episodes at every evaluation.
      const EvalResult r = mvrl::evaluate(trainer_->policy_for_view(view), x_.env, schedule, x_.eval_episodes,
                                          derive_seed(seed_, RngStream::kEvalEnvs, static_cast<uint64_t>(v)), 1);
      if (r.interrupted) return std::nan("");
      if (sees_all) all_views_return = r.mean_return();
      rows.push_back({"eval/return/" + x_.env.view_names[static_cast<size_t>(v)], r.mean_return()});
      sum += r.mean_return();
    } else {
      sum += *all_views_return;
    }
  }
  return sum / static_cast<double>(x_.eval_views.size());
}

// One method and seed: interactions at the first successful evaluation, or null.
json run_one(const Experiment& x, const std::string& method, int64_t seed, const std::string& dir) {
  json run_config = x.resolved;
  run_config.erase("seeds");
  run_config.erase("methods");
  run_config["method"] = method;
  run_config["seed"] = seed;
  RunLoopOptions options;
  options.dir = dir;
  options.kind = "model_based";
  options.config = run_config;
  options.label = x.name + " " + method + " seed " + std::to_string(seed);
  options.total = x.max_interactions;
  options.checkpoints = false;
  // Data-parallel: rank r > 0 runs in its own directory (its scalars) and draws its own planner samples.
  options.group = data_parallel_group();
  const int rank = options.group ? options.group->rank() : 0;
  if (rank > 0) options.label += " rank " + std::to_string(rank);
  ModelBasedJob* job = nullptr;
  RunLoop loop(options, [&]() -> std::unique_ptr<RunJob> {
    torch::manual_seed(rank_seed(static_cast<uint64_t>(seed), rank));
    ConfigReader section(x.sections.at(method), method);
    auto built = std::make_unique<ModelBasedJob>(
        x, make_trainer(method, section, TrainerContext{x.env, static_cast<uint64_t>(seed), x.max_interactions}), seed,
        options.group);
    job = built.get();
    return built;
  });
  const RunLoopResult result = loop.run();
  if (result.status == RunLoopResult::Status::kFailed) throw NonFiniteLoss(method + " seed " + std::to_string(seed) + ": " + result.error);
  Trainer& trainer = job->trainer();
  const bool solved = job->solved_at() >= 0;
  json summary = {{"method", method},
                  {"seed", seed},
                  {"interactions", trainer.interactions()},
                  {"solved_at_interactions", solved ? json(job->solved_at()) : json(nullptr)},
                  // The second count: training rollouts until success x the rollout cap (40).
                  {"solved_at_rollouts", solved && job->solved_rollouts() >= 0 ? json(job->solved_rollouts()) : json(nullptr)},
                  {"rollouts", trainer.training_rollouts()},
                  {"last_eval_return", job->last_return()},
                  {"threshold", x.threshold},
                  {"wall_time_s", loop.clock().seconds()},
                  {"eval_time_s", result.eval_seconds},
                  {"timing", trainer.timing()}};
  // A stop ends the run on every rank at once (RunLoop agrees); the caller goes no further.
  if (result.status == RunLoopResult::Status::kStopped) summary["stopped"] = true;
  // Rank 0 writes the run's summary (the other ranks' directories hold their scalars only).
  if (result.status == RunLoopResult::Status::kDone && rank == 0) write_json_atomic(loop.run_dir().summary_file(), summary);
  return summary;
}

std::string format_mean_std(const std::vector<double>& v) {
  double m = 0, s = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) s += (x - m) * (x - m);
  s = std::sqrt(s / static_cast<double>(v.size()));
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.0f ± %.0f", m, s);
  return buf;
}

}  // namespace

void write_markdown_section(const std::string& file, const std::string& id, const std::string& body) {
  std::string text;
  if (path_exists(file)) {
    std::ifstream in(file);
    std::stringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  const std::string begin = "<!-- BEGIN " + id + " -->", end = "<!-- END " + id + " -->";
  const std::string section = begin + "\n" + body + end;
  const size_t b = text.find(begin), e = text.find(end);
  if (b != std::string::npos && e != std::string::npos && e > b) {
    text.replace(b, e + end.size() - b, section);
  } else {
    if (!text.empty() && text.back() != '\n') text += "\n";
    text += "\n" + section + "\n";
  }
  write_file_atomic(file, text);
}

int run_model_based(const ExperimentArgs& args) {
  if (!args.resume.empty()) throw std::invalid_argument("mvrl_model_based: --resume is not supported (runs are short)");
  const json config = load_experiment_config(args);
  Experiment x = read_experiment(config);
  // Data-parallel (WORLD_SIZE > 1): MV-MB only, whose model fits average the
  // ranks' gradients; rank r > 0 writes its scalars beside rank 0's run
  // directory, in RUN_DIR.rank_<r>, and rank 0 alone writes the results.
  const DistributedOptions dist = distributed_options_from_env();
  if (dist.world_size > 1)
    for (const auto& m : x.methods)
      if (m != "mv-mb")
        throw std::invalid_argument("mvrl_model_based: WORLD_SIZE=" + std::to_string(dist.world_size) + ": \"" + m +
                                    "\" has no data-parallel training; only \"mv-mb\" has (--set 'methods=[\"mv-mb\"]')");
  init_runtime(x.threads, "cpu");
  std::string root = args.out.empty() ? "runs/" + x.name : args.out;
  // Joined before the methods are built, so their data-parallel checks
  // (random_rollouts, learner.batch against WORLD_SIZE) fail before any run.
  if (dist.world_size > 1 && !args.check) {
    std::fprintf(stderr, "data-parallel: rank %d of %d, joining %s:%d\n", dist.rank, dist.world_size,
                 dist.master_addr.c_str(), dist.master_port);
    set_data_parallel_group(DataParallelGroup::connect(dist));
    if (dist.rank > 0) root += ".rank_" + std::to_string(dist.rank);
  }
  for (const auto& m : x.methods) {  // a bad method section fails before any run starts
    ConfigReader section(x.sections.at(m), m);
    make_trainer(m, section, TrainerContext{x.env, 0, x.max_interactions});
    x.resolved[m] = section.resolved();
  }
  if (args.check) {
    std::printf("%s: ok (%zu method(s) x %zu seed(s), at most %lld interactions each)\n", x.name.c_str(),
                x.methods.size(), x.seeds.size(), static_cast<long long>(x.max_interactions));
    return 0;
  }
  const auto lock = open_run_dir(root, /*resume=*/false, args.overwrite);
  install_stop_handler();
  RunDir top(root);
  write_json_atomic(top.config_file(), x.resolved);
  if (dist.world_size > 1 && dist.rank > 0) {  // the same runs in lockstep with rank 0, which writes them up
    for (const auto& m : x.methods)
      for (int64_t s : x.seeds) {
        if (run_one(x, m, s, root + "/" + m + "/seed_" + std::to_string(s)).value("stopped", false)) return 130;
      }
    return 0;
  }

  json summary = {{"name", x.name}, {"methods", json::object()}};
  std::ostringstream table;
  std::string views;
  for (int64_t v : x.eval_views) views += (views.empty() ? "" : ", ") + x.env.view_names[static_cast<size_t>(v)];
  table << "Success: mean test return over the views tested (" << views << ") >= " << x.threshold
        << "; evaluated every " << x.eval_every << " interactions (rounded up to whole training rollouts). "
        << "Two counts: env steps taken, and training rollouts x " << x.rollout_cap
        << " (the paper's rollouts have at most " << x.rollout_cap << " steps).\n\n"
        << "| method | planner | steps until success (mean ± std) | per seed | rollouts x " << x.rollout_cap
        << " (mean ± std) | seeds solved | paper | wall-clock per seed (s) |\n"
        << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  std::vector<std::pair<double, std::string>> order;
  for (const auto& m : x.methods) {
    std::vector<double> solved, solved_rollouts;
    std::string per_seed;
    double wall = 0;
    for (int64_t s : x.seeds) {
      const json r = run_one(x, m, s, root + "/" + m + "/seed_" + std::to_string(s));
      // Data-parallel: only the run's agreed stop (a signal after a run's end stops the next one, on every rank).
      if (r.value("stopped", false) || (dist.world_size <= 1 && stop_requested())) return 130;
      wall += r["wall_time_s"].get<double>();
      const bool ok = !r["solved_at_interactions"].is_null();
      if (ok) solved.push_back(r["solved_at_interactions"].get<double>());
      if (ok && !r["solved_at_rollouts"].is_null())
        solved_rollouts.push_back(r["solved_at_rollouts"].get<double>() * static_cast<double>(x.rollout_cap));
      per_seed += (per_seed.empty() ? "" : ", ") +
                  (ok ? std::to_string(r["solved_at_interactions"].get<int64_t>())
                      : "> " + std::to_string(r["interactions"].get<int64_t>()));
    }
    const std::string paper = paper_numbers().count(m) ? paper_numbers().at(m) : "-";
    const json& sec = x.resolved.contains(m) ? x.resolved[m] : json::object();
    const std::string planner =
        sec.contains("planner") && sec["planner"].contains("type") ? sec["planner"]["type"].get<std::string>() : "-";
    char wall_s[32];
    std::snprintf(wall_s, sizeof wall_s, "%.1f", wall / static_cast<double>(x.seeds.size()));
    table << "| " << m << " | " << planner << " | " << (solved.empty() ? "-" : format_mean_std(solved)) << " | "
          << per_seed << " | " << (solved_rollouts.empty() ? "-" : format_mean_std(solved_rollouts)) << " | "
          << solved.size() << "/" << x.seeds.size() << " | " << paper << " | " << wall_s << " |\n";
    summary["methods"][m] = {{"solved", solved},
                             {"solved_rollouts_x_cap", solved_rollouts},
                             {"per_seed", per_seed},
                             {"planner", planner},
                             {"paper", paper}};
    double mean = 0;
    for (double v : solved) mean += v;
    // Unsolved seeds count as the cap, so a method that rarely solves ranks last.
    mean = (mean + static_cast<double>((x.seeds.size() - solved.size()) * x.max_interactions)) /
           static_cast<double>(x.seeds.size());
    if (!solved.empty()) order.push_back({mean, m});  // unsolved methods are not ranked
  }
  std::sort(order.begin(), order.end());
  std::string ranking;
  for (const auto& [v, m] : order) ranking += (ranking.empty() ? "" : " < ") + m;
  if (ranking.empty()) ranking = "none (no method solved a seed)";
  table << "\nMeasured order of the methods that solved a seed (fewest interactions first; their unsolved "
        << "seeds counted at the cap of " << x.max_interactions << "): " << ranking << "\n";
  const std::string text = table.str();
  std::printf("%s", text.c_str());
  write_file_atomic(top.sub("table.md"), text);
  summary["ranking"] = ranking;
  write_json_atomic(top.summary_file(), summary);
  if (!x.results_markdown.empty()) write_markdown_section(x.results_markdown, "table1 " + x.name, text);
  return 0;
}

}  // namespace mvrl
