#include "algorithms/obs_adapter.h"

namespace mvrl {

ObservationAdapter ObservationAdapter::single(const std::vector<Space>& spaces, int view) {
  ObservationAdapter a;
  a.kind = Kind::SingleView;
  a.view = view;
  a.view_dims = flat_sizes(spaces);
  return a;
}

ObservationAdapter ObservationAdapter::concat(const std::vector<Space>& spaces, bool indicator) {
  ObservationAdapter a;
  a.kind = Kind::Concat;
  a.view_dims = flat_sizes(spaces);
  a.indicator = indicator;
  return a;
}

ObservationAdapter ObservationAdapter::function(std::function<torch::Tensor(const VecObs&)> f, int64_t dim) {
  ObservationAdapter a;
  a.kind = Kind::Custom;
  a.custom = std::move(f);
  a.custom_dim = dim;
  return a;
}

int64_t ObservationAdapter::dim() const {
  if (kind == Kind::Custom) return custom_dim;
  if (kind == Kind::SingleView) return view_dims.at(static_cast<size_t>(view));
  int64_t d = 0;
  for (auto x : view_dims) d += x;
  return d + (indicator ? static_cast<int64_t>(view_dims.size()) : 0);
}

torch::Tensor ObservationAdapter::encode(const VecObs& obs) const {
  const int64_t n = obs.present.size(0);
  if (kind == Kind::Custom) return custom(obs);
  if (kind == Kind::SingleView) return obs.views.at(static_cast<size_t>(view)).reshape({n, -1});
  std::vector<torch::Tensor> parts;
  for (const auto& v : obs.views) parts.push_back(v.reshape({n, -1}));
  if (indicator) parts.push_back(obs.present.to(torch::kFloat32));
  return torch::cat(parts, 1);
}

}  // namespace mvrl
