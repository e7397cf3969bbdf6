#include "core/scalars.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace mvrl {

namespace {

constexpr const char* kHeader = "wall_time,step,tag,value\n";

void write_all(int fd, const std::string& s, const std::string& file) {
  size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = ::write(fd, s.data() + off, s.size() - off);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(file + ": write failed: " + std::strerror(errno));
    }
    off += static_cast<size_t>(n);
  }
}

}  // namespace

ScalarWriter::ScalarWriter(const std::string& file, bool append) : file_(file) {
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | (append ? O_APPEND : O_TRUNC);
  fd_ = ::open(file.c_str(), flags, 0644);
  if (fd_ < 0) throw std::runtime_error(file + ": cannot open for writing: " + std::strerror(errno));
  const off_t size = ::lseek(fd_, 0, SEEK_END);
  if (size < 0) throw std::runtime_error(file + ": cannot seek: " + std::strerror(errno));
  bytes_ = static_cast<int64_t>(size);
  if (size == 0) {
    write_all(fd_, kHeader, file_);
    bytes_ = static_cast<int64_t>(std::strlen(kHeader));
  }
}

ScalarWriter::~ScalarWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void ScalarWriter::write(int64_t step, const std::string& tag, double value) {
  if (tag.find_first_of(",\n\"") != std::string::npos)
    throw std::invalid_argument("scalar tag \"" + tag + "\" must not contain commas, quotes or newlines");
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  char buf[512];
  const int n = std::snprintf(buf, sizeof buf, "%.3f,%lld,%s,%.9g\n", now,
                              static_cast<long long>(step), tag.c_str(), value);
  if (n < 0 || n >= static_cast<int>(sizeof buf))
    throw std::invalid_argument("scalar tag \"" + tag + "\" is too long");
  // One write per row: a kill between rows never leaves half a row behind,
  // and the kernel has the row as soon as write() returns.
  write_all(fd_, std::string(buf, static_cast<size_t>(n)), file_);
  bytes_ += n;
}

std::vector<ScalarRow> read_scalars(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file + ": cannot open scalars file");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  std::vector<ScalarRow> rows;
  size_t pos = 0;
  int line_no = 0;
  while (pos < text.size()) {
    const size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) break;  // partial last line from a killed writer
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (line_no == 1) {
      if (line + "\n" != kHeader)
        throw std::runtime_error(file + ":1: not a scalars file (expected header wall_time,step,tag,value)");
      continue;
    }
    if (line.empty()) continue;
    ScalarRow r;
    const size_t c1 = line.find(','), c2 = line.find(',', c1 + 1), c3 = line.rfind(',');
    if (c1 == std::string::npos || c2 == std::string::npos || c3 <= c2)
      throw std::runtime_error(file + ":" + std::to_string(line_no) + ": malformed row: " + line);
    try {
      r.wall_time = std::stod(line.substr(0, c1));
      r.step = std::stoll(line.substr(c1 + 1, c2 - c1 - 1));
      r.tag = line.substr(c2 + 1, c3 - c2 - 1);
      const std::string v = line.substr(c3 + 1);
      r.value = (v == "nan" || v == "-nan") ? NAN : std::stod(v);
    } catch (const std::exception&) {
      throw std::runtime_error(file + ":" + std::to_string(line_no) + ": malformed row: " + line);
    }
    rows.push_back(std::move(r));
  }
  if (line_no == 0) throw std::runtime_error(file + ": empty scalars file (no header)");
  return rows;
}

}  // namespace mvrl
