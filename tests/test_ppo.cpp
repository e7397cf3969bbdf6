// PPO end to end on small runs: learning, checkpoints, resume determinism.
#include <filesystem>
#include <set>

#include "algorithms/policy_learning.h"
#include "algorithms/trainer.h"
#include "core/config.h"
#include "core/scalars.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

json small_config(const std::string& method) {
  return {{"name", "ppo_test"},
          {"seeds", {0}},
          {"threads", 1},
          {"env",
           {{"name", "cartpole"},
            {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}}}},
          {"methods", {method}},
          {method,
           {{"num_envs", 4}, {"horizon", 64}, {"epochs", 4}, {"minibatch_size", 64}, {"lr", 1e-3}, {"entropy_coef", 0.0}}},
          {"total_interactions", 12288},
          {"eval", {{"every", 4096}, {"episodes", 5}, {"num_envs", 5}}},
          {"plot", false}};
}

std::string write(const std::string& dir, const json& c) {
  const std::string f = dir + "/config.json";
  std::ofstream(f) << c.dump(2);
  return f;
}

ExperimentArgs args(const std::string& config, const std::string& out) {
  ExperimentArgs a;
  a.config_file = config;
  a.out = out;
  return a;
}

std::vector<std::string> rows(const std::string& file) {
  std::vector<std::string> out;
  for (const auto& r : read_scalars(file)) out.push_back(std::to_string(r.step) + "," + r.tag + "," + std::to_string(r.value));
  return out;
}

EnvConfig cartpole_env() {
  json j = {{"name", "cartpole"}, {"views", {{{"name", "original"}, {"type", "identity"}}}}};
  ConfigReader r(j, "env");
  return read_env_config(r);
}

}  // namespace

TEST_CASE("ppo: a few updates on Cartpole beat the random policy, with finite losses", "[ppo]") {
  for (const std::string method : {"ppo", "mv-mf"}) {
    const std::string dir = mvrl_test::temp_dir("ppo_smoke");
    REQUIRE(run_policy_learning(args(write(dir, small_config(method)), dir + "/run")) == 0);
    const json s = load_json_file(dir + "/run/summary.json");
    const double final_return = s["methods"][method]["final_eval_return_mean"];
    INFO(method << " final test return " << final_return);
    REQUIRE(final_return > 60.0);  // random play lasts ~22 steps
    for (const auto& r : read_scalars(dir + "/run/" + method + "/seed_0/scalars.csv"))
      if (r.tag.find("loss") != std::string::npos) REQUIRE(std::isfinite(r.value));
  }
}

TEST_CASE("ppo: checkpoint round trip restores model, optimizer and normaliser", "[ppo]") {
  const std::string dir = mvrl_test::temp_dir("ppo_ckpt");
  TrainerContext ctx{cartpole_env(), 3, 2048};
  json section = {{"num_envs", 2}, {"horizon", 32}, {"minibatch_size", 16}};
  ConfigReader r1(section, "ppo");
  auto a = make_trainer("ppo", r1, ctx);
  ScalarWriter log(dir + "/scalars.csv");
  torch::manual_seed(0);
  a->train_until(256, log);
  CheckpointWriter w("policy_learning");
  a->save(w);
  w.save(dir + "/ckpt.pt");

  ConfigReader r2(section, "ppo");
  auto b = make_trainer("ppo", r2, TrainerContext{cartpole_env(), 99, 2048});
  CheckpointReader rd(dir + "/ckpt.pt");
  b->load(rd);
  REQUIRE(b->interactions() == a->interactions());
  VecObs obs;
  obs.views = {torch::randn({16, 4}) * 3};
  obs.present = torch::ones({16, 1}, torch::kUInt8);
  obs.active = torch::zeros({16}, torch::kInt64);
  REQUIRE(torch::equal(a->policy_for_view(0).act(obs, true), b->policy_for_view(0).act(obs, true)));
  // Training on from the same state gives the same parameters and log.
  torch::manual_seed(5);
  ScalarWriter la(dir + "/a.csv"), lb(dir + "/b.csv");
  a->train_until(512, la);
  torch::manual_seed(5);
  b->train_until(512, lb);
  REQUIRE(rows(dir + "/a.csv") == rows(dir + "/b.csv"));
  // A checkpoint of another architecture is refused with a clear message.
  json wide = section;
  wide["hidden"] = {32};
  ConfigReader r3(wide, "ppo");
  auto c = make_trainer("ppo", r3, ctx);
  CheckpointReader rd2(dir + "/ckpt.pt");
  MVRL_REQUIRE_THROWS_CONTAINING(c->load(rd2), "different architecture");
}

