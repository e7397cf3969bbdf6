#include <cmath>
#include <set>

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
