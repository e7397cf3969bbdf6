// `--jobs N` (core/worker_pool.h): an experiment's runs as separate
// processes give the serial run's results, file for file.
#include <sys/wait.h>

#include <csignal>

#include <filesystem>
#include <map>

#include "core/config.h"
#include "core/scalars.h"
#include "core/signals.h"
#include "core/worker_pool.h"
#include "run_compare.h"
#include "test_helpers.h"

using namespace mvrl;
using mvrl_test::rows_without_wall_time;
using mvrl_test::summary_without_timing;
using mvrl_test::temp_dir;

namespace {

std::string bin(const std::string& exe) { return std::string(MVRL_BIN_DIR) + "/" + exe; }

// Runs a shell command; its exit status (-1 when it did not exit).
int shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string write_config(const std::string& dir) {
  json c = {{"name", "tiny_jobs"},
            {"seeds", {0, 1}},
            {"threads", 1},
            {"env",
             {{"name", "cartpole"},
              {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}},
              {"num_envs", 4}}},
            {"methods", {"random", "ppo"}},
            {"ppo", {{"num_envs", 4}, {"horizon", 32}, {"minibatch_size", 64}, {"epochs", 2}}},
            {"total_interactions", 512},
            {"eval", {{"every", 256}, {"episodes", 2}, {"num_envs", 2}}},
            {"plot", false}};
  const std::string f = dir + "/config.json";
  std::ofstream(f) << c.dump(2);
  return f;
}

}  // namespace

TEST_CASE("parallel runs: --jobs 2 gives the serial summary and every run's scalars", "[jobs]") {
  const std::string dir = temp_dir("jobs");
  const std::string cfg = write_config(dir);
  const std::string exe = bin("mvrl_policy_learning");
  REQUIRE(shell(exe + " " + cfg + " --out " + dir + "/serial > " + dir + "/serial.log 2>&1") == 0);
  REQUIRE(shell(exe + " " + cfg + " --out " + dir + "/jobs --jobs 2 > " + dir + "/jobs.log 2>&1") == 0);
  CHECK(load_json_file(dir + "/jobs/summary.json") == load_json_file(dir + "/serial/summary.json"));
  for (const char* method : {"random", "ppo"})
    for (const char* seed : {"seed_0", "seed_1"}) {
      const std::string run = std::string("/") + method + "/" + seed;
      INFO(run);
      const auto serial_rows = rows_without_wall_time(dir + "/serial" + run + "/scalars.csv");
      CHECK(serial_rows.size() > 4);
      CHECK(rows_without_wall_time(dir + "/jobs" + run + "/scalars.csv") == serial_rows);
      CHECK(summary_without_timing(dir + "/jobs" + run + "/summary.json") ==
            summary_without_timing(dir + "/serial" + run + "/summary.json"));
      CHECK(std::filesystem::file_size(dir + "/jobs" + run + "/worker.log") > 0);
    }
  // A finished parallel run resumed has nothing left to do and the same summary.
  REQUIRE(shell(exe + " --resume " + dir + "/jobs --jobs 2 > " + dir + "/again.log 2>&1") == 0);
  CHECK(load_json_file(dir + "/jobs/summary.json") == load_json_file(dir + "/serial/summary.json"));
}

