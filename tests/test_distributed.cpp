// Data-parallel training on c10d (core/distributed.h): the collectives over
// two ranks on loopback, errors instead of hangs, and DD-PPO's update on two
// ranks with half the envs each against one agent with all of them. The two
// ranks are two threads of this process, each with its own process group.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <deque>
#include <future>
#include <thread>

#include "algorithms/ddpg_her/ddpg_her_agent.h"
#include "algorithms/gradient_step.h"
#include "algorithms/multi_view_model/learner.h"
#include "algorithms/mv_pt/latent_model.h"
#include "algorithms/ppo/ppo_agent.h"
#include "algorithms/trainer_support.h"
#include "core/checkpoint.h"
#include "core/cli.h"
#include "core/config.h"
#include "core/distributed.h"
#include "core/scalars.h"
#include "envs/registry.h"
#include "models/multi_view_model.h"
#include "ppo_test_access.h"
#include "run_compare.h"
#include "pong_model_config.h"
#include "test_helpers.h"


using namespace mvrl;

namespace {

int next_port() {
  static int k = 0;
  return 20000 + static_cast<int>((::getpid() * 13 + 7 * k++) % 20000);
}

DistributedOptions options_for(int rank, int world, int port, double timeout_s = 20) {
  DistributedOptions o;
  o.master_addr = "127.0.0.1";
  o.master_port = port;
  o.world_size = world;
  o.rank = rank;
  o.timeout_s = timeout_s;
  return o;
}

// Two ranks joined on loopback (each connect() blocks until both arrive).
std::pair<std::shared_ptr<DataParallelGroup>, std::shared_ptr<DataParallelGroup>> connect_pair(double timeout_s = 20) {
  const int port = next_port();
  auto one = std::async(std::launch::async, [&] { return DataParallelGroup::connect(options_for(1, 2, port, timeout_s)); });
  auto zero = DataParallelGroup::connect(options_for(0, 2, port, timeout_s));
  return {zero, one.get()};
}

}  // namespace

TEST_CASE("distributed: all-reduce, broadcast and agreement over two ranks on loopback", "[distributed]") {
  auto [g0, g1] = connect_pair();
  REQUIRE(g0->rank() == 0);
  REQUIRE(g1->rank() == 1);
  REQUIRE(g1->world_size() == 2);
  auto on_both = [&](auto&& f) {
    auto other = std::async(std::launch::async, [&] { return f(*g1); });
    auto mine = f(*g0);
    return std::make_pair(mine, other.get());
  };
  auto [s0, s1] = on_both([](DataParallelGroup& g) {
    torch::Tensor t = torch::arange(4, torch::kFloat32) + 10 * g.rank();
    g.all_reduce_sum(t, "a test tensor");
    return t;
  });
  CHECK(torch::equal(s0, torch::tensor({10.f, 12.f, 14.f, 16.f})));
  CHECK(torch::equal(s0, s1));
  auto [m0, m1] = on_both([](DataParallelGroup& g) {
    torch::Tensor t = torch::full({3}, 2.0 + 4.0 * g.rank(), torch::kFloat64);
    g.all_reduce_mean(t, "a test tensor");
    return t;
  });
  CHECK(torch::allclose(m0, torch::full({3}, 4.0, torch::kFloat64)));
  CHECK(torch::equal(m0, m1));
  auto [b0, b1] = on_both([](DataParallelGroup& g) {
    torch::Tensor t = torch::full({2}, static_cast<float>(g.rank() + 5));
    g.broadcast(t, 1, "a test tensor");
    return t;
  });
  CHECK(torch::equal(b0, torch::full({2}, 6.f)));
  CHECK(torch::equal(b1, b0));
  auto [a0, a1] = on_both([](DataParallelGroup& g) { return g.any(g.rank() == 1, "a test flag"); });
  CHECK(a0);
  CHECK(a1);
  auto [n0, n1] = on_both([](DataParallelGroup& g) { return g.any(false, "a test flag"); });
  CHECK_FALSE(n0);
  CHECK_FALSE(n1);
  auto [f0, f1] = on_both([](DataParallelGroup& g) { return g.from_main(g.rank() == 0 ? 7.5 : -1.0, "a value"); });
  CHECK(f0 == 7.5);
  CHECK(f1 == 7.5);
  auto [u0, u1] = on_both([](DataParallelGroup& g) { return g.sum(1.0 + g.rank(), "a value"); });
  CHECK(u0 == 3.0);
  CHECK(u1 == 3.0);
}

TEST_CASE("distributed: a peer that never arrives or goes away ends the other rank with an error, not a hang",
          "[distributed]") {
  // Never arrives: rank 0 of 2 alone gives up after the timeout.
  const auto t0 = std::chrono::steady_clock::now();
  MVRL_REQUIRE_THROWS_CONTAINING(DataParallelGroup::connect(options_for(0, 2, next_port(), 1.5)),
                                 "rank 0 of 2: rendezvous at 127.0.0.1:");
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO("gave up after " << waited << " s");
  CHECK(waited >= 1.0);
  // Goes away: rank 1's group is destroyed; rank 0's next collective fails.
  auto [g0, g1] = connect_pair(5);
  g1.reset();
  torch::Tensor t = torch::ones({8});
  try {
    g0->all_reduce_sum(t, "the gradient");
    FAIL("the all-reduce with a departed peer returned");
  } catch (const DistributedError& e) {
    const std::string what = e.what();
    INFO(what);
    CHECK(what.find("rank 0 of 2: all-reduce of the gradient failed") != std::string::npos);
    CHECK(what.find("MVRL_DIST_TIMEOUT_S") != std::string::npos);
  }
  // Writing to a departed peer, as a fresh pair's first operation: EPIPE
  // and an error, never death by SIGPIPE (exit 141, no message).
  struct sigaction pipe_action {};
  REQUIRE(::sigaction(SIGPIPE, nullptr, &pipe_action) == 0);
  CHECK(pipe_action.sa_handler == SIG_IGN);
  auto [h0, h1] = connect_pair(5);
  h1.reset();
  torch::Tensor big = torch::ones({1 << 20});
  CHECK_THROWS_AS(h0->broadcast(big, 0, "the parameters"), DistributedError);
}

