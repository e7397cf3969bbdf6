#include "core/resume.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "core/run_dir.h"
#include "core/scalars.h"

namespace mvrl {

namespace fs = std::filesystem;

std::vector<std::pair<int64_t, std::string>> list_checkpoints(const std::string& dir) {
  std::vector<std::pair<int64_t, std::string>> all;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return all;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string f = e.path().filename().string();
    if (f.size() < 9 || f.compare(0, 5, "ckpt_") != 0 || f.compare(f.size() - 3, 3, ".pt") != 0) continue;
    const std::string digits = f.substr(5, f.size() - 8);
    if (digits.empty() || digits.size() > 18 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    all.push_back({std::stoll(digits), e.path().string()});
  }
  std::sort(all.begin(), all.end());
  return all;
}

std::string resume_from_newest(const std::string& dir,
                               const std::function<void(const std::string& file, int attempt)>& load) {
  const auto all = list_checkpoints(dir);
  std::string errors;
  int attempt = 0;
  for (auto it = all.rbegin(); it != all.rend(); ++it, ++attempt) {
    try {
      load(it->second, attempt);
      if (attempt > 0) std::fprintf(stderr, "resuming from the older checkpoint %s\n", it->second.c_str());
      return it->second;
    } catch (const std::exception& e) {
      const auto next = std::next(it);
      std::fprintf(stderr, "cannot resume from %s: %s; %s\n", it->second.c_str(), e.what(),
                   next == all.rend() ? "no older checkpoint" : ("trying " + next->second).c_str());
      errors += std::string(errors.empty() ? "" : "; ") + e.what();
    }
  }
  if (!all.empty()) throw std::runtime_error(dir + ": no checkpoint can be read (" + errors + ")");
  return "";
}

void truncate_scalars(const std::string& file, int64_t step) {
  if (!fs::exists(file)) return;
  std::string text = "wall_time,step,tag,value\n";
  char buf[600];
  for (const auto& r : read_scalars(file)) {
    if (r.step > step) continue;
    std::snprintf(buf, sizeof buf, "%.3f,%lld,%s,%.9g\n", r.wall_time, static_cast<long long>(r.step),
                  r.tag.c_str(), r.value);
    text += buf;
  }
  write_file_atomic(file, text);
}

void truncate_scalars_bytes(const std::string& file, int64_t bytes) {
  if (!fs::exists(file)) {
    std::fprintf(stderr, "warning: %s is missing; the resumed run starts a new one\n", file.c_str());
    return;
  }
  std::error_code ec;
  const auto size = fs::file_size(file, ec);
  if (ec) throw std::runtime_error(file + ": cannot read the scalars log to resume it: " + ec.message());
  if (static_cast<int64_t>(size) < bytes) {
    std::fprintf(stderr, "warning: %s has %lld bytes, %lld when the checkpoint was written (rows were lost)\n",
                 file.c_str(), static_cast<long long>(size), static_cast<long long>(bytes));
    return;
  }
  if (::truncate(file.c_str(), static_cast<off_t>(bytes)) != 0)
    throw std::runtime_error(file + ": cannot truncate: " + std::strerror(errno));
}

void keep_last_checkpoints(const std::string& dir, size_t keep) {
  const auto all = list_checkpoints(dir);
  for (size_t i = 0; i + keep < all.size(); ++i) fs::remove(all[i].second);
}

CheckpointSchedule::CheckpointSchedule(int64_t every, double minutes, int64_t start)
    : every_(every), minutes_(minutes), last_(start), last_time_(std::chrono::steady_clock::now()) {}

bool CheckpointSchedule::due(int64_t progress) const {
  if (progress <= last_) return false;
  if (every_ > 0 && progress - last_ >= every_) return true;
  return minutes_ > 0 &&
         std::chrono::duration<double>(std::chrono::steady_clock::now() - last_time_).count() >= 60.0 * minutes_;
}

void CheckpointSchedule::written(int64_t progress) {
  last_ = progress;
  last_time_ = std::chrono::steady_clock::now();
}

}  // namespace mvrl
