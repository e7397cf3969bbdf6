#include "core/worker_pool.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "core/progress.h"
#include "core/signals.h"

extern char** environ;

namespace mvrl {

std::string WorkerOutcome::describe() const {
  if (!started) return "not started";
  if (signal != 0) return "killed by signal " + std::to_string(signal) + " (" + strsignal(signal) + ")";
  return "exit " + std::to_string(exit_code);
}

void stop_with_parent() {
  const pid_t parent = getppid();
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent || parent == 1) request_stop();  // the parent is already gone
}

std::string self_executable() {
  std::vector<char> buf(4096);
  const ssize_t n = readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  if (n <= 0) throw std::runtime_error(std::string("cannot find this executable (/proc/self/exe): ") + std::strerror(errno));
  return std::string(buf.data(), static_cast<size_t>(n));
}

std::string last_line_of(const std::string& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) return "";
  const std::streamoff size = in.tellg();
  const std::streamoff from = size > 4096 ? size - 4096 : 0;
  in.seekg(from);
  std::string tail(static_cast<size_t>(size - from), '\0');
  in.read(tail.data(), static_cast<std::streamsize>(tail.size()));
  size_t end = tail.find_last_not_of("\r\n \t");
  if (end == std::string::npos) return "";
  const size_t begin = tail.find_last_of("\r\n", end);
  return tail.substr(begin == std::string::npos ? 0 : begin + 1, end - (begin == std::string::npos ? 0 : begin + 1) + 1);
}

namespace {

// posix_spawn, not fork + exec: this process has threads (torch's, OpenMP's)
// and their fork handlers can deadlock a forked child before it execs.
// The child gets its own process group and its output in `log_file`.
pid_t spawn(const WorkerTask& task) {
  if (task.args.empty()) throw std::invalid_argument("worker " + task.label + ": no command");
  std::vector<char*> argv;
  for (const auto& a : task.args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawnattr_t attr;
  posix_spawn_file_actions_init(&files);
  posix_spawnattr_init(&attr);
  posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, task.log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&files, STDOUT_FILENO, STDERR_FILENO);
  posix_spawnattr_setpgroup(&attr, 0);
  // The child starts with default handlers and nothing blocked, whatever this process has.
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &files, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) throw std::runtime_error("worker " + task.label + ": cannot start " + task.args[0] + ": " + std::strerror(rc));
  return pid;
}

}  // namespace