TEST_CASE("distributed: bad rendezvous variables are errors naming the variable", "[distributed]") {
  auto with_env = [](std::vector<std::pair<const char*, const char*>> vars) {
    for (const char* k : {"WORLD_SIZE", "RANK", "LOCAL_RANK", "MASTER_PORT", "MVRL_DIST_TIMEOUT_S"}) ::unsetenv(k);
    for (auto [k, v] : vars) ::setenv(k, v, 1);
  };
  with_env({});
  CHECK(distributed_options_from_env().world_size == 1);
  with_env({{"WORLD_SIZE", "2"}});
  MVRL_REQUIRE_THROWS_CONTAINING(distributed_options_from_env(), "RANK is not set");
  with_env({{"WORLD_SIZE", "2"}, {"RANK", "2"}});
  MVRL_REQUIRE_THROWS_CONTAINING(distributed_options_from_env(), "RANK=2: expected an integer in [0, 1]");
  with_env({{"WORLD_SIZE", "two"}});
  MVRL_REQUIRE_THROWS_CONTAINING(distributed_options_from_env(), "WORLD_SIZE=two");
  with_env({{"WORLD_SIZE", "2"}, {"RANK", "1"}, {"MASTER_PORT", "70000"}});
  MVRL_REQUIRE_THROWS_CONTAINING(distributed_options_from_env(), "MASTER_PORT=70000");
  with_env({{"WORLD_SIZE", "2"}, {"RANK", "1"}, {"MVRL_DIST_TIMEOUT_S", "-3"}});
  MVRL_REQUIRE_THROWS_CONTAINING(distributed_options_from_env(), "MVRL_DIST_TIMEOUT_S=-3");
  with_env({{"WORLD_SIZE", "4"}, {"RANK", "3"}, {"MASTER_PORT", "29555"}});
  const DistributedOptions o = distributed_options_from_env();
  CHECK(o.rank == 3);
  CHECK(o.local_rank == 3);  // LOCAL_RANK defaults to RANK (one machine)
  CHECK(o.master_port == 29555);
  with_env({});
}

namespace {

std::unique_ptr<PpoAgent> cartpole_agent(const EnvConfig& env, PpoConfig c, int num_envs) {
  c.num_envs = num_envs;
  torch::manual_seed(21);  // the same initial parameters for every agent
  auto vec = make_training_vec_env(env, ViewSchedule::fixed(0), num_envs);
  auto adapter = ObservationAdapter::single(vec->view_spaces(), 0);
  return std::make_unique<PpoAgent>(c, adapter, std::move(vec), 100000, "train/", 5);
}

}  // namespace

TEST_CASE("distributed: a DD-PPO update on 2 ranks with half the envs each equals one agent's with all the envs",
          "[distributed][ppo]") {
  json j = {{"name", "cartpole"}, {"views", {{{"name", "original"}, {"type", "identity"}}}}};
  ConfigReader reader(j, "env");
  const EnvConfig env = read_env_config(reader);
  struct Case {
    bool fused;
    double target_kl;
  };
  for (const Case k : {Case{true, 0.0}, Case{false, 0.0}, Case{true, 1e-9}}) {
    CAPTURE(k.fused, k.target_kl);
    PpoConfig c;
    c.horizon = 16;
    c.epochs = 3;
    c.minibatch_size = 32;  // the run's minibatch: 2 per epoch of 64 rows; 16 rows per rank
    c.entropy_coef = 0.01;
    c.target_kl = k.target_kl;
    c.fused_update = k.fused;
    const int N = 4, T = static_cast<int>(c.horizon), n = N / 2;
    auto whole = cartpole_agent(env, c, N);
    auto rank0 = cartpole_agent(env, c, n), rank1 = cartpole_agent(env, c, n);
    REQUIRE(std::string(whole->update_path()) == (k.fused ? "fused" : "autograd"));
    const std::string dir = mvrl_test::temp_dir("ddppo");
    ScalarWriter log(dir + "/scalars.csv");
    const auto rollout = PpoAgentTestAccess::collect(*whole, log);
    const int64_t local_rows = static_cast<int64_t>(T) * n;

    // Each rank's row order per epoch, and the one-process agent's order
    // that makes each of its minibatches the union of the ranks' shards.
    torch::manual_seed(99);
    std::deque<torch::Tensor> order0, order1, order_whole;
    for (int64_t e = 0; e < c.epochs; ++e) {
      const torch::Tensor p0 = torch::randperm(local_rows, torch::kInt64), p1 = torch::randperm(local_rows, torch::kInt64);
      order0.push_back(p0);
      order1.push_back(p1);
      auto global = [&](const torch::Tensor& local, int rank) {  // time-major row t*n + e  ->  t*N + rank*n + e
        return local.div(n, "floor") * N + rank * n + local.remainder(n);
      };
      std::vector<torch::Tensor> parts;
      const int64_t shard = c.minibatch_size / 2;
      for (int64_t start = 0; start < local_rows; start += shard) {
        parts.push_back(global(p0.slice(0, start, start + shard), 0));
        parts.push_back(global(p1.slice(0, start, start + shard), 1));
      }
      order_whole.push_back(torch::cat(parts));
    }
    auto from = [](std::deque<torch::Tensor>& q) {
      return [&q](int64_t) {
        torch::Tensor p = q.front();
        q.pop_front();
        return p;
      };
    };
    PpoAgentTestAccess::set_shuffle(*whole, from(order_whole));
    PpoAgentTestAccess::set_shuffle(*rank0, from(order0));
    PpoAgentTestAccess::set_shuffle(*rank1, from(order1));

    const PpoStats expected = PpoAgentTestAccess::update(*whole, rollout);
    auto [g0, g1] = connect_pair();
    auto other = std::async(std::launch::async, [&, g = g1] {
      rank1->set_data_parallel(g, 5);
      return PpoAgentTestAccess::update(*rank1, PpoAgentTestAccess::shard(rollout, 1, 2));
    });
    rank0->set_data_parallel(g0, 5);
    const PpoStats got0 = PpoAgentTestAccess::update(*rank0, PpoAgentTestAccess::shard(rollout, 0, 2));
    const PpoStats got1 = other.get();

    const auto pw = PpoAgentTestAccess::model(*whole)->parameters();
    const auto p0 = PpoAgentTestAccess::model(*rank0)->parameters(), p1 = PpoAgentTestAccess::model(*rank1)->parameters();
    double differ = 0;
    for (size_t i = 0; i < pw.size(); ++i) {
      REQUIRE(torch::equal(p0[i], p1[i]));  // the ranks stay identical
      differ = std::max(differ, (p0[i] - pw[i]).abs().max().item<double>());
    }
    INFO("largest difference from the one-process update: " << differ);
    CHECK(differ < 1e-5);
    CHECK(got0.values.at("epochs") == expected.values.at("epochs"));
    CHECK(got0.values.at("epochs") == (k.target_kl > 0 ? 1.0 : 3.0));
    for (const char* s : {"policy_loss", "value_loss", "entropy", "approx_kl", "grad_norm"}) {
      CAPTURE(s);
      CHECK(got0.values.at(s) == Approx(expected.values.at(s)).epsilon(1e-4).margin(1e-6));
      CHECK(got1.values.at(s) == got0.values.at(s));
    }
    CHECK(rank0->interactions_per_iteration() == whole->interactions_per_iteration());
  }
}

