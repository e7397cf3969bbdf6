#include <map>
#include <mutex>
#include <stdexcept>

#include "algorithms/trainer.h"

namespace mvrl {

std::unique_ptr<Trainer> make_random_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_ppo_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_mvmf_trainer(ConfigReader& section, const TrainerContext& ctx);

namespace {

std::map<std::string, TrainerFactory>& registry() {
  static std::map<std::string, TrainerFactory> r = {
      {"random", make_random_trainer},
      {"ppo", make_ppo_trainer},
      {"mv-mf", make_mvmf_trainer},
  };
  return r;
}

std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}

}  // namespace

void register_trainer(const std::string& method, TrainerFactory factory) {
  std::lock_guard<std::mutex> lock(registry_mutex());
  registry()[method] = std::move(factory);
}

std::vector<std::string> trainer_methods() {
  std::lock_guard<std::mutex> lock(registry_mutex());
  std::vector<std::string> out;
  for (const auto& kv : registry()) out.push_back(kv.first);
  return out;
}

std::unique_ptr<Trainer> make_trainer(const std::string& method, ConfigReader& section,
                                      const TrainerContext& ctx) {
  TrainerFactory f;
  {
    std::lock_guard<std::mutex> lock(registry_mutex());
    auto it = registry().find(method);
    if (it == registry().end()) throw std::invalid_argument("unknown method \"" + method + "\"");
    f = it->second;
  }
  return f(section, ctx);
}

}  // namespace mvrl
