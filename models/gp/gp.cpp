#include "models/gp/gp.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace mvrl {

namespace {

const auto kF64 = torch::TensorOptions().dtype(torch::kFloat64);

void check_matrix(const torch::Tensor& t, int64_t cols, const char* what) {
  if (!t.defined() || t.dim() != 2 || t.size(1) != cols)
    throw std::invalid_argument(std::string("Gp: ") + what + " must be [N, " + std::to_string(cols) +
                                "], got " + (t.defined() ? c10::str(t.sizes()) : std::string("undefined")));
  if (!torch::isfinite(t).all().item<bool>())
    throw std::invalid_argument(std::string("Gp: ") + what + " contains NaN or infinity");
}

}  // namespace

GpImpl::GpImpl(GpOptions o) : options(o) {
  if (o.in() < 1 || o.out() < 1) throw std::invalid_argument("Gp: in and out must be >= 1");
  reset();
}

void GpImpl::reset() {
  const int64_t d = options.out();
  log_lengthscale = register_parameter(
      "log_lengthscale", torch::full({d, options.in()}, std::log(options.lengthscale()), kF64));
  log_signal_std = register_parameter("log_signal_std", torch::full({d}, std::log(options.signal_std()), kF64));
  log_noise_std = register_parameter("log_noise_std", torch::full({d}, std::log(options.noise_std()), kF64));
  posterior_valid_ = false;
}

void GpImpl::set_data(const torch::Tensor& x_in, const torch::Tensor& y_in) {
  check_matrix(x_in, options.in(), "inputs");
  check_matrix(y_in, options.out(), "targets");
  if (x_in.size(0) != y_in.size(0)) throw std::invalid_argument("Gp: inputs and targets differ in length");
  if (x_in.size(0) < 2) throw std::invalid_argument("Gp: need at least 2 training points");
  torch::NoGradGuard no_grad;
  torch::Tensor x = x_in.to(torch::kFloat64), y = y_in.to(torch::kFloat64);
  if (options.max_points() > 0 && x.size(0) > options.max_points()) {
    const torch::Tensor keep = torch::randperm(x.size(0), torch::kLong).slice(0, 0, options.max_points());
    x = x.index_select(0, keep);
    y = y.index_select(0, keep);
  }
  // A constant input (or target) dimension gets scale 1, not a division by 0.
  auto scale = [](const torch::Tensor& t) {
    torch::Tensor s = t.std(0, /*unbiased=*/false);
    return torch::where(s > 1e-8, s, torch::ones_like(s));
  };
  x_mean_ = x.mean(0);
  x_std_ = scale(x);
  y_mean_ = y.mean(0);
  y_std_ = scale(y);
  x_ = (x - x_mean_) / x_std_;
  y_ = ((y - y_mean_) / y_std_).t().unsqueeze(-1).contiguous();  // [D, N, 1]
  posterior_valid_ = false;
}

namespace {
// SE-ARD kernel for [D, in] log length-scales and [D] log signal stds.
torch::Tensor se_ard(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& log_l,
                     const torch::Tensor& log_sf) {
  const torch::Tensor inv_l = torch::exp(-log_l).unsqueeze(1);                   // [D, 1, in]
  const torch::Tensor as = a.unsqueeze(0) * inv_l, bs = b.unsqueeze(0) * inv_l;  // [D, N, in], [D, M, in]
  // |a-b|^2 = |a|^2 + |b|^2 - 2 a.b, clamped: rounding can make it slightly negative.
  const torch::Tensor sq = (as.pow(2).sum(-1).unsqueeze(-1) + bs.pow(2).sum(-1).unsqueeze(1) -
                            2.0 * torch::matmul(as, bs.transpose(1, 2)))
                               .clamp_min(0.0);
  return torch::exp(2.0 * log_sf).view({-1, 1, 1}) * torch::exp(-0.5 * sq);
}
}  // namespace

torch::Tensor GpImpl::kernel(const torch::Tensor& a, const torch::Tensor& b) const {
  return se_ard(a, b, log_lengthscale, log_signal_std);
}

torch::Tensor GpImpl::noise_variance() const {
  const double floor = options.min_noise_std() * options.min_noise_std();
  return torch::exp(2.0 * log_noise_std) + floor;
}

