// The World Models memory (Ha & Schmidhuber 2018), the baseline of paper
// figure 4c: an LSTM over concat(z_t, one-hot a_t) whose output gives, for
// every latent dimension independently, a mixture of M Gaussians over
// z_{t+1}. Spec (shared/specs/multi_view_model.md): 256 units, 5 components.
// The reward and done heads of World Models are left out: figure 4c only
// needs the latent model.
#pragma once

#include <torch/torch.h>

namespace mvrl {

struct MdnRnnOptions {
  MdnRnnOptions(int64_t latent_dim, int64_t num_actions) : latent_dim_(latent_dim), num_actions_(num_actions) {}
  TORCH_ARG(int64_t, latent_dim);
  TORCH_ARG(int64_t, num_actions);  // discrete actions, one-hot encoded
  TORCH_ARG(int64_t, hidden) = 256;
  TORCH_ARG(int64_t, mixtures) = 5;
};

// Per time step and latent dimension: log mixture weights, means, log-stds,
// each [B, T, K, M].
struct MixtureOutput {
  torch::Tensor log_weights, means, log_stds;
};

class MdnRnnImpl : public torch::nn::Cloneable<MdnRnnImpl> {
 public:
  explicit MdnRnnImpl(MdnRnnOptions options);
  void reset() override;

  // z [B, T, K], actions int64 [B, T] -> the mixtures over z_1..z_T.
  MixtureOutput forward(const torch::Tensor& z, const torch::Tensor& actions);
  // -log p(target | mixture), summed over K, averaged over B and T.
  static torch::Tensor nll(const MixtureOutput& out, const torch::Tensor& target);

  MdnRnnOptions options;
  torch::nn::LSTM lstm{nullptr};
  torch::nn::Linear head{nullptr};
};
TORCH_MODULE(MdnRnn);

}  // namespace mvrl
