#include "models/mdn_rnn.h"

#include <cmath>

namespace mvrl {

MdnRnnImpl::MdnRnnImpl(MdnRnnOptions o) : options(std::move(o)) { reset(); }

void MdnRnnImpl::reset() {
  TORCH_CHECK(options.latent_dim() > 0 && options.num_actions() > 0 && options.hidden() > 0 &&
                  options.mixtures() > 0,
              "MdnRnn: latent_dim, num_actions, hidden and mixtures must be positive");
  lstm = register_module(
      "lstm", torch::nn::LSTM(torch::nn::LSTMOptions(options.latent_dim() + options.num_actions(), options.hidden())
                                  .batch_first(true)));
  head = register_module("head", torch::nn::Linear(options.hidden(), 3 * options.latent_dim() * options.mixtures()));
}

MixtureOutput MdnRnnImpl::forward(const torch::Tensor& z, const torch::Tensor& actions) {
  TORCH_CHECK(z.dim() == 3 && z.size(2) == options.latent_dim(), "MdnRnn: expected z [B, T, ",
              options.latent_dim(), "], got ", z.sizes());
  TORCH_CHECK(actions.dim() == 2 && actions.size(0) == z.size(0) && actions.size(1) == z.size(1),
              "MdnRnn: expected actions [B, T] = [", z.size(0), ", ", z.size(1), "], got ", actions.sizes());
  const auto a = torch::one_hot(actions.to(torch::kInt64), options.num_actions()).to(z.dtype());
  const auto h = std::get<0>(lstm->forward(torch::cat({z, a}, -1)));
  const auto out =
      head->forward(h).view({z.size(0), z.size(1), options.latent_dim(), 3, options.mixtures()});
  return {torch::log_softmax(out.select(3, 0), -1), out.select(3, 1), out.select(3, 2).clamp(-7.0, 5.0)};
}

torch::Tensor MdnRnnImpl::nll(const MixtureOutput& out, const torch::Tensor& target) {
  const auto x = target.unsqueeze(-1);  // [B, T, K, 1]
  const auto zs = (x - out.means) * torch::exp(-out.log_stds);
  const auto log_normal = -0.5 * zs * zs - out.log_stds - 0.5 * std::log(2 * M_PI);
  const auto log_p = torch::logsumexp(out.log_weights + log_normal, -1);  // [B, T, K]
  return -log_p.sum(-1).mean();
}

}  // namespace mvrl
