// MV-PT and MV-MB pieces: the latent policy's choice of encoder per view,
// the episode buffer, interaction counting (random rollouts included), and
// a tiny two-view task on which the policy acts in both views.
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>

#include "algorithms/evaluation.h"
#include "algorithms/mv_mb/latent_dynamics.h"
#include "algorithms/mv_pt/latent_model.h"
#include "algorithms/mv_pt/random_rollouts.h"
#include "algorithms/trainer.h"
#include "core/cli.h"
#include "core/scalars.h"
#include "envs/registry.h"
#include "run_compare.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

// Cartpole seen as itself and as a fixed linear mix of its 4 elements plus
// 2 dummy zeros (a tiny second view the policy is never trained in).
EnvConfig two_view_cartpole() {
  json env = {{"name", "cartpole"},
              {"views",
               {{{"name", "original"}, {"type", "identity"}},
                {{"name", "mixed"}, {"type", "paper_noisy"}, {"dummy_dims", 2}, {"noise_std", 0.0}}}}};
  ConfigReader r(env, "env");
  return read_env_config(r);
}

// Parking seen as itself and through the paper's noisy view, 10-step episodes.
EnvConfig two_view_parking() {
  json env = {{"name", "parking"},
              {"options", {{"layout", "2019"}, {"max_episode_steps", 10}}},
              {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}}};
  ConfigReader r(env, "env");
  return read_env_config(r);
}

// A tiny mv-pt-ddpg-her section: 2 random rollouts, one learner iteration per
// refit (refits every model_every, which the tests set), one-step cycles.
json tiny_mvpt_ddpg_section() {
  return {{"random_rollouts", 2},
          {"pretrain_iterations", 1},
          {"model_iterations", 1},
          {"model", {{"latent_dim", 4}, {"hidden", {16}}, {"learner", {{"length", 4}, {"batch", 4}}}}},
          {"ddpg-her", {{"hidden", {16}}, {"batch_size", 8}, {"batches", 1}, {"cycles", 1}, {"steps_per_cycle", 1}}}};
}

std::unique_ptr<Trainer> mvpt(const EnvConfig& env, json section, int64_t total = 10000) {
  // Short windows: random Cartpole episodes last 8 to ~60 steps.
  section["model"] = {{"learner", {{"length", 6}, {"batch", 16}, {"view_lr", 1e-3}}}};
  ConfigReader r(section, "mv-pt");
  return make_trainer("mv-pt", r, TrainerContext{env, 0, total});
}

}  // namespace

TEST_CASE("mv-pt: each row is inferred by the scheduled view's encoder, or a present view in all mode", "[mv_pt]") {
  torch::manual_seed(0);
  const std::vector<Space> spaces{Space::box({4}, -kInf, kInf), Space::box({6}, -kInf, kInf)};
  LatentModel m(LatentModelOptions{}, spaces, Space::discrete(2));
  VecObs obs;
  obs.views = {torch::randn({4, 4}), torch::randn({4, 6})};
  obs.active = torch::tensor({0, 1, -1, -1}, torch::kInt64);
  obs.present = torch::tensor({1, 0, 0, 1, 0, 1, 1, 1}, torch::kUInt8).reshape({4, 2});
  REQUIRE(m.inferring_view(obs, 0).equal(torch::tensor({0, 1, 1, 0}, torch::kInt64)));
  REQUIRE(m.inferring_view(obs, 1).equal(torch::tensor({0, 1, 1, 1}, torch::kInt64)));
  const torch::Tensor z = m.infer(obs, 0);
  REQUIRE(z.sizes().vec() == std::vector<int64_t>{4, m.latent_dim()});
  REQUIRE(torch::allclose(z[0], m.infer(0, obs.views[0].slice(0, 0, 1))[0]));
  REQUIRE(torch::allclose(z[1], m.infer(1, obs.views[1].slice(0, 1, 2))[0]));
  REQUIRE(torch::allclose(z[2], m.infer(1, obs.views[1].slice(0, 2, 3))[0]));
  REQUIRE(torch::allclose(z[3], m.infer(0, obs.views[0].slice(0, 3, 4))[0]));
}

