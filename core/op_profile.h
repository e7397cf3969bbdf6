// Where a block of LibTorch work spends its time, op by op: LibTorch's
// legacy autograd profiler on the calling thread (backward on CPU runs
// there too), with input shapes recorded so that each layer's ops stay
// apart. Windows between start() and stop() accumulate. Profiling costs
// time of its own: time a run without it for speeds, with it for shares.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace mvrl {

struct OpStat {
  std::string name;    // "aten::mkldnn_convolution"
  std::string shapes;  // its inputs' shapes, "[416,32,31,31] [64,32,4,4] []"
  int64_t calls = 0;
  double self_ms = 0;   // inside the op, not in the ops it called
  double total_ms = 0;  // with them
  double gflop = 0;     // the profiler's own count, for the ops it counts (conv2d, mm, addmm, bmm, add, mul); else 0
};

class OpProfiler {
 public:
  OpProfiler() = default;
  OpProfiler(const OpProfiler&) = delete;
  OpProfiler& operator=(const OpProfiler&) = delete;
  ~OpProfiler();

  void start();  // throws std::logic_error when this one is on, c10::Error when another profiler is
  void stop();
  // Every op seen, the largest self time first.
  std::vector<OpStat> table() const;
  // The same, with the share of all self time: name,shapes,calls,self_ms,total_ms,self_share,gflop,gflop_per_s.
  void write_csv(const std::string& path) const;
  double self_ms() const;  // all ops' self time: the profiled time inside LibTorch

 private:
  bool on_ = false;
  std::map<std::pair<std::string, std::string>, OpStat> stats_;
};

}  // namespace mvrl
