#include "core/checkpoint.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/resume.h"
#include "core/rng.h"
#include "core/run_dir.h"
#include "core/scalars.h"

namespace mvrl {

namespace {

constexpr const char* kMagic = "mvrl-checkpoint-v1";

// After the torch archive: "MVRLSUM1", the archive's size and a 64-bit hash
// of it (little-endian). A truncated or bit-flipped file fails the check
// instead of loading garbage (LibTorch's zip reader skips CRCs).
constexpr const char kTrailerMagic[9] = "MVRLSUM1";
constexpr size_t kTrailerSize = 24;

uint64_t hash_bytes(const char* data, size_t n) {
  uint64_t h = 0x9e3779b97f4a7c15ULL ^ n;
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    uint64_t w;
    std::memcpy(&w, data + i, 8);
    h = mix64(h ^ w);
  }
  uint64_t tail = 0;
  std::memcpy(&tail, data + i, n - i);
  return mix64(h ^ tail ^ 0xff51afd7ed558ccdULL);
}

void put_u64(std::string& out, uint64_t v) {
  for (int b = 0; b < 8; ++b) out += static_cast<char>((v >> (8 * b)) & 0xff);
}

std::string checksum_trailer(const char* data, size_t n) {
  std::string t(kTrailerMagic, 8);
  put_u64(t, n);
  put_u64(t, hash_bytes(data, n));
  return t;
}

bool has_checksum_trailer(const std::string& bytes) {
  return bytes.size() >= kTrailerSize && bytes.compare(bytes.size() - kTrailerSize, 8, kTrailerMagic, 8) == 0;
}

std::string shape_str(const torch::Tensor& t) {
  std::ostringstream os;
  os << '[';
  for (int64_t i = 0; i < t.dim(); ++i) os << (i ? "," : "") << t.size(i);
  os << ']';
  return os.str();
}

std::vector<std::string> split_signature(const std::string& s) {
  std::vector<std::string> out;
  size_t pos = 0;
  while (pos < s.size()) {
    size_t e = s.find("; ", pos);
    if (e == std::string::npos) e = s.size();
    out.push_back(s.substr(pos, e - pos));
    pos = e + 2;
  }
  return out;
}

}  // namespace

std::string architecture_signature(const torch::nn::Module& module) {
  std::string sig;
  for (const auto& p : module.named_parameters(/*recurse=*/true))
    sig += (sig.empty() ? "" : "; ") + p.key() + " " + shape_str(p.value());
  for (const auto& b : module.named_buffers(/*recurse=*/true))
    sig += (sig.empty() ? "" : "; ") + b.key() + " " + shape_str(b.value()) + " (buffer)";
  return sig;
}

CheckpointWriter::CheckpointWriter(std::string kind) {
  archive_.write("mvrl.magic", c10::IValue(std::string(kMagic)));
  archive_.write("mvrl.kind", c10::IValue(std::move(kind)));
}

void CheckpointWriter::add_module(const std::string& name, const torch::nn::Module& module) {
  torch::serialize::OutputArchive sub;
  module.save(sub);
  archive_.write("module." + name, sub);
  archive_.write("arch." + name, c10::IValue(architecture_signature(module)));
}

void CheckpointWriter::add_optimizer(const std::string& name, torch::optim::Optimizer& optimizer) {
  torch::serialize::OutputArchive sub;
  optimizer.save(sub);
  archive_.write("optim." + name, sub);
}

void CheckpointWriter::add_tensor(const std::string& name, const torch::Tensor& tensor) {
  archive_.write("tensor." + name, tensor.detach().cpu(), /*is_buffer=*/true);
}

void CheckpointWriter::add_counter(const std::string& name, int64_t value) {
  archive_.write("counter." + name, c10::IValue(value));
}

void CheckpointWriter::add_string(const std::string& name, const std::string& value) {
  archive_.write("string." + name, c10::IValue(value));
}

void CheckpointWriter::add_json(const std::string& name, const json& value) {
  archive_.write("json." + name, c10::IValue(value.dump()));
}

void CheckpointWriter::add_torch_rng() {
  auto gen = at::detail::getDefaultCPUGenerator();
  archive_.write("rng.torch", gen.get_state(), /*is_buffer=*/true);
}

void CheckpointWriter::save(const std::string& file) {
  std::string bytes;
  try {
    archive_.save_to([&](const void* data, size_t n) {
      bytes.append(static_cast<const char*>(data), n);
      return n;
    });
  } catch (const c10::Error& e) {
    throw CheckpointError(file + ": cannot write checkpoint: " + e.what_without_backtrace());
  }
  bytes += checksum_trailer(bytes.data(), bytes.size());
  try {
    write_file_atomic(file, bytes);
  } catch (const std::runtime_error& e) {
    throw CheckpointError(file + ": cannot write checkpoint: " + e.what());
  }
}

