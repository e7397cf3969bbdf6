// Parallel runs on one machine (`--jobs N`): an experiment's independent runs
// (method x seed) as separate processes, at most N at a time. Separate
// processes, not threads: torch's generator, its thread pool and the stop
// flag are process-wide, and a run must draw the same numbers it draws alone.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace mvrl {

struct WorkerTask {
  std::string label;              // "ppo seed 1", for messages
  std::vector<std::string> args;  // argv of the child, argv[0] the executable
  std::string log_file;           // the child's stdout and stderr (appended)
};

struct WorkerOutcome {
  bool started = false;
  int exit_code = -1;  // the child's exit status when it exited
  int signal = 0;      // the signal that ended it, 0 when it exited
  bool ok() const { return started && signal == 0 && exit_code == 0; }
  std::string describe() const;  // "exit 0", "exit 130", "killed by signal 9", "not started"
};

struct WorkerEvents {
  std::function<void(size_t task)> started;
  std::function<void(size_t task, const WorkerOutcome&)> finished;
  // Every `poll_seconds` while children run (progress lines).
  std::function<void(const std::vector<size_t>& running)> poll;
  double poll_seconds = 30;
};

// Runs `tasks`, at most `jobs` at a time, and returns each one's outcome.
// A stop request in this process (stop_requested(): SIGINT, SIGTERM, ...)
// is passed on once to every running child as SIGTERM, so each writes its
// checkpoint and exits; no further task starts. Children run in their own process group,
// so a terminal's Ctrl-C reaches them only through this process (one
// signal each: a second would make them exit without a checkpoint).
std::vector<WorkerOutcome> run_workers(const std::vector<WorkerTask>& tasks, int jobs, const WorkerEvents& events = {});

// An experiment's --jobs: runs `tasks` (each an independent run writing its
// worker.log) with run_workers, printing one line as each starts and ends
// and every 30 s the last progress line of each running one; warns when
// jobs x threads_per_job exceeds the cores. Returns the exit code: 0 when
// every run finished, 130 when a stop left some unfinished, 1 when one
// failed; the last two say how to continue (--resume `root` --jobs N).
int run_experiment_jobs(const std::vector<WorkerTask>& tasks, int jobs, int threads_per_job, const std::string& root);

// The wall time an experiment's --jobs has left: every queued run takes the
// finished runs' mean duration, each running one what that mean leaves of it
// (at least nothing), and runs start as slots of `parallel` free up.
// Negative when no run has finished yet (nothing to estimate from).
double jobs_eta_seconds(const std::vector<double>& finished_seconds, const std::vector<double>& running_elapsed,
                        size_t queued, int parallel);

// For a child of run_workers: SIGTERM (a clean stop, with the stop handler
// installed) when the parent dies, and a stop request now if it already has.
void stop_with_parent();

// The path of the running executable (/proc/self/exe resolved).
std::string self_executable();

// The last non-empty line of a text file, splitting on '\n' and '\r' (a
// progress line); "" when the file is missing or empty.
std::string last_line_of(const std::string& file);

}  // namespace mvrl