TEST_CASE("ppo and ddpg-her: an agent samples from a generator of its own, not torch's default one", "[ppo][ddpg_her]") {
  // Two runs from the same start, one with torch's default generator moved
  // on between iterations (as test episodes and other agents move it): the
  // same log, so the agent's rollouts, shuffles and replay draws are its own.
  json parking = {{"name", "parking"}, {"options", {{"layout", "2019"}, {"max_episode_steps", 10}}},
                  {"views", {{{"name", "original"}, {"type", "identity"}}}}};
  ConfigReader pr(parking, "env");
  const EnvConfig parking_env = read_env_config(pr);
  struct Case {
    std::string method;
    EnvConfig env;
    json section;
  };
  json pendulum = {{"name", "pendulum"}, {"views", {{{"name", "original"}, {"type", "identity"}}}}};
  ConfigReader pe(pendulum, "env");
  const EnvConfig pendulum_env = read_env_config(pe);
  const json small = {{"num_envs", 2}, {"horizon", 32}, {"minibatch_size", 16}};
  auto with = [&](json extra) {
    json j = small;
    j.merge_patch(extra);
    return j;
  };
  // Categorical and Gaussian heads, the fused and autograd paths, the recurrent shuffle of sequences.
  const std::vector<Case> cases = {
      {"ppo", cartpole_env(), with({{"fused_update", true}})},
      {"ppo", cartpole_env(), with({{"fused_update", false}})},
      {"ppo", pendulum_env, with({{"fused_update", true}})},
      {"ppo", pendulum_env, with({{"fused_update", false}})},
      {"ppo", cartpole_env(), with({{"recurrent", true}, {"bptt", 8}})},
      {"ddpg-her", parking_env,
       {{"hidden", {16}}, {"batch_size", 8}, {"batches", 2}, {"cycles", 1}, {"steps_per_cycle", 5}, {"random_eps", 0.3}}}};
  for (const Case& k : cases) {
    INFO(k.method << " " << k.section.dump());
    const std::string dir = mvrl_test::temp_dir("agent_generator");
    std::vector<std::string> logs;
    for (bool disturb : {false, true}) {
      torch::manual_seed(7);
      ConfigReader r(k.section, k.method);
      auto t = make_trainer(k.method, r, TrainerContext{k.env, 3, 4096});
      const std::string file = dir + "/" + std::to_string(disturb) + ".csv";
      {
        ScalarWriter log(file);
        for (int i = 0; i < 6; ++i) {
          if (disturb) (void)torch::rand({97});
          t->train_until(t->interactions() + 1, log);
        }
      }
      logs.push_back(file);
    }
    const auto a = read_scalars(logs[0]), b = read_scalars(logs[1]);
    REQUIRE(a.size() > 3);
    REQUIRE(a.size() == b.size());
    for (size_t i = 0; i < a.size(); ++i) {  // exact values, not printed ones
      INFO(a[i].tag << " at " << a[i].step);
      REQUIRE(a[i].tag == b[i].tag);
      REQUIRE(a[i].value == b[i].value);
    }
  }
}

TEST_CASE("ppo: a resumed run reaches the same numbers as an uninterrupted one", "[ppo]") {
  for (bool recurrent : {false, true}) {
    const std::string dir = mvrl_test::temp_dir("ppo_resume");
    json c = small_config("mv-mf");
    c["total_interactions"] = 2048;
    c["checkpoint_every"] = 512;
    c["eval"] = {{"every", 512}, {"episodes", 3}, {"num_envs", 3}};
    c["mv-mf"]["recurrent"] = recurrent;
    c["mv-mf"]["bptt"] = 16;
    c["env"]["schedule"] = {{"mode", "random"}};
    REQUIRE(run_policy_learning(args(write(dir, c), dir + "/full")) == 0);
    const auto expected = rows(dir + "/full/mv-mf/seed_0/scalars.csv");
    // Stop after the third checkpoint: keep it, drop what came later.
    std::filesystem::remove(dir + "/full/mv-mf/seed_0/summary.json");
    std::filesystem::remove(dir + "/full/mv-mf/seed_0/checkpoints/ckpt_2048.pt");
    REQUIRE(std::filesystem::exists(dir + "/full/mv-mf/seed_0/checkpoints/ckpt_1536.pt"));
    ExperimentArgs resume;
    resume.resume = dir + "/full";
    REQUIRE(run_policy_learning(resume) == 0);
    INFO("recurrent " << recurrent);
    REQUIRE(rows(dir + "/full/mv-mf/seed_0/scalars.csv") == expected);
  }
}

TEST_CASE("ppo: bad PPO settings are config errors with their path", "[ppo]") {
  const std::string dir = mvrl_test::temp_dir("ppo_bad");
  json c = small_config("ppo");
  c["ppo"]["clip"] = "abc";
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args(write(dir, c), dir + "/r")),
                                 "ppo.clip: expected a number in (0, 1], got \"abc\"");
  c = small_config("ppo");
  c["ppo"]["recurrent"] = true;
  c["ppo"]["bptt"] = 50;
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args(write(dir, c), dir + "/r")), "ppo.bptt: must divide horizon");
}
