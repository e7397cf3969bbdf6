// TensorBoard-style scalar log: a CSV with header `wall_time,step,tag,value`,
// one row per scalar. Each row goes to the file with a single write(2), so a
// process killed at any moment leaves a file whose every complete line is a
// valid row; read_scalars() ignores a trailing partial line.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace mvrl {

struct ScalarRow {
  double wall_time = 0.0;  // seconds since the Unix epoch
  int64_t step = 0;
  std::string tag;
  double value = 0.0;
};

class ScalarWriter {
 public:
  // append = true continues an existing file (resume); otherwise it is replaced.
  explicit ScalarWriter(const std::string& file, bool append = false);
  ~ScalarWriter();
  ScalarWriter(const ScalarWriter&) = delete;
  ScalarWriter& operator=(const ScalarWriter&) = delete;

  void write(int64_t step, const std::string& tag, double value);
  const std::string& file() const { return file_; }
  // The file's size so far: a checkpoint records it, and a resumed run cuts
  // the log back to it (truncate_scalars_bytes, core/resume.h).
  int64_t bytes() const { return bytes_; }

 private:
  std::string file_;
  int fd_ = -1;
  int64_t bytes_ = 0;
};

// Rows of a scalars.csv. A missing header, a malformed complete line or an
// unreadable file throws std::runtime_error naming the file and line.
std::vector<ScalarRow> read_scalars(const std::string& file);

}  // namespace mvrl