TEST_CASE("parallel runs: a --jobs run stopped by a signal and resumed with --jobs gives the serial result", "[jobs]") {
  const std::string dir = temp_dir("jobs_stop");
  json c = load_json_file(write_config(dir));
  c["methods"] = {"ppo"};
  c["total_interactions"] = 40960;
  c["checkpoint_every"] = 1024;
  c["eval"]["every"] = 8192;
  const std::string cfg = dir + "/long.json";
  std::ofstream(cfg) << c.dump(2);
  const std::string exe = bin("mvrl_policy_learning");
  REQUIRE(shell(exe + " " + cfg + " --out " + dir + "/serial > " + dir + "/serial.log 2>&1") == 0);
  // SIGTERM to the parent once both runs have written a checkpoint.
  const std::string ck = dir + "/jobs/ppo/seed_";
  const int rc = shell("bash -c '" + exe + " " + cfg + " --out " + dir + "/jobs --jobs 2 > " + dir +
                       "/jobs.log 2>&1 & p=$!; for i in $(seq 600); do [ -d " + ck + "0/checkpoints ] && [ -d " + ck +
                       "1/checkpoints ] && break; sleep 0.05; done; kill -TERM $p; wait $p'");
  INFO(mvrl_test::read_text(dir + "/jobs.log"));
  CHECK(rc == 130);
  REQUIRE(shell(exe + " --resume " + dir + "/jobs --jobs 2 > " + dir + "/resume.log 2>&1") == 0);
  CHECK(load_json_file(dir + "/jobs/summary.json") == load_json_file(dir + "/serial/summary.json"));
  for (const char* seed : {"seed_0", "seed_1"}) {
    CAPTURE(seed);
    CHECK(rows_without_wall_time(dir + "/jobs/ppo/" + seed + "/scalars.csv") ==
          rows_without_wall_time(dir + "/serial/ppo/" + seed + "/scalars.csv"));
  }
}

TEST_CASE("parallel runs: mvrl_pong_model --jobs 2 gives the serial pairs and World Models, row for row", "[jobs]") {
  const std::string dir = temp_dir("pong_jobs");
  const std::string sets =
      " --set threads=1 --set iterations=2 --set eval.every=1 --set checkpoint_every=1"
      " --set 'partners=[\"transposed\",\"mirror\"]' --set world_models.vae_updates=4"
      " --set world_models.rnn_updates=2 --set world_models.checkpoint_every=2"
      " --set data.file='\"" + dir + "/train.mvds\"' --set data.collect.episodes=1"
      " --set validation_data.file='\"" + dir + "/validation.mvds\"' --set validation_data.collect.episodes=1";
  const std::string run = bin("mvrl_pong_model") + " " + std::string(MVRL_SOURCE_DIR) +
                          "/experiments/configs/pong_model_quick.json" + sets;
  // The parallel run first: its parent collects the datasets before any worker starts.
  REQUIRE(shell(run + " --out " + dir + "/jobs --jobs 2 > " + dir + "/jobs.log 2>&1") == 0);
  REQUIRE(shell(run + " --out " + dir + "/serial > " + dir + "/serial.log 2>&1") == 0);
  for (const char* r : {"original-transposed", "original-mirror", "world_models"}) {
    CAPTURE(r);
    const auto serial_rows = rows_without_wall_time(dir + "/serial/" + r + "/scalars.csv");
    CHECK(serial_rows.size() > 4);
    CHECK(rows_without_wall_time(dir + "/jobs/" + r + "/scalars.csv") == serial_rows);
    CHECK(std::filesystem::exists(dir + "/jobs/" + r + "/worker.log"));
  }
  const json a = load_json_file(dir + "/serial/summary.json"), b = load_json_file(dir + "/jobs/summary.json");
  CHECK(a["pairs"].size() == 2);
  CHECK(b["pairs"].size() == a["pairs"].size());
  for (const auto& [pair, s] : a["pairs"].items()) {
    CAPTURE(pair);
    json x = s, y = b["pairs"][pair];
    for (json* j : {&x, &y}) j->erase("wall_time_s");
    CHECK(x == y);
  }
  CHECK(std::filesystem::exists(dir + "/jobs/plots/figure3.png"));
}

