// The one place where compute resources are chosen: LibTorch's intra-op
// thread count, the BLAS thread count, and the device. Every algorithm asks
// runtime_device() (core/device.h) instead of deciding for itself, so moving
// a run to a GPU (or, later, one rank of a data-parallel group) is a config
// change and nothing else.
#pragma once

#include <string>

namespace mvrl {

struct RuntimeInfo {
  int threads = 1;         // LibTorch intra-op threads (also BLAS threads)
  std::string device = "cpu";
  bool cuda_available = false;
};

// threads <= 0 means "hardware threads". device: "cpu", "cuda", "cuda:N"
// or "auto" (cuda when this LibTorch build has it and a GPU is visible).
// Throws std::invalid_argument for a device that cannot be had.
RuntimeInfo init_runtime(int threads, const std::string& device);

// The settings of the last init_runtime() (defaults: 1 thread, cpu).
const RuntimeInfo& runtime();

int hardware_threads();

// The machine a benchmark ran on, for its record: the CPU's model name
// (/proc/cpuinfo), its hardware threads and the widest vector extension
// ("AMD EPYC, 2 threads, AVX-512"); speeds from different CPUs differ by
// that much (docs/benchmarks.md). "unknown CPU, ..." where /proc is not there.
std::string cpu_description();

}  // namespace mvrl
