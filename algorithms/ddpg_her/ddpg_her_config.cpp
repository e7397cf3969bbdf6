#include "algorithms/ddpg_her/ddpg_her_config.h"

namespace mvrl {

DdpgHerConfig read_ddpg_her_config(ConfigReader& c) {
  DdpgHerConfig d;
  d.rollouts = c.integer("rollouts", d.rollouts, Range::closed(1, 4096));
  d.steps_per_cycle = c.integer("steps_per_cycle", d.steps_per_cycle, Range::closed(0, 1 << 20));
  d.batches = c.integer("batches", d.batches, Range::closed(1, 1 << 20));
  d.batch_size = c.integer("batch_size", d.batch_size, Range::closed(1, 1 << 20));
  d.cycles = c.integer("cycles", d.cycles, Range::closed(1, 1 << 20));
  d.gamma = c.number("gamma", d.gamma, Range::closed(0, 1));
  d.clip_return = c.number("clip_return", d.clip_return, Range::positive());
  d.actor_lr = c.number("actor_lr", d.actor_lr, Range::open_closed(0, 1));
  d.critic_lr = c.number("critic_lr", d.critic_lr, Range::open_closed(0, 1));
  d.polyak = c.number("polyak", d.polyak, Range::closed(0, 1));
  d.action_l2 = c.number("action_l2", d.action_l2, Range::at_least(0));
  d.clip_range = c.number("clip_range", d.clip_range, Range::positive());
  d.clip_obs = c.number("clip_obs", d.clip_obs, Range::positive());
  d.norm_eps = c.number("norm_eps", d.norm_eps, Range::positive());
  d.noise_eps = c.number("noise_eps", d.noise_eps, Range::at_least(0));
  d.random_eps = c.number("random_eps", d.random_eps, Range::closed(0, 1));
  d.buffer_size = c.integer("buffer_size", d.buffer_size, Range::closed(1, int64_t{1} << 32));
  d.replay_strategy = c.choice("replay_strategy", d.replay_strategy, her_strategy_names());
  d.replay_k = c.integer("replay_k", d.replay_k, Range::closed(0, 1000));
  d.hidden = c.integers("hidden", d.hidden, Range::closed(1, 1 << 16));
  if (d.hidden.empty()) c.fail("hidden", "expected at least one hidden layer");
  d.activation = c.choice("activation", d.activation, hidden_activation_names());
  return d;
}

}  // namespace mvrl
