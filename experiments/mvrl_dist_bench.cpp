// mvrl_dist_bench [--reps N] [--out FILE.json]
// The all-reduce cost of the data-parallel group (core/distributed.h) for a
// range of sizes: the latency and bandwidth terms of docs/scaling.md's
// scaling model. Run every rank with the torchrun variables set, e.g. on one
// machine: WORLD_SIZE=2 RANK=1 mvrl_dist_bench & WORLD_SIZE=2 RANK=0 mvrl_dist_bench
#include <chrono>
#include <cstdio>
#include <fstream>

#include <torch/torch.h>

#include "core/cli.h"
#include "core/config.h"
#include "core/distributed.h"
#include "core/run_dir.h"
#include "core/runtime.h"

namespace {

const char* kUsage =
    "usage: mvrl_dist_bench [--reps N] [--out FILE.json]  (with WORLD_SIZE, RANK, MASTER_ADDR, MASTER_PORT set)";

int body(int argc, char** argv) {
  using namespace mvrl;
  int64_t reps = 200;
  std::string out;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + ": missing value");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      std::puts(kUsage);
      return 0;
    } else if (a == "--reps") {
      reps = parse_int_flag(a, value(), 1, 1000000);
    } else if (a == "--out") {
      out = value();
    } else {
      throw std::invalid_argument("unknown option " + a + " (see --help)");
    }
  }
  const DistributedOptions o = distributed_options_from_env();
  if (o.world_size < 2) throw std::invalid_argument("WORLD_SIZE: set it (and RANK) for every rank; got a world of 1");
  init_runtime(1, "cpu");
  auto group = DataParallelGroup::connect(o);
  json rows = json::array();
  for (int64_t n : {1, 256, 4096, 16384, 65536, 262144, 1048576}) {
    torch::Tensor t = torch::ones({n});
    for (int i = 0; i < 10; ++i) group->all_reduce_sum(t, "the benchmark tensor");  // warm-up
    group->barrier("the benchmark's start");
    const auto t0 = std::chrono::steady_clock::now();
    for (int64_t r = 0; r < reps; ++r) group->all_reduce_sum(t, "the benchmark tensor");
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / static_cast<double>(reps);
    rows.push_back({{"floats", n}, {"bytes", 4 * n}, {"seconds", s}, {"gbytes_per_s", 4.0 * static_cast<double>(n) / s / 1e9}});
    if (o.rank == 0)
      std::fprintf(stderr, "all-reduce of %8lld floats: %9.1f us  (%.3f GB/s)\n", static_cast<long long>(n), s * 1e6,
                   4.0 * static_cast<double>(n) / s / 1e9);
  }
  if (o.rank == 0) {
    const json result = {{"world_size", o.world_size}, {"reps", reps}, {"all_reduce", rows}};
    if (!out.empty()) write_json_atomic(out, result);
    std::printf("%s\n", result.dump(2).c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_dist_bench", body, argc, argv); }
