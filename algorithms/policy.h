// What every agent exposes to collectors and evaluation: actions for a
// batch of multi-view observations.
#pragma once

#include <stdexcept>

#include <torch/torch.h>

#include "envs/vec_env.h"

namespace mvrl {

class PolicyScript;  // algorithms/policy_export.h

class Policy {
 public:
  virtual ~Policy() = default;
  // Actions shaped as VecEnv::step takes them.
  virtual torch::Tensor act(const VecObs& obs, bool deterministic) = 0;
  // starts: bool [N], true for envs whose episode begins with `obs` (recurrent
  // policies clear their memory there). Called before act() on those steps.
  virtual void episode_start(const torch::Tensor& starts) { (void)starts; }
  // Writes act(obs, deterministic = true) as TorchScript (mvrl_export);
  // policies that cannot be written yet say so.
  virtual void to_script(PolicyScript& script) {
    (void)script;
    throw std::invalid_argument("this method's policy cannot be exported to TorchScript yet");
  }
};

// Uniform over the action space, drawn from torch's generator (so the run
// seed fixes it).
class RandomPolicy : public Policy {
 public:
  explicit RandomPolicy(Space action_space) : space_(std::move(action_space)) {}
  torch::Tensor act(const VecObs& obs, bool deterministic) override;

 private:
  Space space_;
};

}  // namespace mvrl
