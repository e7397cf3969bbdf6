#include <dlfcn.h>
#include <malloc.h>

#include <fstream>
#include <stdexcept>
#include <thread>

#include "core/device.h"

namespace mvrl {

namespace {

RuntimeInfo& state() {
  static RuntimeInfo info;
  return info;
}

// OpenBLAS is loaded behind LibTorch through libblas.so.3; set its thread
// count too when it is there, so BLAS and LibTorch never oversubscribe the
// cores (with the OpenMP build both share libgomp, but other builds do not).
void set_blas_threads(int n) {
  using SetThreads = void (*)(int);
  if (auto f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    f(n);
}

// VecEnv and the learners create fresh tensors every step; with glibc's
// default mmap threshold each large one is a new mapping whose pages fault in
// again (measured 5x slower for Pong's five 64x64 views). Keep freed memory
// in the heap for reuse instead.
void tune_allocator() {
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
}

}  // namespace

int hardware_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

RuntimeInfo init_runtime(int threads, const std::string& device) {
  RuntimeInfo info;
  info.threads = threads > 0 ? threads : hardware_threads();
  info.cuda_available = torch::cuda::is_available();
  if (device == "auto") {
    info.device = info.cuda_available ? "cuda" : "cpu";
  } else if (device == "cpu") {
    info.device = "cpu";
  } else if (device.rfind("cuda", 0) == 0) {
    if (!info.cuda_available)
      throw std::invalid_argument(
          "device: \"" + device +
          "\" requested, but this LibTorch build has no CUDA support or sees no GPU "
          "(use \"cpu\", or build against a CUDA LibTorch via CMAKE_PREFIX_PATH)");
    try {
      torch::Device d(device);
      if (d.has_index() && d.index() >= static_cast<int>(torch::cuda::device_count()))
        throw std::invalid_argument("device: \"" + device + "\" does not exist (" +
                                    std::to_string(torch::cuda::device_count()) + " GPUs visible)");
    } catch (const c10::Error&) {
      throw std::invalid_argument("device: cannot parse \"" + device + "\"");
    }
    info.device = device;
  } else {
    throw std::invalid_argument("device: expected \"cpu\", \"cuda\", \"cuda:N\" or \"auto\", got \"" +
                                device + "\"");
  }
  tune_allocator();
  torch::set_num_threads(info.threads);
  set_blas_threads(info.threads);
  state() = info;
  return info;
}

const RuntimeInfo& runtime() { return state(); }

torch::Device runtime_device() { return torch::Device(state().device); }

std::string cpu_description() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model, flags;
  while (std::getline(in, line) && (model.empty() || flags.empty())) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string key = line.substr(0, colon);
    key.erase(key.find_last_not_of(" \t") + 1);
    const std::string value = colon + 2 <= line.size() ? line.substr(colon + 2) : "";
    if (key == "model name" && model.empty()) model = value;
    if (key == "flags" && flags.empty()) flags = " " + value + " ";
  }
  const std::string vector = flags.find(" avx512f ") != std::string::npos ? "AVX-512"
                             : flags.find(" avx2 ") != std::string::npos  ? "AVX2"
                             : flags.empty()                              ? "vector extensions unknown"
                                                                          : "no AVX2";
  return (model.empty() ? std::string("unknown CPU") : model) + ", " + std::to_string(hardware_threads()) +
         " threads, " + vector;
}

}  // namespace mvrl