TEST_CASE("mv-pt: random rollouts keep the policy view and the other views separately", "[mv_pt]") {
  const EnvConfig env = two_view_cartpole();
  EpisodeBuffer buffer({4, 6}, true, 2);
  const int64_t steps = gather_random_rollouts(env, 5, 2, 0, 7, buffer);
  REQUIRE(buffer.num_episodes() == 5);
  REQUIRE(buffer.transitions(0) == steps);  // every step is an interaction and was kept for view 0
  REQUIRE(buffer.transitions(1) < steps);
  REQUIRE(buffer.transitions(1) == buffer.episodes()[0].length() + buffer.episodes()[1].length());
  REQUIRE(buffer.richest_view() == 0);
  const SequenceBatch b = buffer.sample(3, 4);
  REQUIRE(b.frames[0].sizes().vec() == std::vector<int64_t>{3, 5, 4});
  REQUIRE(b.frames[1].sizes().vec() == std::vector<int64_t>{3, 5, 6});
  REQUIRE(b.actions[0].sizes().vec() == std::vector<int64_t>{3, 4});
  // Frame t+1 of an episode follows from frame t: the cart moves by tau * x_dot.
  const auto& e = buffer.episodes()[0];
  REQUIRE(e.frames[0][1][0].item<double>() ==
          Approx(e.frames[0][0][0].item<double>() + 0.02 * e.frames[0][0][1].item<double>()).margin(1e-6));
  REQUIRE(torch::allclose(b.frames[1].slice(2, 4, 6), torch::zeros({3, 5, 2})));  // the dummy dimensions
}

TEST_CASE("mv-pt: interactions count the random rollouts and every PPO step", "[mv_pt]") {
  const EnvConfig env = two_view_cartpole();
  auto t = mvpt(env, {{"random_rollouts", 4},
                      {"target_rollouts", 2},
                      {"pretrain_iterations", 1},
                      {"model_iterations", 1},
                      {"ppo", {{"horizon", 64}, {"epochs", 1}}}});
  REQUIRE(t->interactions() == 0);
  const std::string dir = mvrl_test::temp_dir("mvpt_count");
  ScalarWriter log(dir + "/scalars.csv");
  t->train_until(1, log);  // the random rollouts alone pass 1 interaction
  const int64_t random = t->timing()["random_interactions"];
  REQUIRE(random >= 4 * 8);  // a random Cartpole episode lasts at least 8 steps
  REQUIRE(t->interactions() == random);
  REQUIRE(t->timing()["policy_updates"] == 0);
  t->train_until(random + 100, log);  // two PPO iterations of 64 steps
  const json timing = t->timing();
  REQUIRE(timing["policy_updates"] == 2);
  REQUIRE(t->interactions() == random + 2 * 64);
  REQUIRE(timing["model_updates"] == 3 * (20 + 10));  // three learner iterations of 20 + 10 minibatches
}

TEST_CASE("mv-pt: the agent's episodes feed the policy view only, or every view with record_all_views",
          "[mv_pt]") {
  const EnvConfig env = two_view_cartpole();
  for (const bool all : {false, true}) {
    CAPTURE(all);
    auto t = mvpt(env, {{"random_rollouts", 3},
                        {"pretrain_iterations", 1},
                        {"model_iterations", 0},
                        {"record_all_views", all},
                        {"ppo", {{"horizon", 128}, {"epochs", 1}}}});
    const std::string dir = mvrl_test::temp_dir("mvpt_record");
    ScalarWriter log(dir + "/scalars.csv");
    t->train_until(1, log);
    const std::vector<int64_t> before = t->timing()["model_data_transitions"];
    REQUIRE(before[0] == before[1]);  // 3 random rollouts, every view kept
    t->train_until(t->interactions() + 128, log);
    const std::vector<int64_t> after = t->timing()["model_data_transitions"];
    REQUIRE(after[0] > before[0]);  // the agent's finished episodes
    if (all)
      REQUIRE(after[1] == after[0]);
    else
      REQUIRE(after[1] == before[1]);
  }
}