std::vector<WorkerOutcome> run_workers(const std::vector<WorkerTask>& tasks, int jobs, const WorkerEvents& events) {
  if (jobs < 1) throw std::invalid_argument("--jobs: expected at least 1, got " + std::to_string(jobs));
  std::vector<WorkerOutcome> out(tasks.size());
  std::vector<std::pair<pid_t, size_t>> running;
  size_t next = 0;
  bool forwarded = false;
  using clock = std::chrono::steady_clock;
  auto last_poll = clock::now();
  while (next < tasks.size() || !running.empty()) {
    while (!stop_requested() && next < tasks.size() && static_cast<int>(running.size()) < jobs) {
      running.push_back({spawn(tasks[next]), next});
      out[next].started = true;
      if (events.started) events.started(next);
      ++next;
    }
    if (stop_requested() && !forwarded) {
      for (const auto& [pid, i] : running) kill(pid, SIGTERM);
      forwarded = true;
    }
    if (stop_requested() && running.empty()) break;  // the rest never started
    for (size_t k = 0; k < running.size();) {
      int status = 0;
      const pid_t r = waitpid(running[k].first, &status, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) {
        ++k;
        continue;
      }
      WorkerOutcome& o = out[running[k].second];
      if (r > 0 && WIFSIGNALED(status)) o.signal = WTERMSIG(status);
      else if (r > 0) o.exit_code = WEXITSTATUS(status);
      if (events.finished) events.finished(running[k].second, o);
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
    }
    if (events.poll && !running.empty() &&
        std::chrono::duration<double>(clock::now() - last_poll).count() >= events.poll_seconds) {
      std::vector<size_t> ids;
      for (const auto& p : running) ids.push_back(p.second);
      events.poll(ids);
      last_poll = clock::now();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return out;
}

double jobs_eta_seconds(const std::vector<double>& finished_seconds, const std::vector<double>& running_elapsed,
                        size_t queued, int parallel) {
  if (finished_seconds.empty()) return -1;
  double mean = 0;
  for (double d : finished_seconds) mean += d / static_cast<double>(finished_seconds.size());
  // When each slot is next free; the queued runs take the earliest one.
  std::vector<double> slots;
  for (double e : running_elapsed) slots.push_back(std::max(0.0, mean - e));
  while (slots.size() < static_cast<size_t>(std::max(1, parallel))) slots.push_back(0.0);
  for (size_t q = 0; q < queued; ++q) *std::min_element(slots.begin(), slots.end()) += mean;
  return *std::max_element(slots.begin(), slots.end());
}

int run_experiment_jobs(const std::vector<WorkerTask>& tasks, int jobs, int threads_per_job, const std::string& root) {
  if (tasks.empty()) return 0;
  const unsigned cores = std::thread::hardware_concurrency();
  const int parallel = std::min<int>(jobs, static_cast<int>(tasks.size()));
  if (cores > 0 && static_cast<unsigned>(parallel * threads_per_job) > cores)
    std::fprintf(stderr, "warning: --jobs %d x threads %d = %d threads on %u cores: the runs will slow each other "
                 "(set \"threads\" to %u or fewer)\n", parallel, threads_per_job, parallel * threads_per_job, cores,
                 std::max(1u, cores / static_cast<unsigned>(parallel)));
  std::fprintf(stderr, "%zu run(s), %d at a time; each run's output is in its worker.log\n", tasks.size(), parallel);
  size_t done = 0;
  using clock = std::chrono::steady_clock;
  std::vector<clock::time_point> started_at(tasks.size());
  std::vector<double> finished_seconds;  // of the runs that finished their work (this session)
  WorkerEvents events;
  events.started = [&](size_t i) {
    started_at[i] = clock::now();
    std::fprintf(stderr, "[jobs] started %s (%s)\n", tasks[i].label.c_str(), tasks[i].log_file.c_str());
  };
  events.finished = [&](size_t i, const WorkerOutcome& o) {
    ++done;
    if (o.ok()) finished_seconds.push_back(std::chrono::duration<double>(clock::now() - started_at[i]).count());
    std::string what = o.describe();
    if (o.exit_code == 130) what = "stopped, checkpoint written";
    else if (o.signal == SIGTERM && stop_requested()) what = "stopped while starting (nothing to keep)";
    else if (!o.ok()) what += "; last line of its log: " + last_line_of(tasks[i].log_file);
    std::fprintf(stderr, "[jobs %zu/%zu] %s: %s\n", done, tasks.size(), tasks[i].label.c_str(), what.c_str());
  };
  events.poll = [&](const std::vector<size_t>& running) {
    std::vector<double> elapsed;
    for (size_t i : running) {
      elapsed.push_back(std::chrono::duration<double>(clock::now() - started_at[i]).count());
      std::fprintf(stderr, "[jobs] %s: %s\n", tasks[i].label.c_str(), last_line_of(tasks[i].log_file).c_str());
    }
    // A resumed experiment counts only what is left: the runs of this session.
    // After a stop request no queued run starts.
    const size_t queued = stop_requested() ? 0 : tasks.size() - done - running.size();
    const double eta = jobs_eta_seconds(finished_seconds, elapsed, queued, parallel);
    std::fprintf(stderr, "[jobs %zu/%zu done] the experiment's ETA %s\n", done, tasks.size(),
                 eta < 0 ? "? (no run finished yet; each run's own ETA is on its line)"
                         : (Progress::format_duration(eta) + " (from the mean of " +
                            std::to_string(finished_seconds.size()) + " finished run(s))").c_str());
  };
  const std::vector<WorkerOutcome> outcomes = run_workers(tasks, jobs, events);
  int stopped = 0, broken = 0;
  for (const auto& o : outcomes) {
    if (!o.started || o.exit_code == 130 || o.signal == SIGTERM) ++stopped;
    else if (!o.ok()) ++broken;
  }
  if (broken > 0) {
    std::fprintf(stderr, "%d run(s) ended with an error (see their worker.log); the others are kept: continue with "
                 "--resume %s --jobs %d\n", broken, root.c_str(), jobs);
    return 1;
  }
  if (stopped > 0) {
    std::fprintf(stderr, "stopped (%d run(s) not finished); continue with: --resume %s --jobs %d\n", stopped,
                 root.c_str(), jobs);
    return 130;
  }
  return 0;
}

}  // namespace mvrl
