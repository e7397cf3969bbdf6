// Checkpoints: modules, optimizers, RNG states, counters, extra tensors and a
// JSON blob, in one torch::serialize archive followed by a checksum trailer.
// Saving is atomic (temporary file, fsync, rename, directory fsync), so a
// kill never leaves half a checkpoint. Loading checks the checksum (a
// truncated or bit-flipped file is refused), a magic string and each
// module's architecture (parameter names and shapes) and says exactly what
// differs.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include <torch/torch.h>

#include "core/config.h"

namespace mvrl {

class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "name [shape]; name [shape]; ..." for every parameter and buffer.
std::string architecture_signature(const torch::nn::Module& module);

class CheckpointWriter {
 public:
  explicit CheckpointWriter(std::string kind);  // kind: what wrote it ("ppo", "random", ...)

  void add_module(const std::string& name, const torch::nn::Module& module);
  void add_optimizer(const std::string& name, torch::optim::Optimizer& optimizer);
  void add_tensor(const std::string& name, const torch::Tensor& tensor);
  void add_counter(const std::string& name, int64_t value);
  void add_string(const std::string& name, const std::string& value);
  void add_json(const std::string& name, const json& value);
  void add_torch_rng();  // torch's default CPU generator

  void save(const std::string& file);  // atomic

 private:
  torch::serialize::OutputArchive archive_;
};

class CheckpointReader {
 public:
  // Throws CheckpointError for a missing, truncated or foreign file, or one
  // written by another kind (expected_kind empty = accept any).
  explicit CheckpointReader(const std::string& file, const std::string& expected_kind = "");

  const std::string& kind() const { return kind_; }
  void load_module(const std::string& name, torch::nn::Module& module);
  void load_optimizer(const std::string& name, torch::optim::Optimizer& optimizer);
  torch::Tensor tensor(const std::string& name);
  int64_t counter(const std::string& name);
  std::string string(const std::string& name);
  json json_value(const std::string& name);
  void restore_torch_rng();
  bool has(const std::string& key);  // a raw archive key ("json.NAME", "counter.NAME", ...)
  // Whether a tensor of that name (as given to add_tensor) was saved.
  bool has_tensor(const std::string& name);

 private:
  c10::IValue value(const std::string& key, const std::string& what);

  std::string file_, kind_;
  torch::serialize::InputArchive archive_;
};

class ScalarWriter;
// The scalars log's size at this checkpoint ("counter.scalars_bytes"), so a
// resumed run cuts the log back to exactly the rows it had here.
void add_scalars_position(CheckpointWriter& ckpt, const ScalarWriter& log);
// Cuts `file` back to the rows it had when `ckpt` was written; checkpoints
// without the position drop the rows with step > `fallback_step` instead.
void restore_scalars_position(CheckpointReader& ckpt, const std::string& file, int64_t fallback_step);

// The newest "<dir>/ckpt_<N>.pt" by N, or "" when there is none (names of
// any other form are ignored; core/resume.h).
std::string latest_checkpoint(const std::string& dir);

}  // namespace mvrl
