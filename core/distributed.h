// Data-parallel training across processes and machines on LibTorch's own
// distributed engine, c10d: a TCPStore for the rendezvous and
// ProcessGroupGloo for the collectives (CPU tensors). The rendezvous reads
// the variables torchrun sets: MASTER_ADDR, MASTER_PORT, WORLD_SIZE, RANK,
// LOCAL_RANK; MVRL_DIST_TIMEOUT_S bounds every wait, so a peer that never
// arrives, dies or stops answering ends the run with an error, never a hang.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

namespace at {
class Tensor;
}

namespace mvrl {

struct DistributedOptions {
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  int world_size = 1;
  int rank = 0;
  int local_rank = 0;
  double timeout_s = 600;  // rendezvous and each collective
};

// From the environment. WORLD_SIZE unset (or 1): a world of one, no
// rendezvous. Throws std::invalid_argument naming the variable when one is
// malformed or inconsistent (RANK >= WORLD_SIZE, RANK missing, ...).
DistributedOptions distributed_options_from_env();

// Thrown when a collective or the rendezvous fails: a peer died, timed out
// or disagrees. The message names this rank and what it was waiting for.
struct DistributedError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class DataParallelGroup {
 public:
  // Rendezvous at MASTER_ADDR:MASTER_PORT (rank 0 hosts the store); returns
  // when all `world_size` ranks have joined, throws DistributedError after
  // the timeout otherwise.
  static std::shared_ptr<DataParallelGroup> connect(const DistributedOptions& options);
  ~DataParallelGroup();

  int rank() const { return options_.rank; }
  int world_size() const { return options_.world_size; }
  const DistributedOptions& options() const { return options_; }

  // In place, on every rank: the element-wise sum (or mean) over ranks.
  // `what` names the collective in errors ("gradient", "normaliser moments").
  void all_reduce_sum(at::Tensor& t, const char* what);
  void all_reduce_mean(at::Tensor& t, const char* what);
  // Every rank receives rank `root`'s values.
  void broadcast(at::Tensor& t, int root, const char* what);
  // Scalars: the sum over ranks, and agreement ("does any rank want to stop?").
  double sum(double value, const char* what);
  bool any(bool value, const char* what);
  // rank 0's value on every rank; every other rank's argument is ignored.
  double from_main(double value, const char* what);
  void barrier(const char* what);

 private:
  struct Impl;
  explicit DataParallelGroup(DistributedOptions options);
  DistributedOptions options_;
  std::unique_ptr<Impl> impl_;
};

// The group data-parallel training uses in this process: null when the
// process is not part of one (a world of one). Set once by the experiment.
std::shared_ptr<DataParallelGroup> data_parallel_group();
void set_data_parallel_group(std::shared_ptr<DataParallelGroup> group);

}  // namespace mvrl
