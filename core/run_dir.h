// The layout every run writes:
//   runs/<name>/config.json      resolved config (defaults filled in)
//   runs/<name>/scalars.csv      wall_time,step,tag,value
//   runs/<name>/checkpoints/     atomic checkpoints
//   runs/<name>/plots/           PNG figures
//   runs/<name>/summary.json     final numbers, written atomically at the end
//   runs/<name>/.lock            flock'ed by the process running there
#pragma once

#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

namespace mvrl {

class RunDir {
 public:
  RunDir() = default;
  // Creates the directory tree (parents included).
  explicit RunDir(std::string root);

  const std::string& root() const { return root_; }
  std::string config_file() const { return root_ + "/config.json"; }
  std::string scalars_file() const { return root_ + "/scalars.csv"; }
  std::string checkpoints_dir() const { return root_ + "/checkpoints"; }
  std::string plots_dir() const { return root_ + "/plots"; }
  std::string summary_file() const { return root_ + "/summary.json"; }
  std::string sub(const std::string& name) const { return root_ + "/" + name; }

 private:
  std::string root_;
};

// An exclusive flock(2) on <root>/.lock for the object's lifetime, so two
// processes never write one run directory (the kernel drops it when the
// process dies, so a killed run leaves no stale lock).
class RunDirLock {
 public:
  // Creates `root`; throws std::runtime_error when another process (or
  // another run in this one) holds the lock.
  explicit RunDirLock(const std::string& root);
  ~RunDirLock();
  RunDirLock(const RunDirLock&) = delete;
  RunDirLock& operator=(const RunDirLock&) = delete;

 private:
  int fd_ = -1;
};

// Opens the top-level directory of a run and locks it. A fresh run
// (resume = false) needs `root` missing or empty; with `overwrite`, a
// previous run's directory (one holding config.json) is emptied instead.
// A resumed run needs the directory. Either way, temporary files that
// killed atomic writes left behind (NAME.tmp.PID) are removed.
// Throws std::invalid_argument with what to do instead.
std::unique_ptr<RunDirLock> open_run_dir(const std::string& root, bool resume, bool overwrite);

// Removes NAME.tmp.PID files under `dir` (recursively); call with the lock held.
void remove_stale_temp_files(const std::string& dir);

// Writes `text` to `file` via a temporary file in the same directory, fsync
// and rename, then fsyncs the directory, so readers see either the old or
// the new content, never half, and the rename survives a power cut. Every
// write/fsync/close result is checked.
void write_file_atomic(const std::string& file, const std::string& text);
void write_json_atomic(const std::string& file, const nlohmann::json& value);
// The same for bytes produced by `fill(fd)` (which must check its writes).
void write_atomic_with(const std::string& file, const std::function<void(int fd, const std::string& tmp)>& fill);

// fsync(2) of the directory holding `file` (makes a rename durable).
void fsync_parent_dir(const std::string& file);

bool path_exists(const std::string& path);
void make_dirs(const std::string& path);

}  // namespace mvrl