torch::Tensor GpImpl::cholesky_of_gram() {
  if (!x_.defined()) throw std::logic_error("Gp: set_data() before fitting or predicting");
  const int64_t n = x_.size(0);
  const torch::Tensor eye = torch::eye(n, kF64);
  const torch::Tensor k = kernel(x_, x_);
  double jitter = options.jitter();
  for (int attempt = 0; attempt < 6; ++attempt, jitter *= 10.0) {
    const torch::Tensor gram = k + (noise_variance() + jitter).view({-1, 1, 1}) * eye;
    auto [chol, info] = torch::linalg_cholesky_ex(gram);
    if (info.max().item<int64_t>() == 0) return chol;
  }
  throw std::runtime_error("Gp: kernel matrix is not positive definite even with jitter " +
                           std::to_string(jitter / 10.0));
}

torch::Tensor GpImpl::negative_log_marginal_likelihood() {
  const torch::Tensor chol = cholesky_of_gram();
  const torch::Tensor alpha = torch::cholesky_solve(y_, chol);  // [D, N, 1]
  const int64_t n = x_.size(0);
  const torch::Tensor data_fit = 0.5 * (y_ * alpha).sum({1, 2});                              // [D]
  const torch::Tensor log_det = torch::log(torch::diagonal(chol, 0, 1, 2)).sum(-1);           // [D] = 1/2 log|K|
  const double constant = 0.5 * static_cast<double>(n) * std::log(2.0 * M_PI);
  return (data_fit + log_det + constant).sum() / static_cast<double>(n);
}

void GpImpl::update_posterior() {
  torch::NoGradGuard no_grad;
  chol_ = cholesky_of_gram();
  alpha_ = torch::cholesky_solve(y_, chol_);
  // Float copies for mean-only prediction, the planner's hot path: alpha is
  // solved in double, so float only rounds the final dot products.
  x_f_ = x_.to(torch::kFloat32);
  alpha_f_ = alpha_.to(torch::kFloat32);
  log_l_f_ = log_lengthscale.detach().to(torch::kFloat32);
  log_sf_f_ = log_signal_std.detach().to(torch::kFloat32);
  posterior_valid_ = true;
}

GpPrediction GpImpl::predict(const torch::Tensor& x_in, bool with_variance, bool include_noise) {
  check_matrix(x_in, options.in(), "test inputs");
  if (!posterior_valid_) update_posterior();
  torch::NoGradGuard no_grad;
  GpPrediction p;
  if (!with_variance && x_in.scalar_type() == torch::kFloat32) {
    const torch::Tensor xs = (x_in - x_mean_.to(torch::kFloat32)) / x_std_.to(torch::kFloat32);
    const torch::Tensor ks = se_ard(x_f_, xs, log_l_f_, log_sf_f_);
    const torch::Tensor mean = torch::matmul(ks.transpose(1, 2), alpha_f_).squeeze(-1);
    p.mean = mean.t() * y_std_.to(torch::kFloat32) + y_mean_.to(torch::kFloat32);
    return p;
  }
  const torch::Tensor xs = (x_in.to(torch::kFloat64) - x_mean_) / x_std_;
  const torch::Tensor ks = kernel(x_, xs);  // [D, N, M]
  const torch::Tensor mean = torch::matmul(ks.transpose(1, 2), alpha_).squeeze(-1);  // [D, M]
  p.mean = (mean.t() * y_std_ + y_mean_).to(x_in.scalar_type());
  if (with_variance) {
    const torch::Tensor v = torch::linalg_solve_triangular(chol_, ks, /*upper=*/false);  // L^-1 K*
    torch::Tensor var = (torch::exp(2.0 * log_signal_std).unsqueeze(1) - v.pow(2).sum(1)).clamp_min(0.0);
    if (include_noise) var = var + noise_variance().unsqueeze(1);
    p.variance = (var.t() * y_std_.pow(2)).to(x_in.scalar_type());
  }
  return p;
}

// Before set_data() the scales are 1: the values are then the standardised ones.
torch::Tensor GpImpl::lengthscales() const {
  const torch::Tensor l = torch::exp(log_lengthscale).detach();
  return x_std_.defined() ? l * x_std_ : l;
}
torch::Tensor GpImpl::signal_stds() const {
  const torch::Tensor s = torch::exp(log_signal_std).detach();
  return y_std_.defined() ? s * y_std_ : s;
}
torch::Tensor GpImpl::noise_stds() const {
  const torch::Tensor s = torch::sqrt(noise_variance()).detach();
  return y_std_.defined() ? s * y_std_ : s;
}

}  // namespace mvrl
