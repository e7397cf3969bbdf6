#include "core/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <sstream>

namespace mvrl {

namespace {

constexpr const char* kMagic = "mvrl-checkpoint-v1";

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
  const std::string tmp = file + ".tmp." + std::to_string(::getpid());
  try {
    archive_.save_to(tmp);
  } catch (const c10::Error& e) {
    std::remove(tmp.c_str());
    throw CheckpointError(file + ": cannot write checkpoint: " + e.what_without_backtrace());
  }
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  if (std::rename(tmp.c_str(), file.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw CheckpointError(file + ": cannot rename the finished checkpoint into place");
  }
}

CheckpointReader::CheckpointReader(const std::string& file, const std::string& expected_kind)
    : file_(file) {
  if (!std::filesystem::exists(file)) throw CheckpointError(file + ": no such checkpoint");
  try {
    archive_.load_from(file);
  } catch (const c10::Error& e) {
    throw CheckpointError(file + ": not a readable checkpoint (truncated or not written by mvrl): " +
                          e.what_without_backtrace());
  }
  c10::IValue magic;
  if (!archive_.try_read("mvrl.magic", magic) || !magic.isString() ||
      magic.toStringRef() != kMagic)
    throw CheckpointError(file + ": not an mvrl checkpoint (no " + kMagic + " marker)");
  kind_ = value("mvrl.kind", "kind").toStringRef();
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

std::string latest_checkpoint(const std::string& dir) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) return "";
  std::string best;
  long long best_n = -1;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("ckpt_", 0) != 0 || f.size() < 9 || f.substr(f.size() - 3) != ".pt") continue;
    try {
      const long long n = std::stoll(f.substr(5, f.size() - 8));
      if (n > best_n) {
        best_n = n;
        best = e.path().string();
      }
    } catch (const std::exception&) {
    }
  }
  return best;
}

}  // namespace mvrl
