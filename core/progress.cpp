#include "core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace mvrl {

namespace {
thread_local Progress* active_progress = nullptr;
thread_local int64_t work_after = 0;  // Progress::set_work_after
}

Progress::Progress(std::string label, int64_t total, std::string unit, int64_t start)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      start_done_(start),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_(start_ - std::chrono::hours(1)),
      last_done_(start),
      outer_(active_progress) {
  active_progress = this;
}

Progress::~Progress() {
  if (active_progress == this) active_progress = outer_;
  if (!finished_ && tty_ && printed_) std::fputc('\n', stderr);
}

void Progress::report_activity(const std::string& what) {
  if (active_progress != nullptr && !active_progress->finished_)
    active_progress->update(active_progress->last_done_, what);
}

std::string Progress::format_duration(double s) {
  if (!(s >= 0) || s > 1e7) return "?";
  const long t = static_cast<long>(s + 0.5);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

void Progress::update(int64_t done, const std::string& extra) {
  last_done_ = done;
  const auto now = std::chrono::steady_clock::now();
  const auto interval = tty_ ? std::chrono::milliseconds(100) : std::chrono::milliseconds(5000);
  if (now - last_ < interval) return;
  last_ = now;
  print(done, extra, false);
}

void Progress::finish(const std::string& extra, bool complete) {
  if (finished_) return;
  finished_ = true;
  print(!complete || last_done_ > total_ ? last_done_ : total_, extra, true);
}

void Progress::set_work_after(int64_t units) { work_after = std::max<int64_t>(0, units); }

void Progress::print(int64_t done, const std::string& extra, bool final) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? std::max<int64_t>(0, done - start_done_) / elapsed : 0.0;
  const double pct = total_ > 0 ? 100.0 * done / total_ : 0.0;
  const double eta = rate > 0 ? (total_ - done) / rate : -1.0;
  // Slow units (Pong model iterations take seconds each) read better as
  // seconds per unit than as "0 units/s".
  char speed[64];
  if (rate > 0 && rate < 1)
    std::snprintf(speed, sizeof speed, "%.1f s/%s", 1.0 / rate, unit_.c_str());
  else
    std::snprintf(speed, sizeof speed, rate < 10 ? "%.1f %s/s" : "%.0f %s/s", rate, unit_.c_str());
  std::string when = format_duration(final ? elapsed : eta);
  if (!final && outer_ == nullptr && work_after > 0 && rate > 0)
    when += ", all runs " + format_duration(eta + static_cast<double>(work_after) / rate);
  char line[600];
  std::snprintf(line, sizeof line, "%s %5.1f%% %lld/%lld %s | %s | %s %s%s%s",
                label_.c_str(), pct, static_cast<long long>(done), static_cast<long long>(total_),
                unit_.c_str(), speed, final ? "took" : "ETA", when.c_str(), extra.empty() ? "" : " | ",
                extra.c_str());
  printed_ = true;
  if (tty_)
    std::fprintf(stderr, "\r\033[K%s%s", line, final ? "\n" : "");
  else
    std::fprintf(stderr, "%s\n", line);
  std::fflush(stderr);
}

}  // namespace mvrl
