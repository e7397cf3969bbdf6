// mvrl_export's TorchScript: loaded with torch::jit::load, it acts as the
// run's policy does (deterministic), bit for bit, for PPO per view, MV-MF
// and MV-PT on a discrete env, PPO on a continuous one, recurrent PPO and
// MV-PT with the filtering posterior (stateful scripts), and DDPG+HER per
// view and MV-MF with DDPG+HER on Parking.
#include <catch2/catch.hpp>

#include <filesystem>
#include <optional>

#include <torch/script.h>

#include "algorithms/policy_export.h"
#include "algorithms/policy_learning.h"
#include "algorithms/trained_run.h"
#include "core/cli.h"
#include "core/config.h"
#include "envs/registry.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

std::string train(const std::string& config, const std::string& methods, int64_t interactions, const std::string& dir,
                  const json& patch = json::object()) {
  json c = load_config_file(std::string(MVRL_SOURCE_DIR) + "/experiments/configs/" + config);
  c.merge_patch(patch);
  c["methods"] = json::parse(methods);
  c["seeds"] = {0};
  c["total_interactions"] = interactions;
  c["eval"] = {{"every", interactions}, {"episodes", 2}, {"num_envs", 2}};
  c["plot"] = false;
  c["threads"] = 1;
  std::ofstream(dir + "/config.json") << c.dump(2);
  ExperimentArgs args;
  args.config_file = dir + "/config.json";
  args.out = dir + "/run";
  REQUIRE(run_policy_learning(args) == 0);
  return args.out;
}

// Steps the run's test env with the policy and checks the script's action at
// every step; `schedule` replaces the method's own test schedule for `view`.
void check_round_trip(const std::string& root, const std::string& method, int view, const std::string& file,
                      const std::optional<ViewSchedule>& schedule = std::nullopt, bool expect_stateful = false) {
  TrainedRun run = load_trained_run(find_run_dir(root, method));
  auto probe = make_multi_view_env(run.env);
  Policy& policy = run.trainer->policy_for_view(view);
  export_policy(policy, probe->view_spaces(), probe->action_space(), run.env.view_names, file);
  torch::jit::Module script = torch::jit::load(file);
  CHECK(script.attr("discrete_actions").toBool() == probe->action_space().is_discrete());
  const bool stateful = script.attr("stateful").toBool();
  VecEnv vec([&] { return make_multi_view_env(run.env, schedule ? *schedule : run.trainer->eval_schedule(view)); }, 3);
  VecObs obs = vec.reset(11);
  torch::NoGradGuard no_grad;
  // A stateful script carries its state as the policy does, zeroed where an episode starts.
  c10::List<torch::Tensor> state;
  if (stateful) state = c10::impl::toTypedList<torch::Tensor>(script.run_method("initial_state", 3).toList());
  policy.episode_start(torch::ones({3}, torch::kBool));
  int episodes = 0;
  // A stateful policy runs on until an episode has ended (Cartpole truncates at 200 steps).
  for (int t = 0; t < 60 || (stateful && episodes == 0 && t < 1000); ++t) {
    const torch::Tensor want = policy.act(obs, true);
    c10::List<torch::Tensor> views;
    for (const auto& v : obs.views) views.push_back(v);
    torch::Tensor got;
    if (stateful) {
      auto out = script.forward({views, obs.present, state}).toTuple();
      got = out->elements()[0].toTensor();
      state = c10::impl::toTypedList<torch::Tensor>(out->elements()[1].toList());
    } else {
      got = script.forward({views, obs.present}).toTensor();
    }
    INFO(method << " view " << view << " step " << t);
    REQUIRE(got.sizes() == want.sizes());
    REQUIRE(got.scalar_type() == want.scalar_type());
    REQUIRE(torch::equal(got, want));
    VecStep s = vec.step(want);
    const torch::Tensor starts = s.terminated.logical_or(s.truncated);
    episodes += static_cast<int>(starts.sum().item<int64_t>());
    policy.episode_start(starts);
    if (stateful) {
      const torch::Tensor keep = (~starts).to(torch::kFloat32).unsqueeze(1);
      for (size_t i = 0; i < state.size(); ++i) state.set(i, state.get(i) * keep);
    }
    obs = std::move(s.obs);
  }
  CHECK(stateful == expect_stateful);
  if (stateful) CHECK(episodes > 0);  // the reset of a row's state was exercised
}

}  // namespace

