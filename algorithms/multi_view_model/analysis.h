// The analyses of the paper's figures 4 and 6 and the pictures of issue 6,
// for any view model: per-dimension log-variance of q(s | o) ("key
// elements"), per-dimension distance between two views' posterior means,
// the decoder's first-layer weight mass and its sensitivity to each latent
// dimension, and PNG grids of frames (OpenCV).
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "models/view_model.h"

namespace mvrl {

// Sequences [B, T, C, H, W] as frames [B T, C, H, W].
torch::Tensor flatten_sequences(const torch::Tensor& frames);
// A tensor's values as doubles (for JSON and plots).
std::vector<double> to_doubles(const torch::Tensor& t);

// Mean over observations [N, ...] of the log-variance of q(s | o): [K].
torch::Tensor mean_log_variance(ViewModel& view, const torch::Tensor& obs);
// Mean over paired observations of |mu_a(o_a) - mu_b(o_b)|: [K].
torch::Tensor mean_abs_mean_gap(ViewModel& a, const torch::Tensor& obs_a, ViewModel& b, const torch::Tensor& obs_b);

// The "key elements": dimensions whose mean log-variance is below threshold.
std::vector<int64_t> low_variance_dims(const torch::Tensor& log_variance, double threshold);
std::vector<int64_t> intersect(const std::vector<int64_t>& a, const std::vector<int64_t>& b);
// |a ∩ b| / |a ∪ b|; 1 when both are empty.
double jaccard(const std::vector<int64_t>& a, const std::vector<int64_t>& b);

// Sum of |weights| leaving each latent dimension in the decoder's first
// (linear) layer: [K]. Throws for a view model that is not a ConvVAE or MlpVAE.
torch::Tensor decoder_weight_mass(torch::nn::Module& view);
// Mean over latents z [N, K] and output elements of |d reconstruct(z) / d z_k|,
// by central differences with step eps: [K].
torch::Tensor decoder_sensitivity(ViewModel& view, const torch::Tensor& z, double eps = 1e-2);

// A grid of 1-channel frames in [0, 1]: rows[r] is [N, 1, H, W] (N the same
// for every row), labelled on the left, each pixel drawn scale x scale.
void write_frame_grid(const std::string& file, const std::vector<torch::Tensor>& rows,
                      const std::vector<std::string>& labels, int scale = 2, const std::string& title = "");

}  // namespace mvrl
