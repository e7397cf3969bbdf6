// A thread-safe name -> factory table. Envs, views and trainers each keep one,
// filled with the built-ins on first use; users add their own with add().
#pragma once

#include <functional>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace mvrl {

template <typename Factory>
class Registry {
 public:
  explicit Registry(std::map<std::string, Factory> builtins) : factories_(std::move(builtins)) {}

  void add(const std::string& name, Factory factory) {
    std::lock_guard<std::mutex> lock(m_);
    factories_[name] = std::move(factory);
  }

  std::vector<std::string> names() const {
    std::lock_guard<std::mutex> lock(m_);
    std::vector<std::string> out;
    for (const auto& kv : factories_) out.push_back(kv.first);
    return out;
  }

  // Throws std::invalid_argument naming `what` and the known names.
  Factory get(const std::string& name, const std::string& what) const {
    std::lock_guard<std::mutex> lock(m_);
    auto it = factories_.find(name);
    if (it == factories_.end()) {
      std::string known;
      for (const auto& kv : factories_) known += (known.empty() ? "" : ", ") + kv.first;
      throw std::invalid_argument("unknown " + what + " \"" + name + "\" (known: " + known + ")");
    }
    return it->second;
  }

 private:
  mutable std::mutex m_;
  std::map<std::string, Factory> factories_;
};

}  // namespace mvrl