TEST_CASE("export: the TorchScript policy acts as the trained one, bit for bit", "[export]") {
  const std::string dir = mvrl_test::temp_dir("export");
  const std::string cartpole = train("cartpole_ppo.json", R"(["ppo", "mv-mf"])", 4096, dir);
  for (int view : {0, 1}) {
    check_round_trip(cartpole, "ppo", view, dir + "/ppo.pt");
    check_round_trip(cartpole, "mv-mf", view, dir + "/mvmf.pt");
  }
  // MV-PT: the view's encoder (the posterior mean) in front of PPO on the
  // latent, in the policy view and in the view PPO never trained in.
  const std::string mvpt_dir = mvrl_test::temp_dir("export_mvpt");
  const std::string mvpt = train("cartpole_mvpt.json", R"(["mv-pt"])", 2048, mvpt_dir);
  for (int view : {0, 1}) check_round_trip(mvpt, "mv-pt", view, mvpt_dir + "/mvpt.pt");
  const std::string hopper_dir = mvrl_test::temp_dir("export_hopper");
  const std::string hopper = train("hopper_ppo.json", R"(["ppo"])", 2048, hopper_dir);
  check_round_trip(hopper, "ppo", 1, hopper_dir + "/ppo.pt");
}

TEST_CASE("export: policies with memory carry it as the script's state, bit for bit", "[export]") {
  // Recurrent PPO (the actor's LSTM cell) and MV-PT with the filtering
  // posterior (the model's memory, stepped on the action), in the policy
  // view and in the view the policy never trained in.
  const std::string dir = mvrl_test::temp_dir("export_recurrent");
  const std::string ppo = train("cartpole_ppo.json", R"(["ppo"])", 2048, dir, {{"ppo", {{"recurrent", true}}}});
  for (int view : {0, 1}) check_round_trip(ppo, "ppo", view, dir + "/ppo.pt", std::nullopt, true);
  const std::string mvpt_dir = mvrl_test::temp_dir("export_filtering");
  const std::string mvpt =
      train("cartpole_mvpt.json", R"(["mv-pt"])", 2048, mvpt_dir,
            {{"mv-pt",
              {{"pretrain_iterations", 5},
               {"model_iterations", 1},
               {"model", {{"filtering_posterior", true}, {"learner", {{"objective", "elbo"}}}}}}}});
  for (int view : {0, 1}) check_round_trip(mvpt, "mv-pt", view, mvpt_dir + "/mvpt.pt", std::nullopt, true);
  // Continuous actions (Pendulum): float actions equal to the last bit only if
  // every state step does; MV-PT's memory then reads the action itself.
  const std::string pendulum_dir = mvrl_test::temp_dir("export_recurrent_pendulum");
  const std::string pendulum = train("pendulum_ppo.json", R"(["ppo"])", 2048, pendulum_dir, {{"ppo", {{"recurrent", true}}}});
  check_round_trip(pendulum, "ppo", 0, pendulum_dir + "/ppo.pt", std::nullopt, true);
  const std::string pmvpt_dir = mvrl_test::temp_dir("export_filtering_pendulum");
  const json to_pendulum = {
      {"env", {{"name", "pendulum"}, {"options", nullptr}}},
      {"mv-pt",
       {{"random_rollouts", 4},
        {"target_rollouts", 4},
        {"pretrain_iterations", 5},
        {"model_iterations", 1},
        {"ppo", {{"horizon", 256}, {"epochs", 2}}},
        {"model", {{"filtering_posterior", true}, {"learner", {{"objective", "elbo"}}}}}}}};
  const std::string pmvpt = train("cartpole_mvpt.json", R"(["mv-pt"])", 2048, pmvpt_dir, to_pendulum);
  for (int view : {0, 1}) check_round_trip(pmvpt, "mv-pt", view, pmvpt_dir + "/mvpt.pt", std::nullopt, true);
}

