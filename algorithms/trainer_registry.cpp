#include "algorithms/trainer.h"
#include "core/registry.h"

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

std::unique_ptr<Trainer> make_trainer(const std::string& method, ConfigReader& section,
                                      const TrainerContext& ctx) {
  return registry().get(method, "method")(section, ctx);
}

}  // namespace mvrl
