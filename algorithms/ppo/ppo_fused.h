// PPO's two hot loops for small MLP actor-critics on the CPU, written out by
// hand: rollout inference (act) and the minibatch loss gradient.
//
// Why: at CleanRL's sizes (batch 128, two 64-64 tanh MLPs) one autograd
// minibatch step is ~250 tiny tensor ops and costs ~0.7-1 ms in dispatch and
// graph bookkeeping, for ~7 MFLOP of arithmetic. Here the same step is ~25
// out-variant ops (matrix products into preallocated buffers, written
// straight into the optimiser's flat gradient) plus plain loops over the
// [B, actions] head, with no graph.
//
// The maths is PpoAgent::minibatch_loss's (clipped surrogate, optionally
// clipped value loss, entropy bonus, per-minibatch advantage
// normalisation); tests/test_ppo_fused.cpp checks loss and every gradient
// against autograd, and act() against the module's forward. act() runs
// the rollout's few-row forward pass in plain loops (~4 us for 4 Cartpole
// envs, against ~30 us of tensor ops). Supports what the fast path needs to: separate actor and critic
// trunks, tanh or relu, a categorical head or a Gaussian head with a
// state-independent log-std; anything else (recurrent, shared trunk,
// state-dependent std, CUDA) uses autograd.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "algorithms/ppo/ppo_config.h"
#include "models/actor_critic.h"

namespace mvrl {

class FusedPpo {
 public:
  // Whether the fused path implements `config` (fused_ppo_unsupported,
  // ppo_config.h) and the built `model` (its options, device and dtype).
  static bool supports(const ActorCriticImpl& model, const PpoConfig& config);

  FusedPpo(ActorCriticImpl& model, const PpoConfig& config);

  // One minibatch of B rows: obs [B, D]; actions int64 [B] or float [B, A];
  // old log-probs, old values, advantages (raw: normalised here when the
  // config says so) and returns, each [B]. Overwrites every parameter's
  // .grad() with d loss / d parameter, adds the minibatch's statistics to
  // `acc` (policy_loss, value_loss, entropy, approx_kl, clip_fraction) and
  // returns the total loss. `norm`: the advantage normalisation to use
  // instead of this minibatch's own (data-parallel shards).
  double loss_and_grad(const torch::Tensor& obs, const torch::Tensor& actions, const torch::Tensor& old_log_probs,
                       const torch::Tensor& old_values, const torch::Tensor& advantages,
                       const torch::Tensor& returns, std::map<std::string, double>& acc,
                       const AdvantageNorm* norm = nullptr);

  // Rollout inference for obs [N, D]: samples an action per row (int64 [N],
  // or float [N, A]; the mode when `deterministic`), with its log-prob and
  // the value, each [N]. Random numbers come from `generator` (the agent's own;
  // default: torch's default generator). Call
  // prepare_act() after every parameter update.
  struct Act {
    torch::Tensor action, log_prob, value;
  };
  void prepare_act();
  // `generator`: where the sampling noise comes from (default: torch's default generator).
  Act act(const torch::Tensor& obs, bool deterministic = false, c10::optional<at::Generator> generator = c10::nullopt);
  // The same written through pointers to N rows: `action` is int64 [N] for
  // a Discrete head, float [N, A] for a Gaussian one. The rollout writes
  // straight into its [T, N] buffers with this: no tensor per step.
  void act_into(const torch::Tensor& obs, bool deterministic, void* action, float* log_prob, float* value,
                c10::optional<at::Generator> generator = c10::nullopt);

 private:
  struct Layer {
    torch::Tensor weight, bias;  // [out, in], [out]
  };
  struct Net {
    std::vector<Layer> layers;              // hidden layers then the output layer
    std::vector<torch::Tensor> activations;  // per hidden layer, [B, width]
    std::vector<torch::Tensor> d_hidden;     // their gradients
    torch::Tensor output, d_output;
    std::vector<std::vector<float>> weight_t;  // [in][out] copies for act()
    std::vector<std::vector<float>> rows;      // act()'s per-layer scratch, [N, width]
    std::vector<float> thin;                   // the update's transposes and sums of thin layers
  };
  void forward(Net& net, const torch::Tensor& obs);
  void backward(Net& net, const torch::Tensor& obs);  // from net.d_output
  void allocate(Net& net, int64_t batch);
  // Rows [N, in] through a net with the transposed weights of prepare_act().
  void forward_rows(Net& net, const float* x, int64_t rows, float* out);
  std::vector<float> heads_;  // act()'s actor outputs, [N, A]
  torch::Tensor noise_;       // act()'s random numbers, refilled in place

  PpoConfig config_;
  bool discrete_;
  bool relu_;
  int64_t action_dim_;
  torch::Tensor log_std_;  // Gaussian head only
  double min_log_std_ = 0, max_log_std_ = 0;
  Net actor_, critic_;
  int64_t batch_ = -1;
};

}  // namespace mvrl
