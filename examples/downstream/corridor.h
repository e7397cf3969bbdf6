// A user's own env and view, as a project outside mvrl writes them: one
// class each, registered with one line (examples/downstream/corridor_ppo.cpp,
// and mvrl's own tests/test_extension.cpp).
#pragma once

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "envs/env.h"
#include "envs/view.h"

namespace corridor {

using namespace mvrl;

// Positions -3..3, start at 0; step left (0) or right (1). Reaching +3 pays
// 1 and ends the episode; every other step costs 0.1.
class Corridor : public Env {
 public:
  Corridor() {
    spec_.id = "corridor-v0";
    spec_.observation_space = Space::box({1}, -3.0f, 3.0f);
    spec_.action_space = Space::discrete(2);
    spec_.max_episode_steps = 20;
    spec_.reward_threshold = 0.5;
  }
  const EnvSpec& spec() const override { return spec_; }
  std::vector<double> state() const override { return {static_cast<double>(x_)}; }

 protected:
  Vec do_reset() override {
    x_ = 0;
    return {0.0f};
  }
  StepResult do_step(const Vec& action) override {
    x_ = std::max(-3, std::min(3, x_ + (action[0] > 0.5f ? 1 : -1)));
    StepResult r;
    r.obs = {static_cast<float>(x_)};
    r.terminated = x_ == 3;
    r.reward = r.terminated ? 1.0 : -0.1;
    return r;
  }
  // What checkpoints need to continue an episode exactly.
  nlohmann::json save_dynamics() const override { return {{"x", x_}}; }
  void load_dynamics(const nlohmann::json& s) override { x_ = s.at("x").get<int>(); }

 private:
  EnvSpec spec_;
  int x_ = 0;
};

// The corridor seen in a mirror: the agent of this view must learn that left is right.
class MirrorView : public View {
 public:
  std::string type() const override { return "mirror_1d"; }
  Space bind(const Space& in, const EnvSpec&) override { return in; }
  Vec observe(const Vec& x, Rng&) override { return {-x[0]}; }
  std::unique_ptr<View> clone() const override { return std::make_unique<MirrorView>(*this); }
};

}  // namespace corridor
