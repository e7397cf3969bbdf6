#include "models/multi_view_model.h"

#include "models/conv_vae.h"
#include "models/mlp_vae.h"

namespace mvrl {

MultiViewModelImpl::MultiViewModelImpl(MultiViewModelOptions o) : options(std::move(o)) { reset(); }

void MultiViewModelImpl::reset() {
  TORCH_CHECK(!options.views().empty(), "MultiViewModel: needs at least one view");
  views = register_module("views", torch::nn::ModuleList());
  for (const ViewSpec& v : options.views()) {
    if (v.image) {
      views->push_back(ConvVAE(ConvVAEOptions().channels(v.channels).latent_dim(options.latent_dim())));
    } else {
      views->push_back(MlpVAE(MlpVAEOptions(v.dim).latent_dim(options.latent_dim()).hidden(v.hidden)));
    }
  }
  memory = register_module("memory", LatentMemory(LatentMemoryOptions(options.latent_dim(), options.action_dim(),
                                                                      options.discrete())
                                                      .hidden(options.memory_hidden())
                                                      .residual(options.memory_residual())
                                                      .fused_training(options.fused_memory())));
  if (options.filtering_posterior()) {
    const int64_t k = options.latent_dim();
    filter = register_module(
        "filter", Mlp(MlpOptions(2 * k + options.memory_hidden(), options.filter_hidden(), 2 * k).output_gain(0.0)));
  }
}

DiagGaussian MultiViewModelImpl::posterior(const DiagGaussian& q_obs, const torch::Tensor& h) const {
  if (!filtering()) return q_obs;
  TORCH_CHECK(h.dim() == 2 && h.size(0) == q_obs.mean.size(0) && h.size(1) == options.memory_hidden(),
              "MultiViewModel::posterior: expected memory states [", q_obs.mean.size(0), ", ",
              options.memory_hidden(), "], got ", h.sizes());
  const auto log_std = q_obs.log_std.expand_as(q_obs.mean);
  const auto delta = filter.ptr()->forward(torch::cat({q_obs.mean, log_std, h}, -1));
  const int64_t k = options.latent_dim();
  return DiagGaussian(q_obs.mean + delta.narrow(-1, 0, k), log_std + delta.narrow(-1, k, k));
}

void MultiViewModelImpl::check_view(int64_t view, const char* what) const {
  TORCH_CHECK(view >= 0 && view < num_views(), "MultiViewModel::", what, ": view ", view, " out of range (",
              num_views(), " views)");
}

std::shared_ptr<torch::nn::Module> MultiViewModelImpl::view_module(int64_t view) const {
  check_view(view, "view_module");
  return views->ptr(view);
}

ViewModel& MultiViewModelImpl::view_model(int64_t view) const {
  check_view(view, "view_model");
  // Looked up on every call rather than cached: a clone() replaces the list's modules.
  auto* model = dynamic_cast<ViewModel*>(views->ptr(view).get());
  TORCH_CHECK(model != nullptr, "MultiViewModel: view ", view, " is not a ViewModel");
  return *model;
}

DiagGaussian MultiViewModelImpl::encode(int64_t view, const torch::Tensor& obs) const {
  return view_model(view).encode(obs);
}

torch::Tensor MultiViewModelImpl::decode(int64_t view, const torch::Tensor& z) const {
  return view_model(view).decode(z);
}

torch::Tensor MultiViewModelImpl::reconstruct(int64_t view, const torch::Tensor& z) const {
  return view_model(view).reconstruct(z);
}

torch::Tensor MultiViewModelImpl::transfer(int64_t from, int64_t to, const torch::Tensor& obs) const {
  return reconstruct(to, encode(from, obs).mean);
}

torch::Tensor MultiViewModelImpl::predict(const torch::Tensor& z0, const torch::Tensor& actions,
                                          MemoryState& state) const {
  TORCH_CHECK(z0.dim() == 2 && z0.size(1) == latent_dim(), "MultiViewModel::predict: expected z0 [B, ",
              latent_dim(), "], got ", z0.sizes());
  TORCH_CHECK(actions.dim() >= 2 && actions.size(0) == z0.size(0),
              "MultiViewModel::predict: expected actions [B, T, ...] with B = ", z0.size(0), ", got ",
              actions.sizes());
  std::vector<torch::Tensor> predicted;
  torch::Tensor z = z0;
  for (int64_t t = 0; t < actions.size(1); ++t) {
    z = memory.ptr()->step(z, actions.select(1, t), state).mean;  // ptr(): the holder is const here
    predicted.push_back(z);
  }
  return torch::stack(predicted, 1);
}

}  // namespace mvrl