namespace {

using mvrl_test::shell;



std::string ddppo_config(const std::string& dir, int64_t total) {
  json c = {{"name", "tiny_ddppo"},
            {"seeds", {0}},
            {"threads", 1},
            {"env",
             {{"name", "cartpole"},
              {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}},
              {"num_envs", 4}}},
            {"methods", {"mv-mf"}},
            {"mv-mf", {{"num_envs", 4}, {"horizon", 32}, {"minibatch_size", 64}, {"epochs", 2}, {"anneal_lr", false}}},
            {"total_interactions", total},
            {"checkpoint_every", 256},
            {"eval", {{"every", 512}, {"episodes", 2}, {"num_envs", 2}}},
            {"plot", false}};
  const std::string f = dir + "/config_" + std::to_string(total) + ".json";
  std::ofstream(f) << c.dump(2);
  return f;
}

// Both ranks of `args` (rank 1 in the background); the exit status of each.
// (timeout --foreground: without it, timeout passes a signal on to the
// child and to its process group, and a second SIGTERM aborts at once.)
// `stop_when`: a path; once it exists, rank 0 alone gets SIGTERM.
// `rank1_args`: rank 1's own arguments (default: `args`).
std::pair<int, int> run_two_ranks(const std::string& args, const std::string& log_prefix,
                                  const std::string& stop_when = "", const std::string& rank1_args = "",
                                  const std::string& program = "mvrl_policy_learning") {
  const std::string exe = std::string(MVRL_BIN_DIR) + "/" + program;
  const std::string env = "WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(next_port()) +
                          " MVRL_DIST_TIMEOUT_S=30";
  const std::string status = log_prefix + ".status";
  std::string stop;
  if (!stop_when.empty())
    // `stop_when` may be a glob (a checkpoint file of any step).
    stop = "for i in $(seq 1200); do ls -d " + stop_when + " > /dev/null 2>&1 && break; sleep 0.05; done; kill -TERM $q; ";
  const int rc0 = shell(env + " RANK=1 timeout --foreground 300 " + exe + " " + (rank1_args.empty() ? args : rank1_args) + " > " + log_prefix + "_1.log 2>&1 & p=$!; " +
                        env + " RANK=0 timeout --foreground 300 " + exe + " " + args + " > " + log_prefix + "_0.log 2>&1 & q=$!; " +
                        stop + "wait $q; r=$?; wait $p; echo $? > " + status + "; exit $r");
  return {rc0, std::stoi(mvrl_test::read_text(status))};
}

// A 2-rank run into `out`, stopped by SIGTERM to rank 0 once `stop_when`
// exists (both ranks stop, exit 130), then resumed to its end (both exit 0).
void stop_and_resume(const std::string& args, const std::string& out, const std::string& stop_when,
                     const std::string& program = "mvrl_policy_learning") {
  auto [b0, b1] = run_two_ranks(args + " --out " + out, out + "_first", stop_when, "", program);
  INFO(mvrl_test::read_text(out + "_first_0.log") << mvrl_test::read_text(out + "_first_1.log"));
  REQUIRE(b0 == 130);
  REQUIRE(b1 == 130);
  auto [c0, c1] = run_two_ranks("--resume " + out, out + "_second", "", "", program);
  INFO(mvrl_test::read_text(out + "_second_0.log") << mvrl_test::read_text(out + "_second_1.log"));
  REQUIRE(c0 == 0);
  REQUIRE(c1 == 0);
}

}  // namespace

TEST_CASE("distributed: a 2-rank run of mvrl_policy_learning resumes exactly, and a killed rank ends the other",
          "[distributed][experiment]") {
  const std::string dir = mvrl_test::temp_dir("ddppo_run");
  // Straight through, against stopped by a signal to rank 0 and resumed.
  const std::string cfg = ddppo_config(dir, 8192);
  auto [a0, a1] = run_two_ranks(cfg + " --out " + dir + "/straight", dir + "/straight");
  INFO(mvrl_test::read_text(dir + "/straight_0.log") << mvrl_test::read_text(dir + "/straight_1.log"));
  REQUIRE(a0 == 0);
  REQUIRE(a1 == 0);
  const std::string run = "/mv-mf/seed_0";
  // (Once rank 1 has written a checkpoint: the directory itself exists from the start.)
  auto [b0, b1] = run_two_ranks(cfg + " --out " + dir + "/resumed", dir + "/first",
                                dir + "/resumed" + run + "/rank_1/checkpoints/ckpt_*.pt");
  INFO(mvrl_test::read_text(dir + "/first_0.log") << mvrl_test::read_text(dir + "/first_1.log"));
  REQUIRE(b0 == 130);  // both stop (rank 1 by agreement), with their checkpoints
  REQUIRE(b1 == 130);
  auto [c0, c1] = run_two_ranks("--resume " + dir + "/resumed", dir + "/second");
  INFO(mvrl_test::read_text(dir + "/second_0.log") << mvrl_test::read_text(dir + "/second_1.log"));
  REQUIRE(c0 == 0);
  REQUIRE(c1 == 0);
  const json summary = load_json_file(dir + "/straight" + run + "/summary.json");
  CHECK(summary["interactions"] == 8192);
  const auto straight = mvrl_test::rows_without_wall_time(dir + "/straight" + run + "/scalars.csv");
  CHECK(straight.size() > 20);
  CHECK(mvrl_test::rows_without_wall_time(dir + "/resumed" + run + "/scalars.csv") == straight);
  CHECK(load_json_file(dir + "/resumed" + run + "/summary.json")["final_eval_return"] == summary["final_eval_return"]);
  // Rank 1 keeps its shard (its envs) in its own directory.
  CHECK(std::filesystem::exists(dir + "/straight" + run + "/rank_1/checkpoints"));
  CHECK_FALSE(std::filesystem::exists(dir + "/straight" + run + "/rank_1/summary.json"));

  // Kill rank 1 once it trains: rank 0 exits with an error, not a hang.
  const std::string exe = std::string(MVRL_BIN_DIR) + "/mvrl_policy_learning";
  const std::string env = "WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(next_port()) +
                          " MVRL_DIST_TIMEOUT_S=20";
  const std::string long_cfg = ddppo_config(dir, 50000000);
  const int rc = shell(env + " RANK=1 " + exe + " " + long_cfg + " --out " + dir + "/killed > " + dir + "/k1.log 2>&1 & p=$!; " +
                       env + " RANK=0 timeout --foreground 120 " + exe + " " + long_cfg + " --out " + dir + "/killed > " + dir +
                       "/k0.log 2>&1 & q=$!; " + "for i in $(seq 600); do [ -e " + dir + "/killed" + run +
                       "/rank_1/checkpoints ] && break; sleep 0.1; done; kill -9 $p; wait $q");
  const std::string log0 = mvrl_test::read_text(dir + "/k0.log");
  INFO(log0);
  CHECK(rc == 1);  // an error, not 124 (the timeout) or 0
  CHECK(log0.find("rank 0 of 2") != std::string::npos);
}

