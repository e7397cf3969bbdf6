#include "algorithms/trainer.h"
#include "core/registry.h"

#include <map>

namespace mvrl {

std::unique_ptr<Trainer> make_random_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_ppo_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_mvmf_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_mvmf_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_mvpt_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_mvpt_ddpg_her_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_mvmb_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_pilco_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_pilco_aug_trainer(ConfigReader& section, const TrainerContext& ctx);
std::unique_ptr<Trainer> make_mlp_mb_trainer(ConfigReader& section, const TrainerContext& ctx);

namespace {

Registry<TrainerFactory>& registry() {
  static Registry<TrainerFactory> r({
      {"random", make_random_trainer},
      {"ppo", make_ppo_trainer},
      {"mv-mf", make_mvmf_trainer},
      {"ddpg-her", make_ddpg_her_trainer},
      {"mv-mf-ddpg-her", make_mvmf_ddpg_her_trainer},
      {"mv-pt", make_mvpt_trainer},
      {"mv-pt-ddpg-her", make_mvpt_ddpg_her_trainer},
      {"mv-mb", make_mvmb_trainer},
      {"pilco", make_pilco_trainer},
      {"pilco-aug", make_pilco_aug_trainer},
      {"mlp-mb", make_mlp_mb_trainer},
  });
  return r;
}

}  // namespace

void register_trainer(const std::string& method, TrainerFactory factory) {
  registry().add(method, std::move(factory));
}

std::vector<std::string> trainer_methods() { return registry().names(); }

namespace {

// Where each built-in method takes its number of parallel envs from, as a
// path into its resolved section (empty: it always runs one env). "random"
// runs env.num_envs itself, so it has no entry.
const std::map<std::string, std::vector<std::string>>& own_env_counts() {
  static const std::map<std::string, std::vector<std::string>> m{
      {"ppo", {"num_envs"}},           {"mv-mf", {"num_envs"}},
      {"mv-pt", {"ppo", "num_envs"}},  {"ddpg-her", {"rollouts"}},
      {"mv-mf-ddpg-her", {"rollouts"}}, {"mv-pt-ddpg-her", {"ddpg-her", "rollouts"}},
      {"mv-mb", {}},                   {"pilco", {}},
      {"pilco-aug", {}},               {"mlp-mb", {}},
  };
  return m;
}

// env.num_envs, where the method reads a count of its own, would be
// silently ignored: a config that gives it a different value is refused.
void check_env_num_envs(const std::string& method, const ConfigReader& section, const EnvConfig& env) {
  const auto it = own_env_counts().find(method);
  if (!env.num_envs_set || it == own_env_counts().end()) return;
  const json* v = &section.resolved();
  std::string key = method;
  for (const auto& k : it->second) {
    if (!v->is_object() || !v->contains(k)) return;
    v = &(*v)[k];
    key += "." + k;
  }
  const int64_t own = it->second.empty() ? 1 : v->get<int64_t>();
  if (own == env.num_envs) return;
  throw ConfigError("env.num_envs: " + std::to_string(env.num_envs) + ", but method " + method + " runs " +
                    (it->second.empty() ? std::string("one env") : key + " = " + std::to_string(own) + " envs") +
                    " and does not read env.num_envs; remove env.num_envs or set it to " + std::to_string(own));
}

}  // namespace

std::unique_ptr<Trainer> make_trainer(const std::string& method, ConfigReader& section,
                                      const TrainerContext& ctx) {
  auto trainer = registry().get(method, "method")(section, ctx);
  check_env_num_envs(method, section, ctx.env);
  return trainer;
}

}  // namespace mvrl
