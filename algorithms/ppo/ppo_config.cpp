#include "algorithms/ppo/ppo_config.h"

#include "core/distributed.h"
#include "core/runtime.h"

namespace mvrl {

PpoConfig read_ppo_config(ConfigReader& c) {
  PpoConfig p;
  p.num_envs = c.integer("num_envs", p.num_envs, Range::closed(1, 4096));
  p.horizon = c.integer("horizon", p.horizon, Range::closed(1, 1 << 20));
  p.epochs = c.integer("epochs", p.epochs, Range::closed(1, 1000));
  p.minibatch_size = c.integer("minibatch_size", p.minibatch_size, Range::at_least(1));
  p.lr = c.number("lr", p.lr, Range::open_closed(0, 1));
  p.adam_eps = c.number("adam_eps", p.adam_eps, Range::open_closed(0, 1));
  p.anneal_lr = c.boolean("anneal_lr", p.anneal_lr);
  p.gamma = c.number("gamma", p.gamma, Range::closed(0, 1));
  p.gae_lambda = c.number("gae_lambda", p.gae_lambda, Range::closed(0, 1));
  p.clip = c.number("clip", p.clip, Range::open_closed(0, 1));
  p.clip_value_loss = c.boolean("clip_value_loss", p.clip_value_loss);
  p.value_coef = c.number("value_coef", p.value_coef, Range::at_least(0));
  p.entropy_coef = c.number("entropy_coef", p.entropy_coef, Range::at_least(0));
  p.normalize_advantages = c.boolean("normalize_advantages", p.normalize_advantages);
  p.max_grad_norm = c.number("max_grad_norm", p.max_grad_norm, Range::at_least(0));
  p.target_kl = c.number("target_kl", p.target_kl, Range::at_least(0));
  p.normalize_observations = c.boolean("normalize_observations", p.normalize_observations);
  p.obs_clip = c.number("obs_clip", p.obs_clip, Range::positive());
  p.hidden = c.integers("hidden", p.hidden, Range::closed(1, 1 << 16));
  p.activation = c.choice("activation", p.activation, hidden_activation_names());
  p.shared_trunk = c.boolean("shared_trunk", p.shared_trunk);
  p.init_log_std = c.number("init_log_std", p.init_log_std, Range::closed(-20, 2));
  p.state_dependent_std = c.boolean("state_dependent_std", p.state_dependent_std);
  p.recurrent = c.boolean("recurrent", p.recurrent);
  p.lstm_hidden = c.integer("lstm_hidden", p.lstm_hidden, Range::closed(1, 1 << 14));
  p.bptt = c.integer("bptt", p.bptt, Range::closed(1, 1 << 20));
  p.fused_update = c.boolean("fused_update", p.fused_update);
  if (p.recurrent && p.horizon % p.bptt != 0)
    c.fail("bptt", "must divide horizon (" + std::to_string(p.horizon) + ") for the recurrent policy, got " +
                       std::to_string(p.bptt));
  // DD-PPO splits the run's envs and each minibatch evenly over the ranks.
  if (const auto group = data_parallel_group()) {
    const int64_t world = group->world_size();
    auto split = [&](const char* key, int64_t value) {
      if (value % world != 0)
        c.fail(key, "must split evenly over the WORLD_SIZE=" + std::to_string(world) + " data-parallel ranks, got " +
                        std::to_string(value));
    };
    split("num_envs", p.num_envs);
    split("minibatch_size", p.minibatch_size);
  }
  if (p.fused_update) {
    p.fused_unsupported = fused_ppo_unsupported(p, runtime().device);
    if (!p.fused_unsupported.empty()) {
      p.fused_update = false;
      c.set_resolved("fused_update", false);
    }
  }
  return p;
}

std::string fused_ppo_unsupported(const PpoConfig& c, const std::string& device) {
  if (c.recurrent) return "recurrent policies";
  if (c.shared_trunk) return "a shared trunk";
  if (c.state_dependent_std) return "a state-dependent std";
  if (c.activation != Activation::kTanh && c.activation != Activation::kRelu)
    return "the activation \"" + choice_name(c.activation, activation_names()) + "\"";
  if (c.hidden.empty()) return "networks without a hidden layer";
  if (device != "cpu") return "devices other than the CPU";
  return "";
}

std::string describe_update_path(const PpoConfig& p) {
  if (p.fused_update) return "PPO updates: fused (hand-written gradients, ppo_fused.h)";
  if (!p.fused_unsupported.empty())
    return "PPO updates: autograd (fused_update asked for, but the fused path does not implement " +
           p.fused_unsupported + ")";
  return "PPO updates: autograd (fused_update false)";
}

}  // namespace mvrl