TEST_CASE("mv-pt: MV-PT with DDPG+HER refits its encoder on agent data", "[mv_pt]") {
  // Algorithm 2, line 4: the model trains on D_rand and D_RL. Parking, two
  // views, 10-step episodes; refits of 1 learner iteration every 20 interactions.
  const EnvConfig cfg = two_view_parking();
  json section = tiny_mvpt_ddpg_section();
  section["model_every"] = 20;
  ConfigReader r(section, "mv-pt-ddpg-her");
  auto t = make_trainer("mv-pt-ddpg-her", r, TrainerContext{cfg, 0, 1000});
  const std::string dir = mvrl_test::temp_dir("mvpt_ddpg_refit");
  ScalarWriter log(dir + "/scalars.csv");
  t->train_until(1, log);
  REQUIRE(t->interactions() == 20);  // 2 random rollouts of 10 steps
  const std::vector<int64_t> before = t->timing()["model_data_transitions"];
  REQUIRE(before == std::vector<int64_t>{20, 20});
  REQUIRE(t->view_interactions(2) == std::vector<int64_t>{20, 20});
  REQUIRE(t->timing()["model_updates"] == 20 + 10);  // the pretraining iteration
  t->train_until(60, log);
  // The target view's count stays at its random rollouts (the few-shot cost).
  REQUIRE(t->view_interactions(2) == std::vector<int64_t>{t->interactions(), 20});
  json filtered = section;
  filtered["model"]["filtering_posterior"] = true;
  filtered["model"]["learner"]["objective"] = "elbo";
  ConfigReader rf(filtered, "mv-pt-ddpg-her");
  MVRL_REQUIRE_THROWS_CONTAINING(make_trainer("mv-pt-ddpg-her", rf, TrainerContext{cfg, 0, 1000}),
                                 "the filtering posterior is for mv-pt and mv-mb");
  const json timing = t->timing();
  const std::vector<int64_t> after = timing["model_data_transitions"];
  // The agent's finished episodes joined the policy view's data (40 steps:
  // 4 episodes unless one parked early); the other view's data is unchanged.
  REQUIRE(after[0] >= 20 + 30);
  REQUIRE(after[0] <= 20 + 40);
  REQUIRE(after[1] == 20);
  REQUIRE(timing["model_updates"] == 3 * (20 + 10));  // refits at 40 and 60
  REQUIRE(timing["replay_row_dim"] == 6);  // raw observation parts, encoded at sample time (latent_dim 4)
}

TEST_CASE("mv-pt: with DDPG+HER the same trainer records target episodes and keeps them through a checkpoint",
          "[mv_pt]") {
  // One MV-PT over either agent: target_policy_episodes, written for PPO,
  // works with DDPG+HER too, and its data (the other view's observation part)
  // and counts survive save and load.
  const EnvConfig cfg = two_view_parking();
  json section = tiny_mvpt_ddpg_section();
  section["model_every"] = 10;
  section["target_policy_episodes"] = 1;
  auto make = [&] {
    ConfigReader r(section, "mv-pt-ddpg-her");
    return make_trainer("mv-pt-ddpg-her", r, TrainerContext{cfg, 0, 1000});
  };
  auto t = make();
  const std::string dir = mvrl_test::temp_dir("mvpt_ddpg_target");
  ScalarWriter log(dir + "/scalars.csv");
  t->train_until(1, log);
  REQUIRE(t->interactions() == 20);
  t->train_until(30, log);  // ten one-step cycles, then one target episode of at most 10 steps
  const json timing = t->timing();
  const int64_t target = timing["target_policy_interactions"];
  REQUIRE(target >= 1);
  REQUIRE(target <= 10);
  REQUIRE(t->interactions() == 30 + target);
  const std::vector<int64_t> data = timing["model_data_transitions"];
  REQUIRE(data[1] == 20 + target);  // the target episode reached the other view's data
  REQUIRE(t->view_interactions(2) == std::vector<int64_t>{t->interactions(), 20 + target});
  CheckpointWriter w("mv-pt-ddpg-her");
  t->save(w);
  w.save(dir + "/ckpt.pt");
  auto u = make();
  CheckpointReader r(dir + "/ckpt.pt");
  u->load(r);
  REQUIRE(u->interactions() == t->interactions());
  REQUIRE(u->timing()["target_policy_interactions"] == target);
  REQUIRE(u->timing()["model_data_transitions"] == timing["model_data_transitions"]);
}