TEST_CASE("export: a policy that cannot be written says so", "[export]") {
  RandomPolicy random(Space::discrete(2));
  PolicyScript script({Space::box({4}, -1.0f, 1.0f)}, Space::discrete(2));
  REQUIRE_THROWS_WITH(random.to_script(script), Catch::Contains("cannot be exported to TorchScript yet"));
}

TEST_CASE("export: DDPG+HER's actor acts as the trained one, bit for bit, per view and on both views", "[export][ddpg_her]") {
  // Parking: each view [observation part, achieved goal, desired goal]; the
  // script splits the goal off, normalises both, and scales tanh to the bounds.
  const std::string dir = mvrl_test::temp_dir("export_ddpg");
  const std::string ddpg = train("parking_ddpg.json", R"(["ddpg-her"])", 600, dir);
  const std::string mvmf_dir = mvrl_test::temp_dir("export_mvmf_ddpg");
  const std::string mvmf = train("parking_mvmf.json", R"(["mv-mf-ddpg-her"])", 600, mvmf_dir);
  for (int view : {0, 1}) check_round_trip(ddpg, "ddpg-her", view, dir + "/ddpg.pt");
  // MV-MF tests every view at once ("all"); and with one view present, the
  // script averages the desired goal over that view alone.
  check_round_trip(mvmf, "mv-mf-ddpg-her", 0, mvmf_dir + "/mvmf_ddpg.pt");
  for (int view : {0, 1})
    check_round_trip(mvmf, "mv-mf-ddpg-her", view, mvmf_dir + "/mvmf_ddpg.pt", ViewSchedule::fixed(view));
  // MV-PT with DDPG+HER: the model's latent of each view's observation part
  // (the goals cut off) in front of the actor, in the policy view and in the
  // view the actor never trained in.
  const std::string mvpt_dir = mvrl_test::temp_dir("export_mvpt_ddpg");
  const json small = {{"mv-pt-ddpg-her",
                       {{"random_rollouts", 2}, {"target_rollouts", 2}, {"pretrain_iterations", 1}, {"model_every", 200}}}};
  const std::string mvpt = train("parking_mvpt.json", R"(["mv-pt-ddpg-her"])", 200, mvpt_dir, small);
  for (int view : {0, 1}) check_round_trip(mvpt, "mv-pt-ddpg-her", view, mvpt_dir + "/mvpt_ddpg.pt");
}

TEST_CASE("export: MV-PT on image views (Pong) acts as the trained one, bit for bit", "[export][pong]") {
  // The model's per-view VAEs read the flat 64x64 frames; the script reshapes
  // each [B, 1, 64, 64] view as the run does.
  const std::string dir = mvrl_test::temp_dir("export_pong_mvpt");
  const json tiny = {
      {"env", {{"options", {{"max_episode_steps", 50}}}}},
      {"mv-pt",
       {{"random_rollouts", 2},
        {"target_rollouts", 2},
        {"pretrain_iterations", 2},
        {"model_iterations", 1},
        {"model",
         {{"latent_dim", 8}, {"memory_hidden", 16}, {"hidden", {16}},
          {"learner", {{"prediction_minibatches", 2}, {"reconstruction_minibatches", 2}, {"batch", 4}, {"length", 4}}}}},
        {"ppo", {{"num_envs", 1}, {"horizon", 64}, {"epochs", 1}, {"minibatch_size", 32}}}}}};
  const std::string pong = train("pong_ppo_mirror.json", R"(["mv-pt"])", 128, dir, tiny);
  for (int view : {0, 1}) check_round_trip(pong, "mv-pt", view, dir + "/pong_mvpt.pt");
}