CheckpointReader::CheckpointReader(const std::string& file, const std::string& expected_kind)
    : file_(file) {
  if (!std::filesystem::exists(file)) throw CheckpointError(file + ": no such checkpoint");
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    if (!in) throw CheckpointError(file + ": cannot read checkpoint");
    bytes = ss.str();
  }
  // Checkpoints written before the trailer existed have none and load as they are.
  size_t archive_size = bytes.size();
  // A trailer cut short (its magic intact, not at the end) is a truncated file.
  const size_t tail = bytes.size() > kTrailerSize ? bytes.size() - kTrailerSize : 0;
  const size_t magic_at = bytes.rfind(std::string(kTrailerMagic, 8));
  if (magic_at != std::string::npos && magic_at > tail)
    throw CheckpointError(file + ": truncated: the checksum trailer is cut short");
  if (has_checksum_trailer(bytes)) {
    archive_size = bytes.size() - kTrailerSize;
    if (checksum_trailer(bytes.data(), archive_size) != bytes.substr(archive_size))
      throw CheckpointError(file + ": checksum mismatch: the checkpoint is corrupt");
  }
  try {
    archive_.load_from(bytes.data(), archive_size);
  } catch (const c10::Error& e) {
    throw CheckpointError(file + ": not a readable checkpoint (truncated or not written by mvrl): " +
                          e.what_without_backtrace());
  }
  c10::IValue magic;
  if (!archive_.try_read("mvrl.magic", magic) || !magic.isString() ||
      magic.toStringRef() != kMagic)
    throw CheckpointError(file + ": not an mvrl checkpoint (no " + kMagic + " marker)");
  const c10::IValue kind = value("mvrl.kind", "kind");
  if (!kind.isString()) throw CheckpointError(file + ": checkpoint kind is not a string");
  kind_ = kind.toStringRef();
  if (!expected_kind.empty() && kind_ != expected_kind)
    throw CheckpointError(file + ": checkpoint was written by \"" + kind_ + "\", expected \"" +
                          expected_kind + "\"");
}

c10::IValue CheckpointReader::value(const std::string& key, const std::string& what) {
  c10::IValue v;
  if (!archive_.try_read(key, v))
    throw CheckpointError(file_ + ": checkpoint has no " + what + " \"" + key + "\"");
  return v;
}

bool CheckpointReader::has(const std::string& key) {
  for (const auto& k : archive_.keys())
    if (k == key) return true;
  return false;
}

bool CheckpointReader::has_tensor(const std::string& name) {
  torch::Tensor t;
  return archive_.try_read("tensor." + name, t, /*is_buffer=*/true);
}

void CheckpointReader::load_module(const std::string& name, torch::nn::Module& module) {
  const std::string saved = value("arch." + name, "module").toStringRef();
  const std::string mine = architecture_signature(module);
  if (saved != mine) {
    const auto a = split_signature(saved), b = split_signature(mine);
    std::string diff;
    for (size_t i = 0; i < std::max(a.size(), b.size()) && diff.empty(); ++i) {
      const std::string x = i < a.size() ? a[i] : "(nothing)";
      const std::string y = i < b.size() ? b[i] : "(nothing)";
      if (x != y) diff = "checkpoint has " + x + ", this model has " + y;
    }
    throw CheckpointError(file_ + ": module \"" + name +
                          "\" has a different architecture than the model being loaded: " + diff);
  }
  torch::serialize::InputArchive sub;
  if (!archive_.try_read("module." + name, sub))
    throw CheckpointError(file_ + ": checkpoint has no module \"" + name + "\"");
  try {
    module.load(sub);
  } catch (const c10::Error& e) {
    throw CheckpointError(file_ + ": cannot load module \"" + name + "\": " + e.what_without_backtrace());
  }
}

void CheckpointReader::load_optimizer(const std::string& name, torch::optim::Optimizer& optimizer) {
  torch::serialize::InputArchive sub;
  if (!archive_.try_read("optim." + name, sub))
    throw CheckpointError(file_ + ": checkpoint has no optimizer \"" + name + "\"");
  try {
    optimizer.load(sub);
  } catch (const c10::Error& e) {
    throw CheckpointError(file_ + ": cannot load optimizer \"" + name + "\": " + e.what_without_backtrace());
  }
}

torch::Tensor CheckpointReader::tensor(const std::string& name) {
  torch::Tensor t;
  if (!archive_.try_read("tensor." + name, t, /*is_buffer=*/true))
    throw CheckpointError(file_ + ": checkpoint has no tensor \"" + name + "\"");
  return t;
}

int64_t CheckpointReader::counter(const std::string& name) {
  const auto v = value("counter." + name, "counter");
  if (!v.isInt()) throw CheckpointError(file_ + ": counter \"" + name + "\" is not an integer");
  return v.toInt();
}

std::string CheckpointReader::string(const std::string& name) {
  const auto v = value("string." + name, "string");
  if (!v.isString()) throw CheckpointError(file_ + ": \"" + name + "\" is not a string");
  return v.toStringRef();
}

json CheckpointReader::json_value(const std::string& name) {
  const auto v = value("json." + name, "JSON value");
  try {
    return json::parse(v.toStringRef());
  } catch (const json::exception& e) {
    throw CheckpointError(file_ + ": JSON value \"" + name + "\" is corrupt: " + e.what());
  }
}

void CheckpointReader::restore_torch_rng() {
  torch::Tensor state;
  if (!archive_.try_read("rng.torch", state, /*is_buffer=*/true))
    throw CheckpointError(file_ + ": checkpoint has no torch RNG state");
  auto gen = at::detail::getDefaultCPUGenerator();
  gen.set_state(state);
}

void add_scalars_position(CheckpointWriter& ckpt, const ScalarWriter& log) {
  ckpt.add_counter("scalars_bytes", log.bytes());
}

void restore_scalars_position(CheckpointReader& ckpt, const std::string& file, int64_t fallback_step) {
  if (ckpt.has("counter.scalars_bytes"))
    truncate_scalars_bytes(file, ckpt.counter("scalars_bytes"));
  else
    truncate_scalars(file, fallback_step);
}

std::string latest_checkpoint(const std::string& dir) {
  const auto all = list_checkpoints(dir);
  return all.empty() ? "" : all.back().second;
}

}  // namespace mvrl
