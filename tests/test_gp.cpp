// GP regression (models/gp) and the learned dynamics of table 1
// (algorithms/model_based): closed-form posterior, marginal-likelihood
// gradients, function recovery, subset of data, the MLP on a linear system.
#include <cmath>
#include <fstream>
#include <iterator>

#include "algorithms/model_based/gp_dynamics.h"
#include "algorithms/model_based/mlp_dynamics.h"
#include "algorithms/model_based/model_based_experiment.h"
#include "tests/test_helpers.h"

using namespace mvrl;

namespace {

const auto kF64 = torch::TensorOptions().dtype(torch::kFloat64);

void set_hyperparameters(Gp& gp, double lengthscale, double signal_std, double noise_std) {
  torch::NoGradGuard no_grad;
  gp->log_lengthscale.fill_(std::log(lengthscale));
  gp->log_signal_std.fill_(std::log(signal_std));
  gp->log_noise_std.fill_(std::log(noise_std));
  gp->update_posterior();
}

}  // namespace

TEST_CASE("gp: posterior mean and variance match the closed form on two points", "[gp]") {
  // x = {-1, 1} and y = {0, 2} standardise to x itself and y - 1, so the
  // hyperparameters are in the data's units and the prior mean is 1.
  Gp gp(GpOptions(1, 1).min_noise_std(0.0).jitter(0.0));
  gp->set_data(torch::tensor({{-1.0}, {1.0}}, kF64), torch::tensor({{0.0}, {2.0}}, kF64));
  const double l = 0.7, sf = 1.3, sn = 0.2;
  set_hyperparameters(gp, l, sf, sn);

  auto k = [&](double a, double b) { return sf * sf * std::exp(-0.5 * (a - b) * (a - b) / (l * l)); };
  const double k11 = k(-1, -1) + sn * sn, k12 = k(-1, 1), k22 = k(1, 1) + sn * sn;
  const double det = k11 * k22 - k12 * k12;
  const double i11 = k22 / det, i12 = -k12 / det, i22 = k11 / det;  // (K + sn^2 I)^-1
  const double r1 = 0.0 - 1.0, r2 = 2.0 - 1.0;                       // y minus the prior mean
  for (double xs : {-1.5, 0.3, 0.9, 4.0}) {
    const double a = k(xs, -1), b = k(xs, 1);
    const double mean = 1.0 + a * (i11 * r1 + i12 * r2) + b * (i12 * r1 + i22 * r2);
    const double var = sf * sf - (a * (i11 * a + i12 * b) + b * (i12 * a + i22 * b));
    const GpPrediction p = gp->predict(torch::tensor({{xs}}, kF64), true);
    CHECK(p.mean.item<double>() == Approx(mean).margin(1e-12));
    CHECK(p.variance.item<double>() == Approx(var).margin(1e-12));
    const GpPrediction py = gp->predict(torch::tensor({{xs}}, kF64), true, /*include_noise=*/true);
    CHECK(py.variance.item<double>() == Approx(var + sn * sn).margin(1e-12));
  }
  // The hyperparameter accessors report the data's units.
  CHECK(gp->lengthscales().item<double>() == Approx(l));
  CHECK(gp->signal_stds().item<double>() == Approx(sf));
  CHECK(gp->noise_stds().item<double>() == Approx(sn));
}

TEST_CASE("gp: marginal likelihood gradient matches finite differences", "[gp]") {
  torch::manual_seed(3);
  Gp gp(GpOptions(2, 3).jitter(0.0).min_noise_std(0.0));
  const torch::Tensor x = torch::randn({9, 2}, kF64);
  const torch::Tensor y = torch::cat({torch::sin(x.sum(1, true)), x.slice(1, 0, 1).pow(2), torch::randn({9, 1}, kF64)}, 1);
  gp->set_data(x, y);
  {
    torch::NoGradGuard no_grad;
    gp->log_lengthscale.copy_(torch::tensor({{0.1, -0.3}, {0.4, 0.2}, {-0.2, 0.0}}, kF64));
    gp->log_signal_std.copy_(torch::tensor({0.2, -0.1, 0.05}, kF64));
    gp->log_noise_std.copy_(torch::tensor({-1.5, -1.0, -0.7}, kF64));
  }
  gp->zero_grad();
  gp->negative_log_marginal_likelihood().backward();
  const double eps = 1e-6;
  int checked = 0;
  for (auto& p : gp->parameters()) {
    const torch::Tensor grad = p.grad().clone();
    auto flat = p.data().view({-1});
    for (int64_t i = 0; i < flat.numel(); ++i) {
      const double v = flat[i].item<double>();
      double f[2];
      for (int s = 0; s < 2; ++s) {
        torch::NoGradGuard no_grad;
        flat[i] = v + (s == 0 ? eps : -eps);
        f[s] = gp->negative_log_marginal_likelihood().item<double>();
      }
      flat[i] = v;
      const double fd = (f[0] - f[1]) / (2 * eps);
      CHECK(grad.view({-1})[i].item<double>() == Approx(fd).margin(1e-7).epsilon(1e-5));
      ++checked;
    }
  }
  CHECK(checked == 6 + 3 + 3);
}

