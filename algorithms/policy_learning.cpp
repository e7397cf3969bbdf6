#include "algorithms/policy_learning.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <map>
#include <sstream>

#include "algorithms/policy_learning_detail.h"
#include "algorithms/trainer.h"
#include "core/distributed.h"
#include "core/plot.h"
#include "core/progress.h"
#include "core/run_dir.h"
#include "core/runtime.h"
#include "core/signals.h"

namespace mvrl {

namespace fs = std::filesystem;
using namespace policy_learning;

namespace {

// What the end of a run shows a person: per method and view the final test
// return over seeds, how many seeds reached the threshold and after how many
// interactions, and the wall time; summary.json keeps everything else.
std::string results_table(const Experiment& x, const std::map<std::string, std::vector<json>>& runs) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out << "| method | view | final test return (mean +- std over seeds) | seeds at the threshold | interactions to it "
         "(mean) | wall time per seed |\n| --- | --- | --- | --- | --- | --- |\n";
  for (const auto& m : x.methods) {
    const auto it = runs.find(m);
    if (it == runs.end() || it->second.empty()) {
      out << "| " << m << " | - | every seed failed | | | |\n";
      continue;
    }
    const auto& rs = it->second;
    double wall = 0;
    for (const auto& r : rs) wall += r.value("wall_time_s", 0.0) / static_cast<double>(rs.size());
    for (const auto& view : x.env.view_names) {
      double mean = 0, sq = 0, reached_at = 0;
      int reached = 0;
      for (const auto& r : rs) {
        const double v = r["final_eval_return"].value(view, 0.0);
        mean += v / static_cast<double>(rs.size());
        sq += v * v / static_cast<double>(rs.size());
        const json& t = r.value("threshold_per_view", json::object());
        if (t.contains(view) && t[view].contains("interactions")) {
          ++reached;
          reached_at += t[view]["interactions"].get<double>();
        }
      }
      const double sd = std::sqrt(std::max(0.0, sq - mean * mean));
      out << "| " << m << " | " << view << " | " << std::setprecision(1) << mean << " +- " << sd << " | " << reached
          << "/" << rs.size() << " | ";
      if (reached > 0) out << std::setprecision(0) << reached_at / reached;
      else out << "-";
      out << " | " << Progress::format_duration(wall) << " |\n";
    }
  }
  return out.str();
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
  if (dist.world_size > 1 && dist.rank > 0) return run_data_parallel_rank(x, root, !args.resume.empty(), args.overwrite);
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
  std::map<std::string, std::vector<json>> finished;  // method -> its runs' summaries, for the closing table
  std::vector<std::string> run_dirs;
  int failed_runs = 0;
  auto ok = [](const json& run_summary) { return run_summary.value("status", "done") != "failed"; };
  // The experiment's ETA across methods x seeds: the seconds per
  // interaction of what this process trained (a resumed run counts only
  // what it ran here), times the interactions of the runs left (runs
  // differ, so it is a guide, printed as each run starts).
  const size_t total_runs = x.methods.size() * x.seeds.size();
  size_t run_index = 0;
  int64_t timed_interactions = 0;
  double timed_seconds = 0;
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
        if (total_runs > 1) {
          std::string eta = "?";
          if (timed_interactions > 0)
            eta = Progress::format_duration(timed_seconds / static_cast<double>(timed_interactions) *
                                            static_cast<double>(total_runs - run_index) *
                                            static_cast<double>(x.total_interactions));
          std::fprintf(stderr, "%s: run %zu of %zu (%s, seed %lld); the experiment's ETA %s\n", x.name.c_str(),
                       run_index + 1, total_runs, m.c_str(), static_cast<long long>(s), eta.c_str());
        }
        const auto started = std::chrono::steady_clock::now();
        // The runs after this one, for the ETA of all of them on the progress line.
        Progress::set_work_after(static_cast<int64_t>(total_runs - run_index - 1) * x.total_interactions);
        RunOutcome o = run_one(x, m, s, dir, !args.resume.empty());
        Progress::set_work_after(0);
        if (o.trained > 0) {  // a resumed run that had nothing left to train says nothing of the speed
          timed_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
          timed_interactions += o.trained;
        }
        if (o.stopped) {
          std::fprintf(stderr, "stopped; continue with: --resume %s\n", root.c_str());
          return 130;
        }
        run_summary = o.summary;
      }
      ++run_index;
      if (!ok(run_summary)) {
        ++failed_runs;
        failed.push_back({{"seed", s}, {"error", run_summary.value("error", "")}});
        continue;
      }
      run_dirs.push_back(dir);
      finished[m].push_back(run_summary);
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
  std::printf("%s", results_table(x, finished).c_str());
  std::printf("summary: %s\n", top.summary_file().c_str());
  if (summary.contains("plots"))
    for (const auto& png : summary["plots"]) std::printf("plot: %s\n", png.get<std::string>().c_str());
  if (failed_runs > 0) {
    std::fprintf(stderr, "%d run(s) stopped on a non-finite loss (see failed_seeds in %s)\n", failed_runs,
                 top.summary_file().c_str());
    return 3;
  }
  return 0;
}

}  // namespace mvrl
