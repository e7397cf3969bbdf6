#include "models/mlp_vae.h"

#include <algorithm>

namespace mvrl {

MlpVAEImpl::MlpVAEImpl(MlpVAEOptions o) : options(std::move(o)) { reset(); }

void MlpVAEImpl::reset() {
  // hidden empty: a linear encoder and decoder (an affine map between two
  // views is then learnt exactly and holds outside the training data).
  TORCH_CHECK(options.obs_dim() > 0 && options.latent_dim() > 0, "MlpVAE: obs_dim and latent_dim must be positive");
  encoder = register_module(
      "encoder", Mlp(MlpOptions(options.obs_dim(), options.hidden(), 0).activation(options.activation())));
  // Unit gain (not the policy head's 0.01): the posterior means must spread
  // from the start, or every observation begins at the same latent.
  posterior = register_module("posterior", GaussianHead(GaussianHeadOptions(encoder->out_features(),
                                                                            options.latent_dim())
                                                            .state_dependent_std(true)
                                                            .gain(1.0)));
  auto mirrored = options.hidden();
  std::reverse(mirrored.begin(), mirrored.end());
  decoder = register_module(
      "decoder", Mlp(MlpOptions(options.latent_dim(), mirrored, options.obs_dim()).activation(options.activation())));
}

DiagGaussian MlpVAEImpl::encode(const torch::Tensor& obs) {
  TORCH_CHECK(obs.dim() == 2 && obs.size(1) == options.obs_dim(), "MlpVAE::encode: expected observations [B, ",
              options.obs_dim(), "], got ", obs.sizes());
  return posterior(encoder(obs));
}

torch::Tensor MlpVAEImpl::decode(const torch::Tensor& z) {
  TORCH_CHECK(z.dim() == 2 && z.size(1) == options.latent_dim(), "MlpVAE::decode: expected latents [B, ",
              options.latent_dim(), "], got ", z.sizes());
  return decoder(z);
}

}  // namespace mvrl
