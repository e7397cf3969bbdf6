// The loop every experiment runs, once per run (a method and seed, a Pong
// view pair, the World Models baseline): resume from the newest readable
// checkpoint or start fresh, train in whole iterations, evaluate when due,
// checkpoint on a schedule and at the end, stop cleanly on a signal, and
// show progress. What is trained, evaluated and saved is the RunJob's; the
// files and the order of events are the loop's, so every experiment
// resumes, stops and fails the same way.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "core/distributed.h"
#include "core/run_dir.h"

namespace mvrl {

class CheckpointReader;
class CheckpointWriter;
class ScalarWriter;

// Wall-clock time of a run across its sessions: the seconds before the
// checkpoint it resumed from, plus this session's.
class RunClock {
 public:
  RunClock() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const { return before_ + session_seconds(); }
  double session_seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void set_before(double seconds) { before_ = seconds; }

 private:
  std::chrono::steady_clock::time_point start_;
  double before_ = 0;
};

// One run as the loop drives it. Its state must be complete between calls
// (a checkpoint may follow any of them), and save/load must cover all of it
// but torch's generator, the scalars position and the wall time, which the
// loop saves itself.
class RunJob {
 public:
  virtual ~RunJob() = default;
  // Units of work done (interactions, iterations, updates): the progress
  // bar's, the checkpoint schedule's and the checkpoint file name's count.
  virtual int64_t progress() const = 0;
  // Nothing left to train: the budget is spent (or the task solved).
  virtual bool finished() const = 0;
  // One whole iteration; may throw NonFiniteLoss (core/errors.h).
  virtual void advance(ScalarWriter& log) = 0;
  virtual bool evaluation_due() const { return false; }
  // Writes the evaluation's rows; returns false, writing none, when a stop
  // interrupted it (the resumed run evaluates again).
  virtual bool evaluate(ScalarWriter& /*log*/, const RunClock& /*clock*/) { return true; }
  // Appended to the progress line after each iteration or evaluation.
  virtual std::string progress_note() const { return ""; }
  // A line for the log on how it computes (PPO: which update path).
  virtual std::string description() const { return ""; }
  // The progress line's last words when the loop ends without a stop or failure.
  virtual std::string finish_note() const { return "done"; }
  virtual void save(CheckpointWriter& ckpt) = 0;
  virtual void load(CheckpointReader& ckpt) = 0;
};

struct RunLoopOptions {
  std::string dir;            // the run's directory (core/run_dir.h)
  bool resume = false;        // continue from the newest readable checkpoint in dir
  std::string kind;           // the checkpoints' kind ("policy_learning", ...)
  nlohmann::json config;      // the run's config.json, written when it starts fresh (null: none)
  std::string label;          // the progress line's name
  int64_t total = 0;          // progress() at the end, for the progress line
  std::string unit = "steps";
  // Periodic checkpoints (core/resume.h); `checkpoints` false: none at all
  // (methods that cannot save their state; such runs cannot resume).
  bool checkpoints = true;
  int64_t checkpoint_every = 0;
  double checkpoint_minutes = 10;
  size_t keep_checkpoints = 2;
  // Data-parallel training: every rank runs this loop over its own job and
  // directory (rank r > 0: its shard of the state). The ranks agree on each
  // stop and each checkpoint (rank 0's schedule decides), so their
  // checkpoints are of the same steps, and check on resume that they
  // resumed from the same one. Null: a process of its own.
  std::shared_ptr<DataParallelGroup> group;
};

struct RunLoopResult {
  enum class Status { kDone, kStopped, kFailed };
  Status status = Status::kDone;
  std::string error;            // kFailed: the non-finite loss's message
  std::string last_checkpoint;  // "" when none was written or loaded
  int64_t resumed_from = 0;     // progress() when this session began
  double eval_seconds = 0;      // this session's time in evaluate()
};

class RunLoop {
 public:
  // `make` builds the job afresh; it is called once, and again before each
  // retry when a checkpoint fails to load half-way.
  RunLoop(RunLoopOptions options, std::function<std::unique_ptr<RunJob>()> make);
  ~RunLoop();
  RunLoop(const RunLoop&) = delete;
  RunLoop& operator=(const RunLoop&) = delete;

  // Trains until the job is finished, a stop is requested or a loss is not
  // finite. Ends with a checkpoint, except after a failure (the state then
  // is mid-update; the last good checkpoint stays).
  RunLoopResult run();

  RunJob& job() { return *job_; }
  const RunClock& clock() const { return clock_; }
  // The run's directory (created by the constructor).
  const RunDir& run_dir() const { return run_; }

 private:
  void checkpoint();

  RunLoopOptions options_;
  RunDir run_;
  std::function<std::unique_ptr<RunJob>()> make_;
  std::unique_ptr<RunJob> job_;
  std::unique_ptr<ScalarWriter> log_;
  RunClock clock_;
  std::string last_checkpoint_;
};

}  // namespace mvrl
