// mvrl_gp_bench [--sizes 50,100,...] [--iterations K] [--queries M] [--threads T]
// GP hyperparameter-fit and prediction time against the number of training
// points, on Cartpole-shaped data (5 inputs: state and action; 4 outputs: the
// state difference) from a smooth synthetic function. Prints a markdown table
// of CPU times (use --threads 1 so CPU time is the single core's time).
#include <ctime>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "algorithms/model_based/gp_dynamics.h"
#include "core/cli.h"
#include "core/runtime.h"

namespace {

// Process CPU time, not wall-clock: with one thread it is the work done, and
// it stays meaningful on a shared machine where wall-clock is not.
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
double seconds_since(double t0) { return cpu_seconds() - t0; }

torch::Tensor target(const torch::Tensor& x) {
  return torch::stack({torch::sin(x.select(1, 0)) + x.select(1, 4), torch::cos(x.select(1, 1)) * x.select(1, 2),
                       x.select(1, 3).pow(2), torch::tanh(x.sum(1))},
                      1);
}

std::vector<int64_t> parse_sizes(const std::string& s) {
  std::vector<int64_t> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(mvrl::parse_int_flag("--sizes", item, 1, 100000));
  if (out.empty()) throw std::invalid_argument("--sizes: expected a comma-separated list of sizes");
  return out;
}

int body(int argc, char** argv) {
  std::vector<int64_t> sizes{50, 100, 200, 400, 800};
  int64_t iterations = 50, queries = 1000;
  int threads = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + ": missing value");
      return argv[++i];
    };
    if (a == "--sizes") sizes = parse_sizes(value());
    else if (a == "--iterations") iterations = mvrl::parse_int_flag(a, value(), 1, 1000000);
    else if (a == "--queries") queries = mvrl::parse_int_flag(a, value(), 1, 10000000);
    else if (a == "--threads") threads = static_cast<int>(mvrl::parse_int_flag(a, value(), 1, 256));
    else throw std::invalid_argument("unknown flag " + a +
                                     " (usage: mvrl_gp_bench [--sizes 50,100] [--iterations K] [--queries M] [--threads T])");
  }
  mvrl::init_runtime(threads, "cpu");
  torch::manual_seed(0);
  std::printf("| points N | fit: %lld Adam steps (CPU s) | per step (CPU ms) | predict %lld means (CPU ms) | with variances (CPU ms) |\n",
              static_cast<long long>(iterations), static_cast<long long>(queries));
  std::printf("| --- | --- | --- | --- | --- |\n");
  const torch::Tensor xq = torch::randn({queries, 5});
  for (int64_t n : sizes) {
    const torch::Tensor x = torch::randn({n, 5});
    const torch::Tensor y = target(x) + 0.01 * torch::randn({n, 4});
    mvrl::Gp gp(mvrl::GpOptions(5, 4));
    gp->set_data(x, y);
    double t0 = cpu_seconds();
    mvrl::fit_gp_hyperparameters(gp, mvrl::GpFitOptions{iterations, 0.05, -1e30});  // no early stop
    const double fit_s = seconds_since(t0);
    gp->predict(xq);  // warm-up
    const int reps = 5;
    t0 = cpu_seconds();
    for (int r = 0; r < reps; ++r) gp->predict(xq);
    const double mean_ms = 1e3 * seconds_since(t0) / reps;
    t0 = cpu_seconds();
    for (int r = 0; r < reps; ++r) gp->predict(xq, true);
    const double var_ms = 1e3 * seconds_since(t0) / reps;
    std::printf("| %lld | %.3f | %.2f | %.2f | %.2f |\n", static_cast<long long>(n), fit_s,
                1e3 * fit_s / static_cast<double>(iterations), mean_ms, var_ms);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_gp_bench", body, argc, argv); }