namespace {

// The transitions of `view` in the model data a rank's checkpoint holds (EpisodeBuffer::save's "data.").
int64_t checkpointed_view_transitions(const std::string& file, int64_t view, int64_t num_views) {
  CheckpointReader r(file);
  const torch::Tensor lengths = r.tensor("data.lengths"), has = r.tensor("data.has");
  int64_t n = 0;
  for (int64_t e = 0; e < lengths.size(0); ++e)
    if (has[e * num_views + view].item<int64_t>() != 0) n += lengths[e].item<int64_t>();
  return n;
}

}  // namespace

TEST_CASE("distributed: a 2-rank MV-PT run counts both ranks' steps and resumes exactly", "[distributed][experiment][mv_pt]") {
  const std::string dir = mvrl_test::temp_dir("mvpt_dp");
  json c = {{"name", "tiny_mvpt_dp"},
            {"seeds", {0}},
            {"threads", 1},
            {"env",
             {{"name", "cartpole"},
              {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}}}},
            {"methods", {"mv-pt"}},
            {"mv-pt",
             {{"random_rollouts", 5},
              {"pretrain_iterations", 2},
              {"model_iterations", 1},
              {"model",
               {{"latent_dim", 4},
                {"memory_hidden", 16},
                {"hidden", {16}},
                {"learner", {{"prediction_minibatches", 2}, {"reconstruction_minibatches", 2}, {"batch", 4}, {"length", 4}}}}},
              {"ppo", {{"num_envs", 4}, {"horizon", 32}, {"minibatch_size", 64}, {"epochs", 2}, {"anneal_lr", false}}}}},
            {"total_interactions", 4096},
            {"checkpoint_every", 256},
            {"eval", {{"every", 512}, {"episodes", 2}, {"num_envs", 2}}},
            {"plot", false}};
  std::ofstream(dir + "/config.json") << c.dump(2);
  const std::string cfg = dir + "/config.json", run = "/mv-pt/seed_0";
  auto [a0, a1] = run_two_ranks(cfg + " --out " + dir + "/straight", dir + "/straight");
  INFO(mvrl_test::read_text(dir + "/straight_0.log") << mvrl_test::read_text(dir + "/straight_1.log"));
  REQUIRE(a0 == 0);
  REQUIRE(a1 == 0);
  const json summary = load_json_file(dir + "/straight" + run + "/summary.json");
  // Rollouts 0, 2, 4 on rank 0 and 1, 3 on rank 1; PPO's iterations step the run's 4 envs (2 per rank) x 32 steps.
  const auto rows = mvrl::read_scalars(dir + "/straight" + run + "/scalars.csv");
  double random = -1;
  for (const auto& r : rows)
    if (r.tag == "train/random_interactions") random = r.value;
  REQUIRE(random > 5 * 8);  // five episodes of Cartpole, each at least 8 steps
  const int64_t ppo = summary["interactions"].get<int64_t>() - static_cast<int64_t>(random);
  CHECK(ppo == summary["timing"]["policy_updates"].get<int64_t>() * 4 * 32);
  CHECK(ppo >= 4096 - static_cast<int64_t>(random));
  CHECK(std::filesystem::exists(dir + "/straight" + run + "/rank_1/checkpoints"));
  // The count is both ranks' sum: the noisy view's data (random rollouts only)
  // lies partly in each rank's shard, and the two shards add up to it.
  const std::string last = "/checkpoints/ckpt_" + std::to_string(summary["interactions"].get<int64_t>()) + ".pt";
  const int64_t on0 = checkpointed_view_transitions(dir + "/straight" + run + last, 1, 2),
                on1 = checkpointed_view_transitions(dir + "/straight" + run + "/rank_1" + last, 1, 2);
  CHECK(on0 > 0);
  CHECK(on1 > 0);
  CHECK(on0 + on1 == static_cast<int64_t>(random));
  CHECK(summary["timing"]["model_data_transitions"][1].get<int64_t>() == on0 + on1);
  // Stopped by a signal to rank 0 once rank 1 has checkpointed, then resumed: the same scalars.
  stop_and_resume(cfg, dir + "/resumed", dir + "/resumed" + run + "/rank_1/checkpoints/ckpt_*.pt");
  CHECK(mvrl_test::rows_without_wall_time(dir + "/resumed" + run + "/scalars.csv") ==
        mvrl_test::rows_without_wall_time(dir + "/straight" + run + "/scalars.csv"));
  CHECK(load_json_file(dir + "/resumed" + run + "/summary.json")["final_eval_return"] == summary["final_eval_return"]);
}

