#include "envs/pong/dataset.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace mvrl::pong {

namespace {

constexpr char kFileMagic[8] = {'M', 'V', 'R', 'L', 'P', 'D', 'S', '\0'};
constexpr char kEpisodeMagic[4] = {'E', 'P', 'I', 'S'};
constexpr char kEndMagic[4] = {'E', 'N', 'D', '!'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 32, kChunkHeaderBytes = 32;
constexpr uint32_t kTerminated = 1, kTruncated = 2;

uint64_t fnv1a(const uint8_t* p, size_t n, uint64_t h = 1469598103934665603ULL) {
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ULL;
  return h;
}

template <typename T>
void store(uint8_t* at, T v) {
  std::memcpy(at, &v, sizeof v);  // the formats assume a little-endian host, as every target of mvrl is
}

template <typename T>
T load(const uint8_t* at) {
  T v;
  std::memcpy(&v, at, sizeof v);
  return v;
}

}  // namespace

uint8_t quantize(float x) {
  const float c = x < 0 ? 0.0f : (x > 1 ? 1.0f : x);
  return static_cast<uint8_t>(std::lround(c * 255.0f));
}

DatasetWriter::DatasetWriter(const std::string& file, int height, int width, int num_actions)
    : file_(file), height_(height), width_(width), num_actions_(num_actions) {
  if (height <= 0 || width <= 0 || num_actions <= 0 || num_actions > 256)
    throw std::invalid_argument("dataset " + file + ": bad frame size or action count");
  f_ = std::fopen(file.c_str(), "wb");
  if (!f_) throw std::runtime_error("dataset " + file + ": cannot create: " + std::strerror(errno));
  uint8_t h[kHeaderBytes] = {};
  std::memcpy(h, kFileMagic, 8);
  store<uint32_t>(h + 8, kVersion);
  store<uint32_t>(h + 12, static_cast<uint32_t>(height));
  store<uint32_t>(h + 16, static_cast<uint32_t>(width));
  store<uint32_t>(h + 20, static_cast<uint32_t>(num_actions));
  put(h, sizeof h);
  if (std::fflush(f_) != 0) throw std::runtime_error("dataset " + file_ + ": write failed: " + std::strerror(errno));
}

DatasetWriter::~DatasetWriter() {
  if (f_) std::fclose(f_);
}

void DatasetWriter::put(const void* data, size_t n) {
  if (std::fwrite(data, 1, n, f_) != n)
    throw std::runtime_error("dataset " + file_ + ": write failed: " + std::strerror(errno));
  bytes_ += static_cast<int64_t>(n);
}

void DatasetWriter::write(const Episode& e) {
  if (!f_) throw std::logic_error("dataset " + file_ + ": write after close");
  const int64_t fs = static_cast<int64_t>(height_) * width_;
  const int64_t n = e.num_frames(fs);
  if (n < 1 || static_cast<int64_t>(e.frames.size()) != n * fs || static_cast<int64_t>(e.actions.size()) != n - 1 ||
      static_cast<int64_t>(e.rewards.size()) != n - 1)
    throw std::invalid_argument("dataset " + file_ + ": an episode of " + std::to_string(n) +
                                " frames needs one action and reward fewer, got " + std::to_string(e.actions.size()) +
                                " and " + std::to_string(e.rewards.size()));
  for (uint8_t a : e.actions)
    if (a >= num_actions_)
      throw std::invalid_argument("dataset " + file_ + ": action " + std::to_string(a) + " out of range");
  uint64_t sum = fnv1a(e.frames.data(), e.frames.size());
  sum = fnv1a(e.actions.data(), e.actions.size(), sum);
  sum = fnv1a(reinterpret_cast<const uint8_t*>(e.rewards.data()), e.rewards.size(), sum);
  uint8_t h[kChunkHeaderBytes] = {};
  std::memcpy(h, kEpisodeMagic, 4);
  store<uint32_t>(h + 4, static_cast<uint32_t>(n));
  store<uint64_t>(h + 8, static_cast<uint64_t>(episodes_));
  store<uint32_t>(h + 16, (e.terminated ? kTerminated : 0) | (e.truncated ? kTruncated : 0));
  store<uint64_t>(h + 24, sum);
  put(h, sizeof h);
  put(e.frames.data(), e.frames.size());
  put(e.actions.data(), e.actions.size());
  put(e.rewards.data(), e.rewards.size());
  if (std::fflush(f_) != 0) throw std::runtime_error("dataset " + file_ + ": write failed: " + std::strerror(errno));
  ++episodes_;
  frames_ += n;
}

void DatasetWriter::close() {
  if (!f_) return;
  uint8_t h[kChunkHeaderBytes] = {};
  std::memcpy(h, kEndMagic, 4);
  put(h, sizeof h);
  const bool ok = std::fclose(f_) == 0;
  f_ = nullptr;
  if (!ok) throw std::runtime_error("dataset " + file_ + ": close failed: " + std::strerror(errno));
}

DatasetReader::DatasetReader(const std::string& file, Options o) : file_(file) {
  auto fail = [&](const std::string& what) { throw std::runtime_error("dataset " + file + ": " + what); };
  const int fd = ::open(file.c_str(), O_RDONLY);
  if (fd < 0) fail(std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    fail(std::string("cannot stat: ") + std::strerror(errno));
  }
  size_ = static_cast<size_t>(st.st_size);
  if (size_ > 0) {
    void* m = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (m == MAP_FAILED) {
      ::close(fd);
      fail(std::string("cannot map: ") + std::strerror(errno));
    }
    map_ = static_cast<const uint8_t*>(m);
  }
  ::close(fd);
  try {
    if (size_ >= 8 && std::memcmp(map_, kFileMagic, 8) != 0)
      fail("not an mvrl Pong dataset (bad magic; expected a file written by mvrl_pong_collect)");
    if (size_ < kHeaderBytes)
      fail("truncated: " + std::to_string(size_) + " bytes, shorter than the 32-byte header");
    const uint32_t version = load<uint32_t>(map_ + 8);
    if (version != kVersion) fail("format version " + std::to_string(version) + ", this build reads version 1");
    height_ = static_cast<int>(load<uint32_t>(map_ + 12));
    width_ = static_cast<int>(load<uint32_t>(map_ + 16));
    num_actions_ = static_cast<int>(load<uint32_t>(map_ + 20));
    if (height_ <= 0 || width_ <= 0 || height_ > 4096 || width_ > 4096 || num_actions_ <= 0 || num_actions_ > 256)
      fail("corrupt header (frame " + std::to_string(height_) + "x" + std::to_string(width_) + ", " +
           std::to_string(num_actions_) + " actions)");
    const size_t fs = static_cast<size_t>(frame_size());
    size_t at = kHeaderBytes;
    while (at < size_) {
      const std::string where = "episode " + std::to_string(episodes_.size()) + " at byte " + std::to_string(at);
      auto partial = [&](const std::string& what) {
        if (!o.allow_partial_tail)
          fail("truncated: " + where + " " + what + " (a killed collector? the " + std::to_string(episodes_.size()) +
               " episodes before it are complete)");
        ignored_tail_ = static_cast<int64_t>(size_ - at);
      };
      if (size_ - at < kChunkHeaderBytes) {
        partial("has an incomplete header");
        break;
      }
      const uint8_t* h = map_ + at;
      if (std::memcmp(h, kEndMagic, 4) == 0) {
        complete_ = true;
        if (at + kChunkHeaderBytes != size_) fail("data after the end marker at byte " + std::to_string(at));
        break;
      }
      if (std::memcmp(h, kEpisodeMagic, 4) != 0) fail("corrupt: no chunk header at byte " + std::to_string(at));
      EpisodeView e;
      e.num_frames = load<uint32_t>(h + 4);
      e.number = load<uint64_t>(h + 8);
      const uint32_t flags = load<uint32_t>(h + 16);
      e.terminated = (flags & kTerminated) != 0;
      e.truncated = (flags & kTruncated) != 0;
      if (e.num_frames < 1) fail("corrupt: " + where + " has no frames");
      const size_t payload = static_cast<size_t>(e.num_frames) * fs + 2 * static_cast<size_t>(e.num_frames - 1);
      if (size_ - at - kChunkHeaderBytes < payload) {
        partial("needs " + std::to_string(payload) + " bytes of data, the file has " +
                std::to_string(size_ - at - kChunkHeaderBytes));
        break;
      }
      e.frames = h + kChunkHeaderBytes;
      e.actions = e.frames + static_cast<size_t>(e.num_frames) * fs;
      e.rewards = reinterpret_cast<const int8_t*>(e.actions + (e.num_frames - 1));
      if (o.verify_checksums && fnv1a(e.frames, payload) != load<uint64_t>(h + 24))
        fail("corrupt: " + where + " fails its checksum");
      for (int64_t t = 0; t + 1 < e.num_frames; ++t)
        if (e.actions[t] >= num_actions_) fail("corrupt: " + where + " has action " + std::to_string(e.actions[t]));
      episodes_.push_back(e);
      num_frames_ += e.num_frames;
      at += kChunkHeaderBytes + payload;
    }
  } catch (...) {
    if (map_) ::munmap(const_cast<uint8_t*>(map_), size_);
    throw;
  }
}

DatasetReader::~DatasetReader() {
  if (map_) ::munmap(const_cast<uint8_t*>(map_), size_);
}

}  // namespace mvrl::pong