TEST_CASE("gp: fitting the marginal likelihood recovers a smooth function", "[gp]") {
  torch::manual_seed(0);
  auto f = [](const torch::Tensor& x) { return torch::sin(3.0 * x) + 0.5 * x.pow(2); };
  const torch::Tensor x = torch::linspace(-2, 2, 40, kF64).unsqueeze(1);
  const torch::Tensor y = f(x) + 0.01 * torch::randn({40, 1}, kF64);
  Gp gp(GpOptions(1, 1));
  gp->set_data(x, y);
  torch::Tensor before;
  {
    torch::NoGradGuard no_grad;
    before = gp->negative_log_marginal_likelihood();
  }
  const GpFitResult r = fit_gp_hyperparameters(gp, GpFitOptions{300, 0.05, 0.0});
  CHECK(r.nlml < before.item<double>());
  const torch::Tensor xt = torch::linspace(-1.9, 1.9, 97, kF64).unsqueeze(1);
  const GpPrediction p = gp->predict(xt, true);
  CHECK((p.mean - f(xt)).abs().max().item<double>() < 0.03);
  // The float mean-only path (used when planning) agrees with the double one
  // up to float rounding of the large K^-1 y weights at this low noise
  // (measured 1e-3 of the targets' unit scale).
  const torch::Tensor mean_f = gp->predict(xt.to(torch::kFloat32)).mean;
  CHECK(mean_f.scalar_type() == torch::kFloat32);
  CHECK((mean_f.to(torch::kFloat64) - p.mean).abs().max().item<double>() < 5e-3);
  // Noise found near the truth, and uncertainty grows away from the data.
  CHECK(gp->noise_stds().item<double>() < 0.03);
  const GpPrediction far = gp->predict(torch::tensor({{5.0}}, kF64), true);
  CHECK(far.variance.item<double>() > 100 * p.variance.max().item<double>());
}

TEST_CASE("gp: subset of data past max_points keeps max_points and still fits", "[gp]") {
  torch::manual_seed(1);
  const torch::Tensor x = torch::rand({400, 2}, kF64) * 4 - 2;
  const torch::Tensor y = torch::cat({torch::sin(x.slice(1, 0, 1)), torch::cos(x.slice(1, 1, 2))}, 1);
  Gp gp(GpOptions(2, 2).max_points(120));
  gp->set_data(x, y);
  CHECK(gp->num_points() == 120);
  fit_gp_hyperparameters(gp, GpFitOptions{150, 0.05, 0.0});
  const torch::Tensor xt = torch::rand({200, 2}, kF64) * 3 - 1.5;
  const torch::Tensor yt = torch::cat({torch::sin(xt.slice(1, 0, 1)), torch::cos(xt.slice(1, 1, 2))}, 1);
  CHECK((gp->predict(xt).mean - yt).abs().max().item<double>() < 0.02);
}

TEST_CASE("gp: bad data is refused with a clear message", "[gp]") {
  Gp gp(GpOptions(2, 1));
  MVRL_REQUIRE_THROWS_CONTAINING(gp->set_data(torch::zeros({5, 3}), torch::zeros({5, 1})), "inputs must be [N, 2]");
  torch::Tensor y = torch::zeros({5, 1});
  y[2][0] = std::nan("");
  MVRL_REQUIRE_THROWS_CONTAINING(gp->set_data(torch::zeros({5, 2}), y), "NaN");
  MVRL_REQUIRE_THROWS_CONTAINING(gp->predict(torch::zeros({1, 2})), "set_data");
}

namespace {
// s' = A s + B a: a damped rotation driven by a scalar action.
Transitions linear_system(int64_t n) {
  const torch::Tensor a = torch::tensor({{0.99, 0.1}, {-0.1, 0.95}});
  const torch::Tensor b = torch::tensor({{0.0}, {0.2}});
  Transitions t;
  const torch::Tensor s = torch::randn({n, 2}), u = torch::rand({n, 1}) * 2 - 1;
  t.append(s, u, torch::matmul(s, a.t()) + torch::matmul(u, b.t()));
  return t;
}
}  // namespace

TEST_CASE("mlp dynamics: fits a linear system", "[gp][mlp]") {
  torch::manual_seed(0);
  const Transitions train = linear_system(1000), test = linear_system(200);
  MlpDynamicsOptions o;
  o.epochs = 60;
  MlpDynamics mlp(2, 1, o);
  mlp.fit(train);
  const torch::Tensor delta = test.next_states - test.states;
  const torch::Tensor err = mlp.predict(test.states, test.actions) - test.next_states;
  // Squared error of the predicted change, relative to the change's own variance.
  CHECK((err.pow(2).mean() / delta.var()).item<double>() < 0.01);
}

TEST_CASE("gp dynamics: predicts a linear system's next state", "[gp]") {
  torch::manual_seed(2);
  const Transitions train = linear_system(150), test = linear_system(100);
  GpDynamicsOptions o;
  o.fit.iterations = 100;
  GpDynamics gp(2, 1, o);
  const json stats = gp.fit(train);
  CHECK(stats.at("points").get<int64_t>() == 150);
  const torch::Tensor delta = test.next_states - test.states;
  const torch::Tensor err = gp.predict(test.states, test.actions) - test.next_states;
  CHECK((err.pow(2).mean() / delta.var()).item<double>() < 0.01);
}

TEST_CASE("model-based experiment: the results section is replaced, not duplicated", "[gp][experiment]") {
  const std::string file = mvrl_test::temp_dir("results") + "/results.md";
  write_markdown_section(file, "table1 t", "first\n");
  write_markdown_section(file, "other", "kept\n");
  write_markdown_section(file, "table1 t", "second\n");
  std::ifstream in(file);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(text.find("second\n<!-- END table1 t -->") != std::string::npos);
  CHECK(text.find("first") == std::string::npos);
  CHECK(text.find("kept") != std::string::npos);
  CHECK(text.find("<!-- BEGIN table1 t -->") == text.rfind("<!-- BEGIN table1 t -->"));
}
