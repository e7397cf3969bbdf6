#include "envs/pendulum.h"
#include "test_helpers.h"

using namespace mvrl;

TEST_CASE("pendulum: steps match Gym's Pendulum-v1 equations", "[pendulum]") {
  Pendulum env;
  env.reset(0);
  env.set_state({1.0, 0.5});
  auto r = env.step(Vec{1.5f});
  REQUIRE(r.reward == Approx(-1.02725));
  REQUIRE(env.state()[0] == Approx(1.0678051619302962));
  REQUIRE(env.state()[1] == Approx(1.3561032386059226));
  REQUIRE(r.obs[0] == Approx(std::cos(1.0678051619302962)));
  // Torque is clipped to [-2, 2]; the speed to [-8, 8].
  env.set_state({3.0, 7.9});
  r = env.step(Vec{-3.0f});
  REQUIRE(r.reward == Approx(-15.245));
  REQUIRE(env.state()[1] == Approx(7.705840006044901));
  REQUIRE_FALSE(r.terminated);
  MVRL_REQUIRE_THROWS_CONTAINING(env.step(Vec{NAN}), "not finite");
  MVRL_REQUIRE_THROWS_CONTAINING(env.step(Vec{1.0f, 2.0f}), "expected 1 values");
}

TEST_CASE("pendulum: truncates at 200 steps, never terminates", "[pendulum]") {
  Pendulum env;
  env.reset(1);
  int t = 0;
  StepResult r;
  do {
    r = env.step(Vec{0.0f});
    ++t;
    REQUIRE_FALSE(r.terminated);
  } while (!r.truncated);
  REQUIRE(t == 200);
}
