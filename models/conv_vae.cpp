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
}

DiagGaussian ConvVAEImpl::encode(const torch::Tensor& obs) {
  TORCH_CHECK(obs.dim() == 4 && obs.size(1) == options.channels() && obs.size(2) == kImageSize &&
                  obs.size(3) == kImageSize,
              "ConvVAE::encode: expected images [B, ", options.channels(), ", 64, 64], got ", obs.sizes());
  const auto features = encoder->forward(obs);
  return DiagGaussian(mu(features), 0.5 * logvar(features));
}

torch::Tensor ConvVAEImpl::decode(const torch::Tensor& z) {
  TORCH_CHECK(z.dim() == 2 && z.size(1) == options.latent_dim(), "ConvVAE::decode: expected latents [B, ",
              options.latent_dim(), "], got ", z.sizes());
  const auto h = decoder_input(z).view({z.size(0), kFlatFeatures, 1, 1});
  return decoder->forward(h);
}

}  // namespace mvrl