TEST_CASE("mv-pt: target_policy_episodes records whole episodes of the policy for the other view and counts them",
          "[mv_pt]") {
  const EnvConfig env = two_view_cartpole();
  for (const std::string act_in : {"target", "policy"}) {
    CAPTURE(act_in);
    auto t = mvpt(env, {{"random_rollouts", 3},
                        {"pretrain_iterations", 1},
                        {"model_iterations", 0},
                        {"target_policy_episodes", 2},
                        {"target_episodes_act_in", act_in},
                        {"ppo", {{"horizon", 64}, {"epochs", 1}}}});
    const std::string dir = mvrl_test::temp_dir("mvpt_target_episodes");
    ScalarWriter log(dir + "/scalars.csv");
    t->train_until(1, log);
    const int64_t random = t->interactions();
    const std::vector<int64_t> before = t->timing()["model_data_transitions"];
    t->train_until(random + 1, log);  // one PPO iteration, then two episodes for the other view
    const json timing = t->timing();
    const int64_t target = timing["target_policy_interactions"];
    REQUIRE(target >= 2 * 8);  // two Cartpole episodes of at least 8 steps
    REQUIRE(t->interactions() == random + 64 + target);
    const std::vector<int64_t> after = timing["model_data_transitions"];
    REQUIRE(after[1] - before[1] == target);  // all of them reach the other view
    // The policy view: the agent's finished episodes, plus the recorded ones
    // where the policy acted in it.
    if (act_in == "target")
      REQUIRE(after[0] - before[0] <= 64);
    else
      REQUIRE(after[0] - before[0] >= target);
    // Resuming restores the count.
    CheckpointWriter w("mv-pt");
    t->save(w);
    w.save(dir + "/ckpt.pt");
    auto u = mvpt(env, {{"random_rollouts", 3}, {"target_policy_episodes", 2}, {"ppo", {{"horizon", 64}}}});
    CheckpointReader r(dir + "/ckpt.pt");
    u->load(r);
    REQUIRE(u->timing()["target_policy_interactions"] == target);
  }
}

TEST_CASE("mv-pt: freeze_model_at stops the model's training and the target episodes", "[mv_pt]") {
  const EnvConfig env = two_view_cartpole();
  auto t = mvpt(env, {{"random_rollouts", 3},
                      {"pretrain_iterations", 1},
                      {"model_iterations", 1},
                      {"target_policy_episodes", 1},
                      {"freeze_model_at", 1},
                      {"ppo", {{"horizon", 64}, {"epochs", 1}}}});
  const std::string dir = mvrl_test::temp_dir("mvpt_freeze");
  ScalarWriter log(dir + "/scalars.csv");
  t->train_until(1, log);  // random rollouts and pretraining: past the freeze point already
  const int64_t updates = t->timing()["model_updates"];
  REQUIRE(updates == 20 + 10);
  t->train_until(t->interactions() + 128, log);  // two PPO iterations
  const json timing = t->timing();
  REQUIRE(timing["policy_updates"] == 2);
  REQUIRE(timing["model_updates"] == updates);
  REQUIRE(timing["target_policy_interactions"] == 0);
}

TEST_CASE("mv-pt: align_after_freeze keeps recording target episodes and aligns only the target encoders",
          "[mv_pt]") {
  const EnvConfig env = two_view_cartpole();
  json section = {{"random_rollouts", 3},
                  {"pretrain_iterations", 1},
                  {"model_iterations", 1},
                  {"target_policy_episodes", 1},
                  {"target_episodes_act_in", "policy"},
                  {"freeze_model_at", 1},
                  {"align_after_freeze", true},
                  {"ppo", {{"horizon", 64}, {"epochs", 1}}}};
  section["model"] = {{"learner", {{"length", 6}, {"batch", 16}}}, {"correspondence_updates", 5}};
  ConfigReader r(section, "mv-pt");
  auto t = make_trainer("mv-pt", r, TrainerContext{env, 0, 10000});
  const std::string dir = mvrl_test::temp_dir("mvpt_align_after_freeze");
  ScalarWriter log(dir + "/scalars.csv");
  t->train_until(1, log);
  const int64_t updates = t->timing()["model_updates"];
  t->train_until(t->interactions() + 64, log);
  const json timing = t->timing();
  REQUIRE(timing["model_updates"] == updates);          // the learner stays frozen
  REQUIRE(timing["target_policy_interactions"] > 0);    // target data still comes in
  const auto rows = read_scalars(dir + "/scalars.csv");
  REQUIRE(std::any_of(rows.begin(), rows.end(), [](const ScalarRow& row) { return row.tag == "model/L_c"; }));

  json bad = section;
  bad["freeze_model_at"] = 0;
  ConfigReader rb(bad, "mv-pt");
  REQUIRE_THROWS_WITH(make_trainer("mv-pt", rb, TrainerContext{env, 0, 10000}), Catch::Contains("align_after_freeze"));
}

