#include "core/run_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <vector>

namespace mvrl {

namespace fs = std::filesystem;

namespace {

std::string errno_text() { return std::strerror(errno); }

void write_all(int fd, const char* data, size_t size, const std::string& file) {
  size_t off = 0;
  while (off < size) {
    const ssize_t n = ::write(fd, data + off, size - off);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw std::runtime_error(file + ": write failed: " + errno_text());
    off += static_cast<size_t>(n);
  }
}

// NAME.tmp.PID, as write_atomic_with names its temporary files.
bool is_temp_name(const std::string& f) {
  const size_t p = f.rfind(".tmp.");
  if (p == std::string::npos || p == 0 || p + 5 >= f.size()) return false;
  for (size_t i = p + 5; i < f.size(); ++i)
    if (f[i] < '0' || f[i] > '9') return false;
  return true;
}

}  // namespace

RunDir::RunDir(std::string root) : root_(std::move(root)) {
  make_dirs(root_);
  make_dirs(checkpoints_dir());
  make_dirs(plots_dir());
}

RunDirLock::RunDirLock(const std::string& root) {
  make_dirs(root);
  const std::string file = root + "/.lock";
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error(file + ": cannot open lock file: " + errno_text());
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char pid[32] = {0};
    (void)!::pread(fd_, pid, sizeof pid - 1, 0);
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK)
      throw std::runtime_error(root + ": run directory in use by another process" +
                               (pid[0] ? " (pid " + std::string(pid) + ")" : std::string()) +
                               "; wait for it to finish or stop it first");
    throw std::runtime_error(file + ": cannot lock: " + std::strerror(err));
  }
  const std::string me = std::to_string(::getpid());
  if (::ftruncate(fd_, 0) == 0) (void)!::pwrite(fd_, me.data(), me.size(), 0);
}

RunDirLock::~RunDirLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

void remove_stale_temp_files(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (!it->is_regular_file(ec) || !is_temp_name(it->path().filename().string())) continue;
    std::error_code rm;
    if (fs::remove(it->path(), rm)) std::fprintf(stderr, "removed %s (left by a killed write)\n", it->path().c_str());
  }
}

std::unique_ptr<RunDirLock> open_run_dir(const std::string& root, bool resume, bool overwrite) {
  if (resume && !fs::is_directory(root)) throw std::invalid_argument("--resume " + root + ": no such run directory");
  auto lock = std::make_unique<RunDirLock>(root);
  if (!resume) {
    std::vector<fs::path> entries;
    for (const auto& e : fs::directory_iterator(root))
      if (e.path().filename() != ".lock") entries.push_back(e.path());
    if (!entries.empty()) {
      if (!overwrite)
        throw std::invalid_argument(root + ": run directory is not empty (it holds " +
                                    entries.front().filename().string() +
                                    (entries.size() > 1 ? " and " + std::to_string(entries.size() - 1) + " more" : "") +
                                    "); continue that run with --resume " + root + ", replace it with --overwrite, or "
                                    "choose another --out");
      if (!fs::exists(fs::path(root) / "config.json"))
        throw std::invalid_argument(root + ": --overwrite empties only a previous run's directory, and this one has "
                                           "no config.json; choose another --out");
      for (const auto& p : entries) fs::remove_all(p);
    }
  }
  remove_stale_temp_files(root);
  return lock;
}

bool path_exists(const std::string& path) { return fs::exists(path); }

void make_dirs(const std::string& path) {
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec) throw std::runtime_error(path + ": cannot create directory: " + ec.message());
}

void fsync_parent_dir(const std::string& file) {
  std::string dir = fs::path(file).parent_path().string();
  if (dir.empty()) dir = ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(dir + ": cannot open directory to sync it: " + errno_text());
  // Some filesystems cannot fsync a directory (EINVAL); that is no failure of ours.
  if (::fsync(fd) != 0 && errno != EINVAL) {
    const std::string err = errno_text();
    ::close(fd);
    throw std::runtime_error(dir + ": fsync of the directory failed: " + err);
  }
  ::close(fd);
}

void write_atomic_with(const std::string& file, const std::function<void(int fd, const std::string& tmp)>& fill) {
  const std::string tmp = file + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(tmp + ": cannot open for writing: " + errno_text());
  try {
    fill(fd, tmp);
    if (::fsync(fd) != 0) throw std::runtime_error(tmp + ": fsync failed: " + errno_text());
  } catch (...) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  if (::close(fd) != 0) {
    const std::string err = errno_text();
    ::unlink(tmp.c_str());
    throw std::runtime_error(tmp + ": close failed: " + err);
  }
  if (::rename(tmp.c_str(), file.c_str()) != 0) {
    const std::string err = errno_text();
    ::unlink(tmp.c_str());
    throw std::runtime_error(file + ": rename failed: " + err);
  }
  fsync_parent_dir(file);
}

void write_file_atomic(const std::string& file, const std::string& text) {
  write_atomic_with(file, [&](int fd, const std::string& tmp) { write_all(fd, text.data(), text.size(), tmp); });
}

void write_json_atomic(const std::string& file, const nlohmann::json& value) {
  write_file_atomic(file, value.dump(2) + "\n");
}

}  // namespace mvrl
