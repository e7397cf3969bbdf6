// What a resumed run does to the files of the run it continues: find a
// readable checkpoint (falling back to older ones), cut the scalars logged
// after it (so the log has no duplicates), and keep only the newest
// checkpoints. And when a run writes its periodic checkpoints.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace mvrl {

// "<dir>/ckpt_<N>.pt" files, by N ascending. Other names (ckpt_best.pt,
// temporary files) are not checkpoints of the run and are left alone.
std::vector<std::pair<int64_t, std::string>> list_checkpoints(const std::string& dir);

// Calls `load(file)` on the checkpoints of `dir`, newest first, until one
// succeeds; each one that throws is reported on stderr ("cannot resume from
// X: why; trying Y") and the next older one is tried. `load` is given the
// attempt number (0 first) so it can start again from a clean state.
// Returns the file loaded, "" when there is no checkpoint; throws
// std::runtime_error when there are some but none loads.
std::string resume_from_newest(const std::string& dir,
                               const std::function<void(const std::string& file, int attempt)>& load);

// Rewrites `file` (atomically) without the rows whose step is > `step`; a
// missing file is left missing. For checkpoints that predate scalars_bytes.
void truncate_scalars(const std::string& file, int64_t step);

// Cuts `file` back to its first `bytes` bytes: the scalars log as it was
// when the checkpoint was written, row for row. A file that is shorter
// (rows lost to a power cut) is left as it is, with a warning.
void truncate_scalars_bytes(const std::string& file, int64_t bytes);

// Deletes all but the `keep` newest checkpoints of list_checkpoints().
void keep_last_checkpoints(const std::string& dir, size_t keep);

// When a loop writes a periodic checkpoint: every `every` units of progress
// (interactions, iterations; 0: never by count) and whenever `minutes` of
// wall-clock time have passed since the last one (0: never by time). The
// loop asks at boundaries where its state is complete, so a checkpoint
// never changes what the run computes.
class CheckpointSchedule {
 public:
  CheckpointSchedule(int64_t every, double minutes, int64_t start);
  bool due(int64_t progress) const;
  void written(int64_t progress);

 private:
  int64_t every_;
  double minutes_;
  int64_t last_;
  std::chrono::steady_clock::time_point last_time_;
};

}  // namespace mvrl
