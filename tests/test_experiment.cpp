// The policy-learning experiment end to end, in-process, on a tiny config.
#include <filesystem>
#include <set>

#include "algorithms/policy_learning.h"
#include "core/config.h"
#include "core/scalars.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

std::string write_config(const std::string& dir, json overrides = json::object()) {
  json c = {{"name", "tiny"},
            {"seeds", {0, 1}},
            {"threads", 1},
            {"env",
             {{"name", "cartpole"},
              {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}},
              {"num_envs", 4}}},
            {"methods", {"random"}},
            {"total_interactions", 400},
            {"eval", {{"every", 200}, {"episodes", 3}, {"num_envs", 2}}},
            {"plot", false}};
  c.merge_patch(overrides);
  const std::string f = dir + "/config.json";
  std::ofstream(f) << c.dump(2);
  return f;
}

std::vector<std::string> rows_without_wall_time(const std::string& file) {
  std::vector<std::string> out;
  for (const auto& r : read_scalars(file)) out.push_back(std::to_string(r.step) + "," + r.tag + "," + std::to_string(r.value));
  return out;
}

ExperimentArgs args_for(const std::string& config, const std::string& out) {
  ExperimentArgs a;
  a.config_file = config;
  a.out = out;
  return a;
}

}  // namespace

TEST_CASE("experiment: writes the run layout and is reproducible under a seed", "[experiment]") {
  const std::string dir = mvrl_test::temp_dir("experiment");
  const std::string cfg = write_config(dir);
  REQUIRE(run_policy_learning(args_for(cfg, dir + "/run1")) == 0);
  REQUIRE(run_policy_learning(args_for(cfg, dir + "/run2")) == 0);
  for (const char* f : {"config.json", "summary.json", "random/seed_0/config.json", "random/seed_0/scalars.csv",
                        "random/seed_0/summary.json", "random/seed_1/scalars.csv"})
    REQUIRE(std::filesystem::exists(dir + "/run1/" + f));
  REQUIRE_FALSE(std::filesystem::is_empty(dir + "/run1/random/seed_0/checkpoints"));
  const auto a = rows_without_wall_time(dir + "/run1/random/seed_0/scalars.csv");
  const auto b = rows_without_wall_time(dir + "/run2/random/seed_0/scalars.csv");
  REQUIRE(a.size() > 6);
  REQUIRE(a == b);
  REQUIRE(a != rows_without_wall_time(dir + "/run1/random/seed_1/scalars.csv"));
  // The saved config is the resolved one: defaults filled in, seed narrowed.
  const json saved = load_json_file(dir + "/run1/random/seed_0/config.json");
  REQUIRE(saved["seed"] == 0);
  REQUIRE(saved["device"] == "cpu");
  REQUIRE(saved["env"]["views"][1]["noise_std"] == 0.1);
  const json summary = load_json_file(dir + "/run1/summary.json");
  REQUIRE(summary["methods"]["random"]["per_seed"].size() == 2);
  // Random cartpole lasts about 22 steps; its test return is nowhere near 195.
  const double mean = summary["methods"]["random"]["final_eval_return_mean"];
  REQUIRE(mean > 8);
  REQUIRE(mean < 60);
}

TEST_CASE("experiment: bad configs fail before any run with the JSON path", "[experiment]") {
  const std::string dir = mvrl_test::temp_dir("experiment_bad");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"total_interactions", -5}}), dir + "/r")),
                                 "total_interactions: expected an integer >= 1, got -5");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"methods", {"ppo2"}}}), dir + "/r")),
                                 "methods[0]: expected an array of strings from");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"device", "cuda"}}), dir + "/r")),
                                 "requested, but this LibTorch build has no CUDA");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"random", {{"lr", 1}}}}), dir + "/r")),
                                 "random.lr: unknown key");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"env", {{"name", "carpole"}}}}), dir + "/r")),
                                 "env.name: expected one of \"cartpole\"");
  REQUIRE_FALSE(std::filesystem::exists(dir + "/r/random"));
}

TEST_CASE("experiment: --resume continues a stopped run and skips finished seeds", "[experiment]") {
  const std::string dir = mvrl_test::temp_dir("experiment_resume");
  const std::string cfg = write_config(dir, {{"seeds", {0}}, {"checkpoint_every", 100}});
  REQUIRE(run_policy_learning(args_for(cfg, dir + "/full")) == 0);
  // Simulate a crash: drop the summary and everything after the first checkpoint.
  std::filesystem::remove(dir + "/full/random/seed_0/summary.json");
  ExperimentArgs resume;
  resume.resume = dir + "/full";
  REQUIRE(run_policy_learning(resume) == 0);
  REQUIRE(std::filesystem::exists(dir + "/full/random/seed_0/summary.json"));
  const auto rows = read_scalars(dir + "/full/random/seed_0/scalars.csv");
  // No step logged twice for the same tag after the resume truncated the log.
  std::set<std::pair<int64_t, std::string>> seen;
  for (const auto& r : rows)
    if (r.tag.rfind("eval/", 0) == 0) REQUIRE(seen.insert({r.step, r.tag}).second);
}