TEST_CASE("mv-pt: a latent policy trained in one view acts in both on a tiny two-view task", "[mv_pt]") {
  // The model learns one latent state for both views from 20 random
  // rollouts; the (briefly trained) policy then takes nearly the same
  // actions from either view's observation of the same states.
  torch::manual_seed(3);
  const EnvConfig env = two_view_cartpole();
  auto t = mvpt(env, {{"random_rollouts", 20},
                      {"pretrain_iterations", 50},
                      {"model_iterations", 0},
                      // Mean latents: agreement of a 2,000-step policy measures the encoders, not
                      // the noise a policy trained on sampled latents tolerates.
                      {"policy_latent", "mean"},
                      {"ppo", {{"horizon", 256}}}});
  const std::string dir = mvrl_test::temp_dir("mvpt_two_view");
  ScalarWriter log(dir + "/scalars.csv");
  t->train_until(2000, log);
  // The same states in both views: all views present, once acted on through
  // view 0 (active 0) and once through view 1 (active 1).
  auto probe = make_multi_view_env(env, ViewSchedule::all());
  Policy& pi = t->policy_for_view(1);
  REQUIRE(&pi == &t->policy_for_view(0));  // one policy for every view
  std::vector<torch::Tensor> v0, v1;
  MultiViewObs o = probe->reset(11);
  for (int i = 0; i < 200; ++i) {
    v0.push_back(torch::tensor(o.views[0]));
    v1.push_back(torch::tensor(o.views[1]));
    auto s = probe->step(Vec{static_cast<float>(i % 3 == 0)});
    o = (s.terminated || s.truncated) ? probe->reset() : s.obs;
  }
  VecObs batch;
  batch.views = {torch::stack(v0), torch::stack(v1)};
  batch.present = torch::ones({200, 2}, torch::kUInt8);
  batch.active = torch::zeros({200}, torch::kInt64);
  const torch::Tensor a0 = pi.act(batch, true);
  batch.active = torch::ones({200}, torch::kInt64);
  const torch::Tensor a1 = pi.act(batch, true);
  const double agree = a0.eq(a1).to(torch::kFloat32).mean().item<double>();
  INFO("actions agreeing between the views: " << agree);
  REQUIRE(agree > 0.85);
  const double pushes_right = a0.to(torch::kFloat32).mean().item<double>();
  INFO("share of action 1 in view 0: " << pushes_right);
  REQUIRE(pushes_right > 0.1);  // not one constant action (that would agree trivially)
  REQUIRE(pushes_right < 0.9);
  // And it runs as a test policy in the untrained view.
  const EvalResult r = evaluate(pi, env, ViewSchedule::fixed(1), 2, 5, 2);
  REQUIRE(r.returns.size() == 2);
}

