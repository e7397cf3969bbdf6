// The on-disk dataset of Pong episodes for model learning: frames (Γo as
// uint8), actions and rewards, streamed to one file a complete episode at a
// time, so that a collector killed at any moment leaves a file readable up
// to its last complete episode.
//
// Layout (little-endian):
//   file header, 32 bytes: magic "MVRLPDS\0", uint32 version (1), uint32
//     height, uint32 width, uint32 num_actions, 8 reserved bytes.
//   chunks, one per episode of T+1 frames (T actions), each a 32-byte chunk
//     header (magic "EPIS", uint32 frames T+1, uint64 episode number,
//     uint32 flags: 1 terminated, 2 truncated, 4 reserved bytes, uint64
//     FNV-1a checksum of the payload) and the payload: (T+1) frames of
//     height x width uint8 (value round(255 x)), then T uint8 actions
//     (action t is taken at frame t), then T int8 rewards (reward t follows
//     action t).
//   an end chunk (magic "END!", zero frames) once the writer was closed.
// No torch here: readers and writers are plain files and memory maps.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace mvrl::pong {

struct Episode {
  std::vector<uint8_t> frames;  // (T+1) * height * width
  std::vector<uint8_t> actions;  // T
  std::vector<int8_t> rewards;   // T
  bool terminated = false;       // ended by the game (a side reached 21)
  bool truncated = false;        // cut by the episode length limit
  int64_t num_frames(int64_t frame_size) const { return static_cast<int64_t>(frames.size()) / frame_size; }
};

// A value in [0, 1] as stored (round(255 x)) and back.
uint8_t quantize(float x);
inline float dequantize(uint8_t q) { return static_cast<float>(q) / 255.0f; }

class DatasetWriter {
 public:
  // Creates (or replaces) `file`. Throws std::runtime_error naming the file.
  DatasetWriter(const std::string& file, int height, int width, int num_actions);
  ~DatasetWriter();  // closes the file without the end marker unless close() ran
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Appends one episode and flushes it to the OS (a kill after this returns keeps it).
  void write(const Episode& e);
  void close();  // writes the end marker

  int64_t episodes() const { return episodes_; }
  int64_t frames() const { return frames_; }
  int64_t bytes() const { return bytes_; }
  const std::string& file() const { return file_; }

 private:
  void put(const void* data, size_t n);

  std::string file_;
  std::FILE* f_ = nullptr;
  int height_, width_, num_actions_;
  int64_t episodes_ = 0, frames_ = 0, bytes_ = 0;
};

struct EpisodeView {
  int64_t num_frames = 0;  // T + 1
  uint64_t number = 0;     // as written
  bool terminated = false, truncated = false;
  const uint8_t* frames = nullptr;   // num_frames * height * width
  const uint8_t* actions = nullptr;  // num_frames - 1
  const int8_t* rewards = nullptr;   // num_frames - 1
};

class DatasetReader {
 public:
  struct Options {
    // A file that ends inside an episode (a killed collector) is read up to
    // its last complete episode; false makes that an error.
    bool allow_partial_tail = true;
    bool verify_checksums = true;  // reads every byte once at open
  };
  // Throws std::runtime_error naming the file and what is wrong: not a
  // dataset (foreign magic), an unknown version, a truncated header or
  // chunk (see allow_partial_tail), a bad checksum.
  explicit DatasetReader(const std::string& file, Options options);
  explicit DatasetReader(const std::string& file) : DatasetReader(file, Options{}) {}
  ~DatasetReader();
  DatasetReader(const DatasetReader&) = delete;
  DatasetReader& operator=(const DatasetReader&) = delete;

  int height() const { return height_; }
  int width() const { return width_; }
  int num_actions() const { return num_actions_; }
  int64_t frame_size() const { return static_cast<int64_t>(height_) * width_; }
  int64_t num_episodes() const { return static_cast<int64_t>(episodes_.size()); }
  int64_t num_frames() const { return num_frames_; }
  const EpisodeView& episode(int64_t i) const { return episodes_.at(static_cast<size_t>(i)); }
  bool complete() const { return complete_; }                  // the writer closed it
  int64_t ignored_tail_bytes() const { return ignored_tail_; }  // a partial last episode, skipped
  const std::string& file() const { return file_; }

 private:
  std::string file_;
  const uint8_t* map_ = nullptr;
  size_t size_ = 0;
  int height_ = 0, width_ = 0, num_actions_ = 0;
  std::vector<EpisodeView> episodes_;
  int64_t num_frames_ = 0, ignored_tail_ = 0;
  bool complete_ = false;
};

}  // namespace mvrl::pong
