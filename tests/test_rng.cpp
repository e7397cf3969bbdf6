#include <cmath>
#include <set>
#include <utility>
#include <vector>

#include "core/rng.h"
#include "test_helpers.h"

TEST_CASE("rng: same seed same numbers, streams differ", "[rng]") {
  mvrl::Rng a(5), b(5), c(mvrl::derive_seed(5, 1));
  for (int i = 0; i < 100; ++i) {
    const double x = a.uniform();
    REQUIRE(x == b.uniform());
    REQUIRE(x >= 0.0);
    REQUIRE(x < 1.0);
  }
  std::set<uint64_t> seeds;
  for (uint64_t s = 0; s < 100; ++s) seeds.insert(mvrl::derive_seed(7, s));
  REQUIRE(seeds.size() == 100);
  REQUIRE(mvrl::derive_seed(7, 3) != mvrl::derive_seed(8, 3));
}

TEST_CASE("rng: normal has mean 0 and std 1, state round trips", "[rng]") {
  mvrl::Rng r(1);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    s += x;
    s2 += x * x;
  }
  REQUIRE(std::abs(s / n) < 0.01);
  REQUIRE(std::sqrt(s2 / n) == Approx(1.0).epsilon(0.01));
  r.normal();  // leave a spare value pending
  const std::string st = r.state();
  mvrl::Rng q(99);
  q.set_state(st);
  for (int i = 0; i < 10; ++i) REQUIRE(q.normal() == r.normal());
  for (int i = 0; i < 1000; ++i) {
    const auto k = r.integer(3);
    REQUIRE(k >= 0);
    REQUIRE(k < 3);
  }
}

TEST_CASE("rng: named streams keep the numbers every earlier run was seeded with", "[rng]") {
  using mvrl::RngStream;
  // Changing one of these changes every result that used the stream: a
  // documented run would no longer reproduce.
  const std::vector<std::pair<RngStream, uint64_t>> numbers{
      {RngStream::kBaseEnv, 0},           {RngStream::kViewNoise, 1},        {RngStream::kViewSchedule, 1000003},
      {RngStream::kRandomPolicyEnvs, 17}, {RngStream::kTrainEnvs, 31},       {RngStream::kRandomRollouts, 41},
      {RngStream::kMpcEnv, 43},           {RngStream::kEpisodeResets, 1000}, {RngStream::kEvalEnvs, 7777},
      {RngStream::kRobustnessEval, 9999}, {RngStream::kPongPairData, 100},   {RngStream::kPongValidation, 200},
      {RngStream::kPongBenchmark, 300},   {RngStream::kWorldModelsTorch, 400}, {RngStream::kWorldModelsData, 401},
      {RngStream::kPongCenterInputs, 500}, {RngStream::kPongCollectPolicy, 777}, {RngStream::kEnvToolActions, 424242}};
  for (const auto& [stream, n] : numbers) {
    CAPTURE(n);
    REQUIRE(mvrl::derive_seed(9, stream) == mvrl::derive_seed(9, n));
    REQUIRE(mvrl::derive_seed(9, stream, 3) == mvrl::derive_seed(9, n + 3));
  }
  // The indexed run-seed streams stay apart for the indices they take: up
  // to 10 agents, and the eval streams of up to 100 views.
  REQUIRE(static_cast<uint64_t>(RngStream::kTrainEnvs) + 10 <= static_cast<uint64_t>(RngStream::kRandomRollouts));
  REQUIRE(static_cast<uint64_t>(RngStream::kEvalEnvs) + 100 <= static_cast<uint64_t>(RngStream::kRobustnessEval));
}
