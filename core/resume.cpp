#include "core/resume.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <utility>
#include <vector>

#include "core/run_dir.h"
#include "core/scalars.h"

namespace mvrl {

namespace fs = std::filesystem;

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

void keep_last_checkpoints(const std::string& dir, size_t keep) {
  std::vector<std::pair<long long, fs::path>> all;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("ckpt_", 0) == 0 && f.size() > 8 && f.substr(f.size() - 3) == ".pt")
      all.push_back({std::stoll(f.substr(5, f.size() - 8)), e.path()});
  }
  std::sort(all.begin(), all.end());
  for (size_t i = 0; i + keep < all.size(); ++i) fs::remove(all[i].second);
}

}  // namespace mvrl