TEST_CASE("mv-mb: imagined rollouts feed back the means or sample as in the paper algorithm 1", "[mv_pt]") {
  torch::manual_seed(0);
  const std::vector<Space> spaces{Space::box({4}, -kInf, kInf), Space::box({6}, -kInf, kInf)};
  LatentModel m(LatentModelOptions{}, spaces, Space::discrete(2));
  const int64_t P = 4000;
  const torch::Tensor z = m.infer(0, torch::randn({1, 4})).expand({P, m.latent_dim()}).contiguous();
  const torch::Tensor a = torch::ones({P}, torch::kInt64);
  LatentDynamics mean(m, 0, Imagination::mean), latent(m, 0, Imagination::sample_latent),
      full(m, 0, Imagination::sample);
  const torch::Tensor s0 = mean.pack(z, m.model()->memory->initial_state(P));

  const torch::Tensor s_mean = mean.step(s0, a);
  REQUIRE(s_mean.equal(mean.step(s0, a)));
  REQUIRE(torch::allclose(s_mean, s_mean[0].expand_as(s_mean)));  // one input, one prediction
  const torch::Tensor o_mean = mean.observation(s_mean);
  REQUIRE(o_mean.equal(mean.observation(s_mean)));

  // Sampled latents spread around the predicted mean; the memory part is the same.
  const int64_t K = m.latent_dim();
  const torch::Tensor s_draw = latent.step(s0, a);
  REQUIRE_FALSE(torch::allclose(s_draw.narrow(1, 0, K), s_mean.narrow(1, 0, K)));
  REQUIRE(s_draw.narrow(1, K, s_draw.size(1) - K).equal(s_mean.narrow(1, K, s_mean.size(1) - K)));
  REQUIRE(torch::allclose(s_draw.narrow(1, 0, K).mean(0), s_mean[0].narrow(0, 0, K), 0.0, 0.1));
  REQUIRE(latent.observation(s_mean).equal(o_mean));  // the decoded mean

  // Sampled observations: the decoder's unit variance in model space, i.e.
  // decoder_std in raw units before any scaling is set.
  const torch::Tensor o_draw = full.observation(s_mean);
  REQUIRE(torch::allclose(o_draw.mean(0), o_mean[0], 0.0, 0.02));
  const torch::Tensor sd = o_draw.std(0);
  REQUIRE(sd.min().item<double>() > 0.9 * LatentModelOptions{}.decoder_std);
  REQUIRE(sd.max().item<double>() < 1.1 * LatentModelOptions{}.decoder_std);
  REQUIRE(parse_choice("imagination", "sample", imagination_names()) == Imagination::sample);
  REQUIRE_THROWS_WITH(parse_choice("imagination", "samples", imagination_names()), Catch::Contains("samples"));
}

TEST_CASE("mv-pt: a run stopped by a signal mid-way and resumed equals an uninterrupted one, row for row",
          "[mv_pt][experiment]") {
  const std::string dir = mvrl_test::temp_dir("mvpt_resume");
  json c = load_config_file(std::string(MVRL_SOURCE_DIR) + "/experiments/configs/cartpole_mvpt.json");
  c["seeds"] = {0};
  c["total_interactions"] = 4096;
  c["checkpoint_every"] = 256;
  c["eval"] = {{"every", 512}, {"episodes", 2}, {"num_envs", 2}};
  c["plot"] = false;
  c["mv-pt"]["random_rollouts"] = 4;
  c["mv-pt"]["pretrain_iterations"] = 2;
  c["mv-pt"]["target_policy_episodes"] = 1;  // the target episodes' seeds and data resume too
  c["mv-pt"]["model"]["hidden"] = {16};
  c["mv-pt"]["model"]["memory_hidden"] = 16;
  c["mv-pt"]["ppo"]["horizon"] = 64;
  std::ofstream(dir + "/config.json") << c.dump(2);
  const std::string exe = std::string(MVRL_BIN_DIR) + "/mvrl_policy_learning ";
  using mvrl_test::shell;
  REQUIRE(shell(exe + dir + "/config.json --out " + dir + "/full > " + dir + "/full.log 2>&1") == 0);
  // SIGTERM once the first checkpoint is written (episodes are running then), then --resume.
  const int stopped = shell(exe + dir + "/config.json --out " + dir + "/cut > " + dir + "/cut.log 2>&1 & q=$!; " +
                            "for i in $(seq 1200); do ls " + dir + "/cut/mv-pt/seed_0/checkpoints/ckpt_*.pt > /dev/null 2>&1 " +
                            "&& break; sleep 0.02; done; kill -TERM $q; wait $q");
  INFO(mvrl_test::read_text(dir + "/cut.log"));
  REQUIRE(stopped == 130);
  REQUIRE(shell(exe + "--resume " + dir + "/cut > " + dir + "/resume.log 2>&1") == 0);
  const auto full = mvrl_test::rows_without_wall_time(dir + "/full/mv-pt/seed_0/scalars.csv");
  REQUIRE(full.size() > 50);
  CHECK(mvrl_test::rows_without_wall_time(dir + "/cut/mv-pt/seed_0/scalars.csv") == full);
}
