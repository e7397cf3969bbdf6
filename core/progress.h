// Progress for long work. On a terminal: one line, redrawn at most 10 times a
// second, with rate and ETA. Elsewhere (CI, a log file): a plain line every
// few seconds, so logs stay readable.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace mvrl {

class Progress {
 public:
  // `start`: work done before this process (a resumed run), which the rate
  // and the ETA leave out.
  Progress(std::string label, int64_t total, std::string unit = "steps", int64_t start = 0);
  ~Progress();
  // The thread's active Progress is this object's address.
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // `done` is absolute; `extra` is appended to the line ("return 23.1").
  void update(int64_t done, const std::string& extra = "");
  // The final line; `complete` false (a stopped or failed run) shows where it got to, not the total.
  void finish(const std::string& extra = "", bool complete = true);

  static std::string format_duration(double seconds);  // "1:02:03", "4:05"

  // Long work inside one unit of progress (MV-PT's random rollouts and model
  // pretraining before its first interaction is counted, say): shown on the
  // line of the Progress active on this thread (the innermost alive), with
  // the same throttle as update(), so the line moves between evaluations.
  // Nothing happens when no Progress is active.
  static void report_activity(const std::string& what);

  // Work queued after the outermost Progress's own, in its unit (an
  // experiment's runs still to come): while it is > 0 that line's ETA also
  // gives the time of all of it at the current rate ("ETA 4:40, all runs
  // 18:10"). 0 (the default) turns it off. For this thread's Progress lines.
  static void set_work_after(int64_t units);

 private:
  void print(int64_t done, const std::string& extra, bool final);

  std::string label_, unit_;
  int64_t total_, start_done_;
  bool tty_;
  bool finished_ = false;
  bool printed_ = false;  // a line is on a terminal, to be ended
  std::chrono::steady_clock::time_point start_, last_;
  int64_t last_done_ = 0;
  Progress* outer_ = nullptr;  // the Progress active before this one
};

}  // namespace mvrl