TEST_CASE("parallel runs: the pool reports each child's exit and a stop reaches every running child", "[jobs]") {
  const std::string dir = temp_dir("pool");
  std::vector<WorkerTask> tasks = {
      {"ok", {"/bin/sh", "-c", "echo first; echo last line"}, dir + "/a.log"},
      {"fails", {"/bin/sh", "-c", "echo broken >&2; exit 3"}, dir + "/b.log"},
      {"killed", {"/bin/sh", "-c", "kill -9 $$"}, dir + "/c.log"},
  };
  std::map<size_t, std::string> finished;
  WorkerEvents events;
  events.finished = [&](size_t i, const WorkerOutcome& o) { finished[i] = o.describe(); };
  const auto out = run_workers(tasks, 2, events);
  REQUIRE(out.size() == 3);
  CHECK(out[0].ok());
  CHECK(out[1].exit_code == 3);
  CHECK(out[2].signal == 9);
  CHECK(finished.size() == 3);
  CHECK(finished[1] == "exit 3");
  CHECK(last_line_of(dir + "/a.log") == "last line");
  CHECK(last_line_of(dir + "/b.log") == "broken");
  CHECK(last_line_of(dir + "/missing.log").empty());
  REQUIRE_THROWS(run_workers(tasks, 0));

  // A stop once two children run: both get SIGTERM, the third never starts.
  const std::string waits = "trap 'echo got term; exit 7' TERM; sleep 60 & wait";
  std::vector<WorkerTask> long_tasks = {{"a", {"/bin/sh", "-c", waits}, dir + "/d.log"},
                                        {"b", {"/bin/sh", "-c", waits}, dir + "/e.log"},
                                        {"c", {"/bin/sh", "-c", "echo ran"}, dir + "/f.log"}};
  WorkerEvents stop_events;
  stop_events.started = [](size_t i) {
    if (i == 1) request_stop();
  };
  const auto stopped = run_workers(long_tasks, 2, stop_events);
  clear_stop_request();
  for (int i : {0, 1}) {
    INFO(stopped[i].describe());
    CHECK((stopped[i].exit_code == 7 || stopped[i].signal == SIGTERM));
  }
  CHECK_FALSE(stopped[2].started);
  CHECK(stopped[2].describe() == "not started");
}

TEST_CASE("parallel runs: --jobs is refused where it is not supported, --worker without its run directory", "[jobs]") {
  const std::string dir = temp_dir("jobs_flags");
  const std::string cfg = write_config(dir);
  CHECK(shell(bin("mvrl_model_based") + " " + cfg + " --jobs 2 2> " + dir + "/a.log") == 2);
  CHECK(last_line_of(dir + "/a.log").find("unknown option --jobs") != std::string::npos);
  CHECK(shell(bin("mvrl_policy_learning") + " " + cfg + " --jobs 0 2> " + dir + "/b.log") == 2);
  CHECK(last_line_of(dir + "/b.log").find("--jobs") != std::string::npos);
  CHECK(shell(bin("mvrl_policy_learning") + " " + cfg + " --worker ppo:0 2> " + dir + "/c.log") == 2);
  CHECK(last_line_of(dir + "/c.log").find("--worker is internal") != std::string::npos);
}

TEST_CASE("parallel runs: the experiment's ETA counts queued runs in waves and what running ones have left", "[jobs]") {
  // Nothing finished: no estimate.
  REQUIRE(jobs_eta_seconds({}, {10.0}, 3, 2) < 0);
  // Runs of 100 s, 2 at a time: two running for 30 and 80 s, three queued.
  // Slots free at 70 and 20; the queued take 20 -> 120, 70 -> 170, 120 -> 220.
  REQUIRE(jobs_eta_seconds({100.0}, {30.0, 80.0}, 3, 2) == Approx(220.0));
  // The mean of the finished runs; a running run past the mean has nothing left.
  REQUIRE(jobs_eta_seconds({90.0, 110.0}, {150.0}, 0, 2) == Approx(0.0));
  REQUIRE(jobs_eta_seconds({90.0, 110.0}, {150.0}, 1, 2) == Approx(100.0));
  // One slot: everything queued in series after the running one.
  REQUIRE(jobs_eta_seconds({60.0}, {20.0}, 2, 1) == Approx(160.0));
}