TEST_CASE("distributed: a 2-rank MV-PT run with DDPG+HER counts both ranks' steps and keeps one model",
          "[distributed][experiment][mv_pt]") {
  const std::string dir = mvrl_test::temp_dir("mvpt_ddpg_dp");
  json c = load_config_file(std::string(MVRL_SOURCE_DIR) + "/experiments/configs/parking_mvpt.json");
  c["seeds"] = {0};
  c["total_interactions"] = 600;
  c["checkpoint_every"] = 200;
  c["eval"] = {{"every", 600}, {"episodes", 2}, {"num_envs", 2}};
  c["plot"] = false;
  json& m = c["mv-pt-ddpg-her"];
  m["random_rollouts"] = 3;  // rank 0 gathers rollouts 0 and 2, rank 1 rollout 1
  m["target_rollouts"] = 3;
  m["pretrain_iterations"] = 2;
  m["model_iterations"] = 1;
  m["model_every"] = 100;
  m["model"]["hidden"] = {16};
  m["model"]["memory_hidden"] = 16;
  m["model"]["correspondence_updates"] = 2;
  m["model"]["learner"]["batch"] = 4;
  m["model"]["learner"]["length"] = 4;
  m["model"]["learner"]["prediction_minibatches"] = 2;
  m["model"]["learner"]["reconstruction_minibatches"] = 2;
  m["ddpg-her"]["hidden"] = {16, 16};
  m["ddpg-her"]["batch_size"] = 16;
  m["ddpg-her"]["steps_per_cycle"] = 10;
  std::ofstream(dir + "/config.json") << c.dump(2);
  const std::string run = "/mv-pt-ddpg-her/seed_0";
  auto [a0, a1] = run_two_ranks(dir + "/config.json --out " + dir + "/two", dir + "/two");
  INFO(mvrl_test::read_text(dir + "/two_0.log") << mvrl_test::read_text(dir + "/two_1.log"));
  REQUIRE(a0 == 0);
  REQUIRE(a1 == 0);
  const json summary = load_json_file(dir + "/two" + run + "/summary.json");
  double random = -1;
  for (const auto& r : mvrl::read_scalars(dir + "/two" + run + "/scalars.csv"))
    if (r.tag == "train/random_interactions") random = r.value;
  // Three Parking episodes of at most 100 steps over both ranks; then cycles of 10 steps x 1 env x 2 ranks.
  CHECK(random >= 3);
  CHECK(random <= 300);
  CHECK((summary["interactions"].get<int64_t>() - static_cast<int64_t>(random)) % 20 == 0);
  // The model's scaling is pooled over both ranks' rollouts: the same in both ranks' last checkpoints.
  const std::string last = "/checkpoints/ckpt_" + std::to_string(summary["interactions"].get<int64_t>()) + ".pt";
  REQUIRE(std::filesystem::exists(dir + "/two" + run + last));
  REQUIRE(std::filesystem::exists(dir + "/two" + run + "/rank_1" + last));
  CheckpointReader r0(dir + "/two" + run + last), r1(dir + "/two" + run + "/rank_1" + last);
  for (const char* t : {"mvm.mean.0", "mvm.std.0", "mvm.mean.1", "mvm.std.1"}) CHECK(torch::equal(r0.tensor(t), r1.tensor(t)));
  // The noisy view's model data is the random rollouts' alone, of both ranks: one transition per step.
  const json views = summary["timing"]["model_data_transitions"];
  INFO(views.dump());
  CHECK(views[1].get<double>() == random);
  // ... and each rank holds a part of it (rank 0 rollouts 0 and 2, rank 1 rollout 1), so a rank's own count would not do.
  const int64_t on0 = checkpointed_view_transitions(dir + "/two" + run + last, 1, 2),
                on1 = checkpointed_view_transitions(dir + "/two" + run + "/rank_1" + last, 1, 2);
  CHECK(on0 > 0);
  CHECK(on1 > 0);
  CHECK(on0 + on1 == static_cast<int64_t>(random));
}

TEST_CASE("distributed: a 2-rank Pong pair run is written up by rank 0 alone, and a stopped run resumes exactly",
          "[distributed][experiment][pong]") {
  const std::string dir = mvrl_test::temp_dir("pong_dp");
  json c = mvrl_test::tiny_pong_model_config(dir);
  c["iterations"] = 6;
  c["checkpoint_every"] = 2;
  c["eval"]["every"] = 3;
  c["eval"]["batch"] = 2;
  c["eval"]["pictures"] = 2;
  c["learner"]["batch"] = 2;  // one sequence per rank
  c["learner"]["prediction_minibatches"] = 1;
  c["learner"]["reconstruction_minibatches"] = 1;
  c["world_models"]["enabled"] = false;
  c["threads"] = 1;
  std::ofstream(dir + "/config.json") << c.dump(2);
  const std::string pair = "/original-mirror";
  auto [a0, a1] = run_two_ranks(dir + "/config.json --out " + dir + "/straight", dir + "/straight", "", "", "mvrl_pong_model");
  INFO(mvrl_test::read_text(dir + "/straight_0.log") << mvrl_test::read_text(dir + "/straight_1.log"));
  REQUIRE(a0 == 0);
  REQUIRE(a1 == 0);
  CHECK(load_json_file(dir + "/straight" + pair + "/summary.json")["iterations"] == 6);
  CHECK(std::filesystem::exists(dir + "/straight/summary.json"));
  // Rank 1 keeps its shard beside rank 0's directory, and writes no summary.
  CHECK(std::filesystem::exists(dir + "/straight.rank_1" + pair + "/checkpoints"));
  CHECK_FALSE(std::filesystem::exists(dir + "/straight.rank_1" + pair + "/summary.json"));
  const auto straight = mvrl_test::rows_without_wall_time(dir + "/straight" + pair + "/scalars.csv");
  CHECK(straight.size() > 20);
  stop_and_resume(dir + "/config.json", dir + "/resumed", dir + "/resumed.rank_1" + pair + "/checkpoints/ckpt_2.pt",
                  "mvrl_pong_model");
  CHECK(mvrl_test::rows_without_wall_time(dir + "/resumed" + pair + "/scalars.csv") == straight);
}

