// The per-view VAE for 64x64 images, layer for layer the World Models VAE
// (spec: shared/specs/multi_view_model.md): four stride-2 k4 convolutions
// 32/64/128/256 with ReLU, flatten (256 x 2 x 2 = 1024) -> linear mu and
// logvar; decoder linear K -> 1024, reshaped 1024x1x1, transposed convolutions
// 128 k5, 64 k5, 32 k6 (ReLU), 1 k6 (stride 2 each) -> 64x64 Bernoulli logits.
#pragma once

#include <torch/torch.h>

#include "models/view_model.h"

namespace mvrl {

struct ConvVAEOptions {
  ConvVAEOptions() = default;
  TORCH_ARG(int64_t, channels) = 1;
  TORCH_ARG(int64_t, latent_dim) = 32;  // K
};

class ConvVAEImpl : public torch::nn::Cloneable<ConvVAEImpl>, public ViewModel {
 public:
  static constexpr int64_t kImageSize = 64;
  static constexpr int64_t kFlatFeatures = 1024;

  explicit ConvVAEImpl(ConvVAEOptions options = {});
  void reset() override;

  DiagGaussian encode(const torch::Tensor& obs) override;  // [B, C, 64, 64] -> [B, K]
  // The encoder sees obs - offset (per channel; zero after reset()). Set it to
  // the data's mean pixel so that every view's background enters as about 0:
  // an inverted view (background 1) otherwise starts with every ReLU feature
  // dominated by the constant background and its encoder does not learn.
  // A buffer, so it is saved and loaded with the module. The decoder's
  // targets stay the raw [0, 1] pixels.
  void set_input_offset(const torch::Tensor& per_channel);
  torch::Tensor decode(const torch::Tensor& z) override;   // [B, K] -> logits [B, C, 64, 64]
  ObservationLikelihood likelihood() const override { return ObservationLikelihood::kBernoulli; }
  int64_t latent_dim() const override { return options.latent_dim(); }
  std::vector<int64_t> observation_shape() const override {
    return {options.channels(), kImageSize, kImageSize};
  }

  ConvVAEOptions options;
  torch::nn::Sequential encoder{nullptr};  // conv stack to [B, 1024]
  torch::nn::Linear mu{nullptr}, logvar{nullptr};
  torch::nn::Linear decoder_input{nullptr};  // first decoder layer: K -> 1024
  torch::nn::Sequential decoder{nullptr};    // transposed-conv stack to logits
  torch::Tensor input_offset;                // [1, C, 1, 1]
};
TORCH_MODULE(ConvVAE);

// torch::conv_transpose2d(x, weight, bias, /*stride=*/2) for square kernels,
// computed as an ordinary convolution plus a pixel shuffle (CPU fast path;
// see conv_vae.cpp). Returns a channels-last tensor.
torch::Tensor conv_transpose2d_stride2(const torch::Tensor& x, const torch::Tensor& weight,
                                       const torch::Tensor& bias);

}  // namespace mvrl
