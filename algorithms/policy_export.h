// A trained policy as a TorchScript module (mvrl_export), for
// torch.jit.load in Python and torch::jit::load in C++, without mvrl:
//
//   action = module.forward(views, present)
//     views:   List[Tensor], every view of the run in order, views[j] float [B, *shape_j]
//              (zeros for a view the policy does not observe)
//     present: Tensor [B, V], 1 where a view is observed (MV-MF's indicator reads it)
//     action:  int64 [B] (Discrete) or float [B, A] (Box): act(obs, deterministic = true)
//
// A policy with memory (recurrent PPO's LSTM, MV-PT's filtering posterior,
// which reads the model's memory) carries it between calls instead
// (attribute `stateful` true):
//
//   state = module.initial_state(B)                  # List[Tensor], zeros
//   action, state = module.forward(views, present, state)
//
// and a row's state is set to zeros where an episode starts.
// A Policy writes its computation with PolicyScript's helpers
// (Policy::to_script); the module holds the weights as buffers.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <torch/script.h>

#include "algorithms/obs_adapter.h"
#include "algorithms/policy.h"
#include "models/mlp.h"
#include "models/normalizer.h"

namespace mvrl {

class PolicyScript {
 public:
  PolicyScript(std::vector<Space> view_spaces, Space action_space);

  const std::vector<Space>& view_spaces() const { return view_spaces_; }
  const Space& action_space() const { return action_space_; }
  // A copy of `t` as a buffer of the module: returns "self.<name>".
  std::string tensor(const std::string& name, const torch::Tensor& t);
  // A statement `<local> = <expression>` of forward; returns the local's name.
  std::string let(const std::string& stem, const std::string& expression);
  // The layers of `mlp` applied to `x` (its weights become buffers <name>_<i>_w/_b).
  std::string mlp(const std::string& name, MlpImpl& mlp, const std::string& x);
  std::string linear(const std::string& name, torch::nn::LinearImpl& layer, const std::string& x);
  // forward returns `expression`; then the on_action hooks run.
  void returns(const std::string& expression);
  // Runs `hook` with the action's local once the policy has written it (a
  // representation whose memory steps on the action: MV-PT's filtering).
  void on_action(std::function<void(PolicyScript&, const std::string& action)> hook);

  // A state slot of `width` floats per row carried between calls (zeros at
  // an episode's start): returns its index; state_in gives this call's
  // value, set_state_out the next call's.
  int add_state(int64_t width);
  std::string state_in(int slot) const;
  void set_state_out(int slot, const std::string& expression);
  // One LSTM step as torch's LSTM cell computes it (gates i, f, g, o):
  // returns the locals (h', c').
  std::pair<std::string, std::string> lstm_cell(const std::string& name, const torch::Tensor& w_ih,
                                                const torch::Tensor& w_hh, const torch::Tensor& b_ih,
                                                const torch::Tensor& b_hh, const std::string& x,
                                                const std::string& h, const std::string& c);
  // What `adapter` makes of the views (ObservationAdapter::encode), each view
  // j given as the expression views[j] (flat float [n, d_j]). Custom
  // adapters (a learned representation) are not scriptable here.
  std::string adapted(const ObservationAdapter& adapter, const std::vector<std::string>& views);
  // ObsNormalizerImpl::normalize of `x` (buffers <name>_mean, <name>_scale).
  std::string normalized(const std::string& name, const ObsNormalizerImpl& norm, const std::string& x);

  // For a policy on a learned representation (MV-PT's agent reads the
  // latent): the method that owns it writes the representation here, and
  // the policy reads it as its input. The policy passes the views it feeds
  // the representation, one flat float expression [n, d_j] per view (PPO:
  // each whole view; DDPG+HER: each view's observation part, goals cut off).
  std::function<std::string(PolicyScript&, const std::vector<std::string>& views)> representation;

  // The module, its forward defined; metadata attributes: view_names, action_kind.
  torch::jit::Module module(const std::vector<std::string>& view_names) const;
  // The methods' source (forward, and initial_state when stateful), for the
  // error message of a script that does not compile.
  std::string source() const;
  bool stateful() const { return !state_widths_.empty(); }

 private:
  std::vector<Space> view_spaces_;
  Space action_space_;
  std::vector<std::pair<std::string, torch::Tensor>> buffers_;
  std::vector<std::string> lines_;
  std::string result_;
  std::vector<std::function<void(PolicyScript&, const std::string&)>> on_action_;
  std::vector<int64_t> state_widths_;
  std::vector<std::string> state_out_;
  int locals_ = 0;
};

// A TorchScript float literal.
std::string script_number(double x);

// Runs `policy`'s to_script and saves the module to `file`.
void export_policy(Policy& policy, const std::vector<Space>& view_spaces, const Space& action_space,
                   const std::vector<std::string>& view_names, const std::string& file);

}  // namespace mvrl