TEST_CASE("distributed: mvrl_model_based refuses WORLD_SIZE > 1 for the methods without data-parallel training, by name",
          "[distributed]") {
  const std::string dir = mvrl_test::temp_dir("no_dp");
  const int rc = shell("WORLD_SIZE=2 RANK=0 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(next_port()) + " " +
                       std::string(MVRL_BIN_DIR) + "/mvrl_model_based " + std::string(MVRL_SOURCE_DIR) +
                       "/experiments/configs/table1_quick.json --check > " + dir + "/log 2>&1");
  const std::string log = mvrl_test::read_text(dir + "/log");
  INFO(log);
  CHECK(rc == 2);
  CHECK(log.find("mvrl_model_based: WORLD_SIZE=2: \"pilco\" has no data-parallel training; only \"mv-mb\" has") !=
        std::string::npos);
}

TEST_CASE("distributed: a 2-rank MV-MB run counts both ranks' episodes, and rank 0 alone tests and writes it up",
          "[distributed][experiment]") {
  const std::string dir = mvrl_test::temp_dir("mvmb_dp");
  json c = load_config_file(std::string(MVRL_SOURCE_DIR) + "/experiments/configs/table1_quick.json");
  c["methods"] = {"mv-mb"};
  c["max_interactions"] = 120;
  c["eval"] = {{"every", 40}, {"episodes", 1}, {"views", {0}}};
  json& m = c["mv-mb"];
  m["random_rollouts"] = 3;  // rank 0 gathers rollouts 0 and 2, rank 1 rollout 1
  m["model"]["hidden"] = {16};
  m["model"]["memory_hidden"] = 16;
  m["model"]["learner"]["batch"] = 4;
  m["model"]["learner"]["length"] = 4;
  m["model"]["learner"]["prediction_minibatches"] = 2;
  m["model"]["learner"]["reconstruction_minibatches"] = 2;
  m["pretrain_iterations"] = 2;
  m["model_iterations"] = 1;
  m["planner"] = {{"type", "random_shooting"}, {"horizon", 5}, {"population", 20}};
  std::ofstream(dir + "/config.json") << c.dump(2);
  auto [a0, a1] = run_two_ranks(dir + "/config.json --out " + dir + "/two", dir + "/two", "", "", "mvrl_model_based");
  INFO(mvrl_test::read_text(dir + "/two_0.log") << mvrl_test::read_text(dir + "/two_1.log"));
  REQUIRE(a0 == 0);
  REQUIRE(a1 == 0);
  const std::string run = "/mv-mb/seed_0";
  const json summary = load_json_file(dir + "/two" + run + "/summary.json");
  CHECK(std::filesystem::exists(dir + "/two/summary.json"));
  CHECK_FALSE(std::filesystem::exists(dir + "/two.rank_1" + run + "/summary.json"));
  CHECK_FALSE(std::filesystem::exists(dir + "/two.rank_1/summary.json"));
  // Each rank logs its own training episodes; the run's count is the random
  // rollouts plus both ranks' episodes, and its rollouts both ranks' too.
  auto episode_steps = [](const std::string& scalars, int64_t& episodes) {
    double steps = 0;
    episodes = 0;
    for (const auto& r : mvrl::read_scalars(scalars))
      if (r.tag == "train/episode_length") {
        steps += r.value;
        ++episodes;
      }
    return static_cast<int64_t>(steps);
  };
  int64_t e0 = 0, e1 = 0;
  const int64_t s0 = episode_steps(dir + "/two" + run + "/scalars.csv", e0);
  const int64_t s1 = episode_steps(dir + "/two.rank_1" + run + "/scalars.csv", e1);
  CHECK(e0 > 0);
  CHECK(e1 == e0);  // one episode per rank per round
  const int64_t random = summary["interactions"].get<int64_t>() - s0 - s1;
  CHECK(random >= 3 * 8);   // three random Cartpole episodes, each at least 8 steps
  CHECK(random <= 3 * 40);  // capped at episode_steps
  CHECK(summary["rollouts"].get<int64_t>() == 3 + e0 + e1);
  // Round by round: after round k both ranks' counts stand at the random
  // rollouts plus both ranks' first k episodes (a rank's own count would
  // fall behind), and both ranks log the same steps.
  auto column = [](const std::string& scalars, const std::string& tag) {
    std::vector<int64_t> steps;
    std::vector<double> values;
    for (const auto& r : mvrl::read_scalars(scalars))
      if (r.tag == tag) {
        steps.push_back(r.step);
        values.push_back(r.value);
      }
    return std::make_pair(steps, values);
  };
  const auto [rounds0, unused0] = column(dir + "/two" + run + "/scalars.csv", "train/predicted_return");
  const auto [rounds1, unused1] = column(dir + "/two.rank_1" + run + "/scalars.csv", "train/predicted_return");
  const auto [ends0, lengths0] = column(dir + "/two" + run + "/scalars.csv", "train/episode_length");
  const auto [ends1, lengths1] = column(dir + "/two.rank_1" + run + "/scalars.csv", "train/episode_length");
  REQUIRE(rounds0.size() == static_cast<size_t>(e0));
  CHECK(rounds1 == rounds0);
  int64_t at = random;
  for (size_t k = 0; k < rounds0.size(); ++k) {
    at += static_cast<int64_t>(lengths0[k] + lengths1[k]);
    CHECK(rounds0[k] == at);
  }
  // Rank 0 alone tests: its scalars hold the evaluations, rank 1's none.
  auto count = [](const std::string& scalars, const std::string& tag) {
    int n = 0;
    for (const auto& r : mvrl::read_scalars(scalars)) n += r.tag == tag;
    return n;
  };
  CHECK(count(dir + "/two" + run + "/scalars.csv", "eval/return/mean") > 0);
  CHECK(count(dir + "/two.rank_1" + run + "/scalars.csv", "eval/return/mean") == 0);
}

