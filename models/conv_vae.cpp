#include "models/conv_vae.h"

namespace mvrl {

namespace {
torch::nn::Conv2d conv(int64_t in, int64_t out) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 4).stride(2));
}
torch::nn::ConvTranspose2d deconv(int64_t in, int64_t out, int64_t kernel) {
  return torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(in, out, kernel).stride(2));
}
}  // namespace

// LibTorch 1.13 runs CPU transposed convolutions through im2col + col2im
// (slow_conv_transpose2d) at 20-30 GFLOP/s, while oneDNN's ordinary
// convolutions reach 100-300 on the same cores. A stride-2 transposed
// convolution with an m x m sub-kernel per output phase is an ordinary
// convolution with 4x the output channels followed by a pixel shuffle, so
// the decoder runs on the fast path with the same parameters (checkpoints
// are unchanged) and the same result up to float rounding. On a 1x1 input
// it is one matrix product. Measured on the decoder at 416 frames, 2
// threads: 648 + 849 ms (forward + backward) natively, 130 + 296 ms here.
torch::Tensor conv_transpose2d_stride2(const torch::Tensor& x, const torch::Tensor& weight,
                                       const torch::Tensor& bias) {
  namespace F = torch::nn::functional;
  const int64_t in = weight.size(0), out = weight.size(1), k = weight.size(2);
  TORCH_CHECK(weight.size(3) == k, "conv_transpose2d_stride2: square kernels only");
  const int64_t n = x.size(0), h = x.size(2), w = x.size(3);
  if (h == 1 && w == 1) {
    const auto y = torch::addmm(bias.repeat_interleave(k * k), x.reshape({n, in}), weight.reshape({in, out * k * k}));
    return y.view({n, out, k, k});
  }
  // Output row 2i + p sums input rows i - j with kernel rows 2j + p, j < m:
  // a correlation of the (m - 1)-padded input with the flipped sub-kernel.
  const int64_t m = (k + 1) / 2;
  const auto even_weight = k % 2 == 0 ? weight : F::pad(weight, F::PadFuncOptions({0, 1, 0, 1}));
  // Output channels ordered (row phase, column phase, channel), so that the
  // shuffle below copies contiguous runs of channels in channels-last memory.
  const auto phase_weight = even_weight.view({in, out, m, 2, m, 2})
                                .flip({2, 4})
                                .permute({3, 5, 1, 0, 2, 4})
                                .reshape({4 * out, in, m, m})
                                .contiguous(at::MemoryFormat::ChannelsLast);
  const auto padded = F::pad(x.contiguous(at::MemoryFormat::ChannelsLast),
                             F::PadFuncOptions({m - 1, m - 1, m - 1, m - 1}))
                          .contiguous(at::MemoryFormat::ChannelsLast);
  const auto phases = torch::conv2d(padded, phase_weight, bias.repeat({4}));  // [n, 4 out, h + m - 1, ...]
  const int64_t ph = h + m - 1, pw = w + m - 1;
  const auto shuffled = phases.permute({0, 2, 3, 1})
                            .view({n, ph, pw, 2, 2, out})
                            .permute({0, 1, 3, 2, 4, 5})
                            .reshape({n, 2 * ph, 2 * pw, out});
  return shuffled.narrow(1, 0, 2 * (h - 1) + k).narrow(2, 0, 2 * (w - 1) + k).permute({0, 3, 1, 2});
}

ConvVAEImpl::ConvVAEImpl(ConvVAEOptions o) : options(o) { reset(); }

void ConvVAEImpl::reset() {
  TORCH_CHECK(options.channels() > 0 && options.latent_dim() > 0,
              "ConvVAE: channels and latent_dim must be positive");
  // 64 -> 31 -> 14 -> 6 -> 2 pixels per side.
  encoder = register_module(
      "encoder", torch::nn::Sequential(conv(options.channels(), 32), torch::nn::ReLU(), conv(32, 64),
                                       torch::nn::ReLU(), conv(64, 128), torch::nn::ReLU(), conv(128, 256),
                                       torch::nn::ReLU(), torch::nn::Flatten()));
  mu = register_module("mu", torch::nn::Linear(kFlatFeatures, options.latent_dim()));
  logvar = register_module("logvar", torch::nn::Linear(kFlatFeatures, options.latent_dim()));
  decoder_input = register_module("decoder_input", torch::nn::Linear(options.latent_dim(), kFlatFeatures));
  // 1 -> 5 -> 13 -> 30 -> 64 pixels per side.
  decoder = register_module(
      "decoder", torch::nn::Sequential(deconv(kFlatFeatures, 128, 5), torch::nn::ReLU(), deconv(128, 64, 5),
                                       torch::nn::ReLU(), deconv(64, 32, 6), torch::nn::ReLU(),
                                       deconv(32, options.channels(), 6)));
  input_offset = register_buffer("input_offset", torch::zeros({1, options.channels(), 1, 1}));
}

void ConvVAEImpl::set_input_offset(const torch::Tensor& per_channel) {
  TORCH_CHECK(per_channel.numel() == options.channels(), "ConvVAE::set_input_offset: expected ", options.channels(),
              " values (one per channel), got ", per_channel.sizes());
  torch::NoGradGuard no_grad;
  input_offset.copy_(per_channel.reshape({1, options.channels(), 1, 1}));
}

DiagGaussian ConvVAEImpl::encode(const torch::Tensor& obs) {
  TORCH_CHECK(obs.dim() == 4 && obs.size(1) == options.channels() && obs.size(2) == kImageSize &&
                  obs.size(3) == kImageSize,
              "ConvVAE::encode: expected images [B, ", options.channels(), ", 64, 64], got ", obs.sizes());
  const auto features = encoder->forward(obs - input_offset);
  return DiagGaussian(mu(features), 0.5 * logvar(features));
}

torch::Tensor ConvVAEImpl::decode(const torch::Tensor& z) {
  TORCH_CHECK(z.dim() == 2 && z.size(1) == options.latent_dim(), "ConvVAE::decode: expected latents [B, ",
              options.latent_dim(), "], got ", z.sizes());
  auto h = decoder_input(z).view({z.size(0), kFlatFeatures, 1, 1});
  if (h.is_cuda()) return decoder->forward(h);  // cuDNN's transposed convolutions are fast as they are
  for (size_t i = 0; i < decoder->size(); ++i) {
    if (auto layer = decoder[i]->as<torch::nn::ConvTranspose2d>())
      h = conv_transpose2d_stride2(h, layer->weight, layer->bias);
    else
      h = decoder[i]->as<torch::nn::ReLU>()->forward(h);
  }
  return h.contiguous();
}

}  // namespace mvrl
