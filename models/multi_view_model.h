// The multi-view model (paper section 3.2): one view model per view (conv VAE
// for images, MLP VAE for vectors, in any mix) around one shared latent
// memory. Any single view infers s; the memory predicts s forward given
// actions; any view's decoder renders s. Plain methods, no training logic:
// the losses live in algorithms/multi_view_model/.
#pragma once

#include <memory>
#include <vector>

#include <torch/torch.h>

#include "models/latent_memory.h"
#include "models/mlp.h"
#include "models/view_model.h"

namespace mvrl {

// What one view looks like: a 64x64 image (ConvVAE) or a vector (MlpVAE).
struct ViewSpec {
  bool image = true;
  int64_t channels = 1;                   // image views
  int64_t dim = 0;                        // vector views
  std::vector<int64_t> hidden{64, 64};    // vector views: encoder widths

  static ViewSpec image_view(int64_t channels = 1) { return {true, channels, 0, {}}; }
  static ViewSpec vector_view(int64_t dim, std::vector<int64_t> hidden = {64, 64}) {
    return {false, 1, dim, std::move(hidden)};
  }
};

struct MultiViewModelOptions {
  MultiViewModelOptions(std::vector<ViewSpec> views, int64_t action_dim, bool discrete)
      : views_(std::move(views)), action_dim_(action_dim), discrete_(discrete) {}
  TORCH_ARG(std::vector<ViewSpec>, views);
  TORCH_ARG(int64_t, action_dim);
  TORCH_ARG(bool, discrete);
  TORCH_ARG(int64_t, latent_dim) = 32;     // K
  TORCH_ARG(int64_t, memory_hidden) = 32;  // LSTM units
  TORCH_ARG(bool, memory_residual) = false; // LatentMemoryOptions::residual
  TORCH_ARG(bool, fused_memory) = true;     // LatentMemoryOptions::fused_training
  // The paper's q(s_t | H_t): each view's q(s_t | o_t) corrected by the
  // memory's hidden state (one filter shared by every view, so the latent
  // stays common). Off: q(s_t | o_t) alone.
  TORCH_ARG(bool, filtering_posterior) = false;
  TORCH_ARG(std::vector<int64_t>, filter_hidden) = std::vector<int64_t>{64};
};

class MultiViewModelImpl : public torch::nn::Cloneable<MultiViewModelImpl> {
 public:
  explicit MultiViewModelImpl(MultiViewModelOptions options);
  void reset() override;

  int64_t num_views() const { return static_cast<int64_t>(views->size()); }
  int64_t latent_dim() const { return options.latent_dim(); }
  // The view model of `view`, and the same as a module (for parameters and cloning).
  ViewModel& view_model(int64_t view) const;
  std::shared_ptr<torch::nn::Module> view_module(int64_t view) const;

  // q(s | o) from one view's observations [B, ...].
  DiagGaussian encode(int64_t view, const torch::Tensor& obs) const;
  // Decoder output (logits for image views, means for vector views), [B, ...].
  torch::Tensor decode(int64_t view, const torch::Tensor& z) const;
  // The expected observation of `view` given z, [B, ...].
  torch::Tensor reconstruct(int64_t view, const torch::Tensor& z) const;
  // Cross-view transfer: infer s from `from`'s observations (posterior mean),
  // render it in view `to`.
  torch::Tensor transfer(int64_t from, int64_t to, const torch::Tensor& obs) const;
  // Rolls the latent forward open-loop from z0 [B, K] under actions [B, T]
  // (discrete) or [B, T, A], feeding each predicted mean back in: [B, T, K]
  // predicted means of s_1..s_T. `state` (zeros if undefined) is advanced.
  torch::Tensor predict(const torch::Tensor& z0, const torch::Tensor& actions, MemoryState& state) const;
  // The posterior given the history as well: q(s_t | o_t) [B, K] and the
  // memory's hidden state h_t [B, H] (after s_{t-1}, a_{t-1}; zeros at the
  // first step) -> q(s_t | o_t, h_t). The filter's output layer starts at
  // zero, so an untrained filter returns q(s_t | o_t). Without
  // filtering_posterior: q_obs unchanged.
  DiagGaussian posterior(const DiagGaussian& q_obs, const torch::Tensor& h) const;
  bool filtering() const { return options.filtering_posterior(); }

  MultiViewModelOptions options;
  torch::nn::ModuleList views{nullptr};
  LatentMemory memory{nullptr};
  Mlp filter{nullptr};  // [mean, log_std, h] -> corrections of mean and log_std (filtering_posterior)

 private:
  void check_view(int64_t view, const char* what) const;
};
TORCH_MODULE(MultiViewModel);

}  // namespace mvrl