TEST_CASE("distributed: the torch-optimiser gradient step on 2 ranks with half the batch equals one rank's on all of it",
          "[distributed]") {
  // Two optimisers over two parts of one network, as the multi-view learner steps its memory and views.
  auto make = [] {
    torch::manual_seed(4);
    return torch::nn::Sequential(torch::nn::Linear(3, 8), torch::nn::Tanh(), torch::nn::Linear(8, 2));
  };
  torch::manual_seed(5);
  const torch::Tensor x = torch::randn({16, 3}), y = torch::randn({16, 2});
  struct Net {
    torch::nn::Sequential net;
    std::unique_ptr<torch::optim::Adam> first, second;
    std::vector<torch::Tensor> p1, p2;
    explicit Net(torch::nn::Sequential n) : net(std::move(n)) {
      p1 = net[0]->parameters();
      p2 = net[2]->parameters();
      first = std::make_unique<torch::optim::Adam>(p1, torch::optim::AdamOptions(1e-2));
      second = std::make_unique<torch::optim::Adam>(p2, torch::optim::AdamOptions(1e-2));
    }
    std::vector<double> step(const torch::Tensor& in, const torch::Tensor& target, DataParallelGroup* g) {
      const torch::Tensor loss = (net->forward(in) - target).pow(2).mean();
      return gradient_step({OptimizerPart{first.get(), p1, GradientClip{0.0, 0.5}},
                            OptimizerPart{second.get(), p2, GradientClip{1.0, 0.0}}},
                           loss, g);
    }
  };
  Net whole(make()), r0(make()), r1(make());
  auto [g0, g1] = connect_pair();
  for (int i = 0; i < 3; ++i) {
    const auto expected = whole.step(x, y, nullptr);
    auto other = std::async(std::launch::async, [&, g = g1.get()] { return r1.step(x.slice(0, 8), y.slice(0, 8), g); });
    const auto got = r0.step(x.slice(0, 0, 8), y.slice(0, 0, 8), g0.get());
    const auto got1 = other.get();
    for (size_t k = 0; k < 2; ++k) {
      CHECK(got[k] == Approx(expected[k]).epsilon(1e-5));
      CHECK(got1[k] == got[k]);
    }
  }
  const auto pw = whole.net->parameters(), p0 = r0.net->parameters(), p1 = r1.net->parameters();
  for (size_t i = 0; i < pw.size(); ++i) {
    REQUIRE(torch::equal(p0[i], p1[i]));
    CHECK(torch::allclose(p0[i], pw[i], 1e-5, 1e-6));
  }
  // A non-finite loss on one rank stops both, at the same step.
  auto other = std::async(std::launch::async, [&, g = g1.get()] {
    try {
      r1.step(x.slice(0, 8) * std::numeric_limits<float>::quiet_NaN(), y.slice(0, 8), g);
      return std::string("stepped");
    } catch (const NonFiniteLoss& e) {
      return std::string(e.what());
    }
  });
  MVRL_REQUIRE_THROWS_CONTAINING(r0.step(x.slice(0, 0, 8), y.slice(0, 0, 8), g0.get()), "non-finite loss on 1 data-parallel rank");
  CHECK(other.get().find("non-finite loss on 1 data-parallel rank") != std::string::npos);
}

TEST_CASE("distributed: multi-view learners on 2 ranks start from rank 0's model and stay identical", "[distributed]") {
  auto model = [](uint64_t seed) {
    torch::manual_seed(seed);
    std::vector<ViewSpec> views = {ViewSpec::vector_view(2, {16}), ViewSpec::vector_view(3, {16})};
    return MultiViewModel(MultiViewModelOptions(views, 1, /*discrete=*/false).latent_dim(2).memory_hidden(16));
  };
  MultiViewLearner l0(model(1), MultiViewLearnerOptions{}), l1(model(2), MultiViewLearnerOptions{});
  auto [g0, g1] = connect_pair();
  auto shard = [](uint64_t seed) {
    torch::manual_seed(seed);
    return MultiViewBatch{{torch::randn({4, 5, 2}), torch::randn({4, 5, 3})},
                          {torch::randn({4, 4, 1}), torch::randn({4, 4, 1})}};
  };
  const MultiViewBatch b0 = shard(7), b1 = shard(8);  // each rank's own shard
  auto other = std::async(std::launch::async, [&, g = g1] {
    l1.set_data_parallel(g);
    l1.prediction_update(b1);
    return l1.reconstruction_update(b1);
  });
  l0.set_data_parallel(g0);
  const auto before = model(1)->parameters();
  l0.prediction_update(b0);
  l0.reconstruction_update(b0);
  other.get();
  const auto p0 = l0.model()->parameters(), p1 = l1.model()->parameters();
  double moved = 0;
  for (size_t i = 0; i < p0.size(); ++i) {
    REQUIRE(torch::equal(p0[i], p1[i]));
    moved = std::max(moved, (p0[i] - before[i]).abs().max().item<double>());
  }
  CHECK(moved > 1e-4);
}

TEST_CASE("distributed: MV-PT's model on 2 ranks pools the scaling over both ranks' data and stays one model",
          "[distributed][mv_pt]") {
  const std::vector<Space> views{Space::box({2}, -10.0f, 10.0f), Space::box({3}, -10.0f, 10.0f)};
  const Space actions = Space::discrete(2);
  LatentModelOptions o;
  o.latent_dim = 2;
  o.memory_hidden = 8;
  o.hidden = {8};
  o.correspondence_updates = 2;
  o.learner.batch = 4;
  o.learner.length = 3;
  auto episodes = [&](uint64_t seed, double offset, bool both_views) {
    torch::manual_seed(seed);
    EpisodeBuffer b({2, 3}, /*discrete=*/true, 1);
    for (int e = 0; e < 3; ++e)
      b.add({{torch::randn({9, 2}) + offset, both_views ? torch::randn({9, 3}) * 2 - offset : torch::Tensor()},
             torch::randint(0, 2, {8}, torch::kInt64)});
    b.add({{torch::Tensor(), torch::randn({9, 3})}, torch::randint(0, 2, {8}, torch::kInt64)});  // view 1 alone
    return b;
  };
  const EpisodeBuffer d0 = episodes(3, 1.0, true), d1 = episodes(4, -2.0, true);
  torch::manual_seed(1);
  LatentModel m0(o, views, actions);
  const auto before = m0.model()->parameters();
  std::vector<torch::Tensor> initial;
  for (const auto& p : before) initial.push_back(p.detach().clone());
  torch::manual_seed(2);
  LatentModel m1(o, views, actions);
  auto [g0, g1] = connect_pair();
  auto train = [](LatentModel& m, const EpisodeBuffer& d, std::shared_ptr<DataParallelGroup> g) {
    m.set_data_parallel(std::move(g));
    m.set_scaling(d);
    (void)m.fit(d, 2);
    return m.correspond(d, 3).updates;
  };
  auto other = std::async(std::launch::async, [&, g = g1] { return train(m1, d1, g); });
  CHECK(train(m0, d0, g0) == 3);
  CHECK(other.get() == 3);
  // The scaling is the pooled frames' mean and std, the same on both ranks.
  for (int64_t v = 0; v < 2; ++v) {
    std::vector<torch::Tensor> all;
    for (const auto* d : {&d0, &d1})
      for (const auto& e : d->episodes())
        if (e.frames[static_cast<size_t>(v)].defined()) all.push_back(e.frames[static_cast<size_t>(v)]);
    const torch::Tensor x = torch::cat(all);
    const torch::Tensor expected = (x - x.mean(0)) / ((x - x.mean(0)).pow(2).mean(0).sqrt() * o.decoder_std);
    CHECK(torch::allclose(m0.scale(v, x), expected, 1e-4, 1e-4));
    CHECK(torch::equal(m0.scale(v, x), m1.scale(v, x)));
  }
  // One model: identical parameters on both ranks, moved from rank 0's start.
  const auto p0 = m0.model()->parameters(), p1 = m1.model()->parameters();
  REQUIRE(p0.size() == p1.size());
  double moved = 0;
  for (size_t i = 0; i < p0.size(); ++i) {
    CHECK(torch::equal(p0[i], p1[i]));
    moved += (p0[i] - initial[i]).abs().sum().item<double>();
  }
  CHECK(moved > 0);
  // A minibatch that does not split over the ranks is refused by name.
  LatentModelOptions odd = o;
  odd.learner.batch = 3;
  LatentModel m3(odd, views, actions);
  MVRL_REQUIRE_THROWS_CONTAINING(m3.set_data_parallel(g0), "model.learner.batch: 3 does not split over WORLD_SIZE=2");
}

TEST_CASE("distributed: DDPG+HER on 2 ranks keeps identical networks and normalisers and counts both ranks' steps",
          "[distributed][ddpg_her]") {
  json j = {{"name", "parking"}, {"views", {{{"name", "original"}, {"type", "identity"}}}}};
  ConfigReader reader(j, "env");
  const EnvConfig env = read_env_config(reader);
  DdpgHerConfig c;
  c.hidden = {32, 32};
  c.batch_size = 32;
  c.batches = 4;
  c.steps_per_cycle = 20;
  auto agent = [&](uint64_t init) {
    torch::manual_seed(init);  // different initial networks: rank 0's must win
    auto vec = make_training_vec_env(env, ViewSchedule::fixed(0), 2);
    const std::shared_ptr<const Env> proto = make_goal_env(env, "DDPG+HER");
    auto adapter = ObservationAdapter::single(observation_part_spaces(vec->view_spaces(), as_goal_env(*proto)->goal_dim()), 0);
    return std::make_unique<DdpgHerAgent>(c, adapter, proto, std::move(vec), 10000, "train/", 3);
  };
  auto a0 = agent(1), a1 = agent(2);
  auto [g0, g1] = connect_pair();
  const std::string dir = mvrl_test::temp_dir("ddpg_dp");
  ScalarWriter log0(dir + "/r0.csv"), log1(dir + "/r1.csv");
  auto train = [](DdpgHerAgent& a, ScalarWriter& log) {
    int64_t steps = 0;
    for (int i = 0; i < 6; ++i) steps += a.iterate(log, steps);
    return steps;
  };
  auto other = std::async(std::launch::async, [&, g = g1] {
    a1->set_data_parallel(g, 3);
    return train(*a1, log1);
  });
  a0->set_data_parallel(g0, 3);
  const int64_t steps0 = train(*a0, log0);
  CHECK(other.get() == steps0);
  CHECK(steps0 == 6 * 20 * 2 * 2);  // cycles x steps x envs x ranks
  CHECK(a0->interactions() == steps0);
  CHECK(a0->updates() > 0);  // once every rank holds a finished episode
  CHECK(a1->updates() == a0->updates());
  // The same actor and normalisers on both ranks: the same actions for the same inputs.
  torch::manual_seed(11);
  const int64_t goal_dim = as_goal_env(*make_goal_env(env, "DDPG+HER"))->goal_dim();
  const int64_t obs_dim =
      observation_part_spaces(make_training_vec_env(env, ViewSchedule::fixed(0), 1)->view_spaces(), goal_dim)[0].flat_size();
  const torch::Tensor obs = torch::randn({16, obs_dim}), goal = torch::randn({16, goal_dim});
  const torch::Tensor u0 = a0->actions(obs, goal, /*explore=*/false), u1 = a1->actions(obs, goal, false);
  CHECK(torch::equal(u0, u1));
  // Against an agent built with rank 0's seed and never trained: training moved it.
  auto untrained = agent(1);
  CHECK_FALSE(torch::equal(untrained->actions(obs, goal, false), u0));
}

TEST_CASE("distributed: a rank with a run directory of its own refuses an earlier run's shard without --overwrite",
          "[distributed][experiment]") {
  const std::string dir = mvrl_test::temp_dir("ddppo_shard");
  const std::string cfg = ddppo_config(dir, 1024), shard = dir + "/one/mv-mf/seed_0/rank_1";
  // Rank 1 writes under a directory of its own, as on another machine.
  auto [a0, a1] = run_two_ranks(cfg + " --out " + dir + "/zero", dir + "/a", "", cfg + " --out " + dir + "/one");
  REQUIRE(a0 == 0);
  REQUIRE(a1 == 0);
  REQUIRE(std::filesystem::exists(shard + "/checkpoints"));
  auto [b0, b1] = run_two_ranks(cfg + " --out " + dir + "/zero --overwrite", dir + "/b", "", cfg + " --out " + dir + "/one");
  const std::string log1 = mvrl_test::read_text(dir + "/b_1.log");
  INFO("rank 1:\n" << log1 << "\nrank 0:\n" << mvrl_test::read_text(dir + "/b_0.log"));
  CHECK(b1 == 2);
  CHECK(log1.find("holds an earlier run's shard; pass --overwrite") != std::string::npos);
  CHECK(b0 == 1);  // its peer went away
  auto [c0, c1] = run_two_ranks(cfg + " --out " + dir + "/zero --overwrite", dir + "/c", "",
                                cfg + " --out " + dir + "/one --overwrite");
  CHECK(c0 == 0);
  CHECK(c1 == 0);
}
