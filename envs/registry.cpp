#include "envs/registry.h"

#include <cfloat>
#include <sstream>
#include <stdexcept>

#include "core/cli.h"
#include "core/registry.h"
#include "envs/bullet/hopper.h"
#include "envs/bullet/racecar.h"
#include "envs/cartpole.h"
#include "envs/goal_env.h"
#include "envs/parking/parking_env.h"
#include "envs/pendulum.h"
#include "envs/pong/pong_bench.h"
#include "envs/pong/pong_env.h"
#include "envs/task_model.h"
#include "envs/views/pong_views.h"

namespace mvrl {

namespace {

json paper_vector_views(const std::vector<std::string>& names) {
  json views = json::array();
  const bool all = names.size() == 1 && names[0] == "all";
  for (const auto& n : all ? std::vector<std::string>{"original", "noisy"} : names) {
    if (n == "original") views.push_back({{"name", n}, {"type", "identity"}});
    else if (n == "noisy") views.push_back({{"name", n}, {"type", "paper_noisy"}});
    else throw std::invalid_argument("unknown view \"" + n + "\" (known: original, noisy, or all alone)");
  }
  return views;
}

json pong_paper_views(const std::vector<std::string>& names) {
  json views = json::array();
  for (const auto& [name, type] : pong::paper_view_types(names)) views.push_back({{"name", name}, {"type", type}});
  return views;
}

Registry<EnvRegistration>& registry() {
  static Registry<EnvRegistration> r({
      {"cartpole",
       EnvRegistration([](ConfigReader& o) -> std::unique_ptr<Env> {
         CartpoleOptions c;
         c.version = o.string("version", c.version, {"v0", "v1"});
         c.max_episode_steps = o.integer("max_episode_steps", c.max_episode_steps, Range::at_least(0));
         return std::make_unique<Cartpole>(c);
       })
           .with_task_model([](TaskReward reward) {
             return reward == TaskReward::kShaped ? cartpole_shaped_task_model() : cartpole_task_model();
           })},
      {"pendulum",
       EnvRegistration([](ConfigReader& o) -> std::unique_ptr<Env> {
         PendulumOptions p;
         p.gravity = o.number("gravity", p.gravity, Range::positive());
         p.max_episode_steps = o.integer("max_episode_steps", p.max_episode_steps, Range::at_least(1));
         return std::make_unique<Pendulum>(p);
       })
           .with_task_model([](TaskReward) { return pendulum_task_model(); })},
      {"pong",
       EnvRegistration([](ConfigReader& o) -> std::unique_ptr<Env> {
         PongOptions p;
         p.obs = o.choice("obs", p.obs, pong_obs_names());
         p.frame_skip = static_cast<int>(o.integer("frame_skip", p.frame_skip, Range::closed(1, 16)));
         p.sticky_action_prob = o.number("sticky_action_prob", p.sticky_action_prob, Range::closed(0, 1));
         p.noop_max = static_cast<int>(o.integer("noop_max", p.noop_max, Range::closed(0, 30)));
         p.frame_cap = o.integer("frame_cap", p.frame_cap, Range::at_least(0));
         p.max_episode_steps = o.integer("max_episode_steps", p.max_episode_steps, Range::at_least(0));
         p.game.points_to_win = static_cast<int>(o.integer("points_to_win", p.game.points_to_win, Range::closed(1, 99)));
         p.game.cpu_speed = o.number("cpu_speed", p.game.cpu_speed, Range::at_least(0));
         p.game.cpu_rest_every = static_cast<int>(o.integer("cpu_rest_every", p.game.cpu_rest_every, Range::at_least(0)));
         return std::make_unique<PongEnv>(p);
       },
        {},
        pong_paper_views,
        {"all"})
           .with_benchmark(pong::benchmark)},
      {"parking",
       {[](ConfigReader& o) -> std::unique_ptr<Env> {
         ParkingOptions p;
         p.layout = o.string("layout", p.layout, {"current", "2019"});
         p.max_episode_steps = o.integer("max_episode_steps", p.max_episode_steps, Range::at_least(0));
         // Absent: the layout's rule (current: never the start spot; 2019: any spot).
         if (o.has("goal_from_all_spots")) p.goal_from_all_spots = o.boolean("goal_from_all_spots", false);
         p.collision_reward = o.number("collision_reward", p.collision_reward);
         // Absent: the layout's own motion equations (current: today's; 2019: highway-env's of 2019).
         if (o.has("dynamics")) p.dynamics = o.string("dynamics", std::string("current"), {"current", "2019"});
         return std::make_unique<ParkingEnv>(p);
       }}},
      {"hopper",
       {[](ConfigReader& o) -> std::unique_ptr<Env> {
         HopperOptions h;
         h.max_episode_steps = o.integer("max_episode_steps", h.max_episode_steps, Range::at_least(0));
         const auto q = o.numbers("init_joints", {});
         if (!q.empty() && q.size() != 3) o.fail("init_joints", "expected 3 joint angles (thigh, leg, foot)");
         if (q.size() == 3) h.init_joints = std::array<double, 3>{q[0], q[1], q[2]};
         return std::make_unique<Hopper>(h);
       },
        {{"--init-joints", "init_joints", 3, "q1,q2,q3: the thigh, leg and foot start angles"}}}},
      {"racecar",
       {[](ConfigReader& o) -> std::unique_ptr<Env> {
         RacecarOptions r;
         r.discrete = o.boolean("discrete", r.discrete);
         r.max_episode_steps = o.integer("max_episode_steps", r.max_episode_steps, Range::at_least(0));
         const auto b = o.numbers("ball", {});
         if (!b.empty() && b.size() != 2) o.fail("ball", "expected the ball's world (x, y)");
         if (b.size() == 2) r.ball = std::array<double, 2>{b[0], b[1]};
         r.solver_iterations =
             static_cast<int>(o.integer("solver_iterations", r.solver_iterations, Range::closed(1, 10000)));
         return std::make_unique<Racecar>(r);
       },
        {{"--ball", "ball", 2, "X,Y: the ball's world position"}}}},
  });
  return r;
}

}  // namespace

void register_env(const std::string& name, EnvFactory factory) {
  register_env(name, EnvRegistration(std::move(factory)));
}

void register_env(const std::string& name, EnvRegistration registration) {
  if (!registration.make) throw std::invalid_argument("register_env(\"" + name + "\"): no factory");
  for (const auto& f : registration.flags)
    if (f.flag.rfind("--", 0) != 0 || f.option.empty() || f.count == 0)
      throw std::invalid_argument("register_env(\"" + name + "\"): flag \"" + f.flag +
                                  "\" needs a --name, an option and a count of at least 1");
  registry().add(name, std::move(registration));
}

std::vector<std::string> env_names() { return registry().names(); }

std::vector<EnvFlag> env_flags(const std::string& name) { return registry().get(name, "env").flags; }
TaskModelFactory env_task_model(const std::string& name) { return registry().get(name, "env").task_model; }
EnvBenchmark env_benchmark(const std::string& name) { return registry().get(name, "env").benchmark; }

void apply_env_flag(json& options, const EnvFlag& flag, const std::string& text) {
  json out = json::array();
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    try {
      out.push_back(parse_number_flag(flag.flag, item, -DBL_MAX, DBL_MAX));
    } catch (const std::invalid_argument&) {
      throw std::invalid_argument(flag.flag + ": \"" + item + "\" is not a number");
    }
  }
  if (out.size() != flag.count)
    throw std::invalid_argument(flag.flag + ": expected " + std::to_string(flag.count) +
                                " comma-separated numbers (" + flag.help + "), got \"" + text + "\"");
  options[flag.option] = out;
}

json named_views(const std::string& env_name, const std::vector<std::string>& names) {
  const EnvRegistration r = registry().get(env_name, "env");
  const std::vector<std::string>& list = names.empty() ? r.default_views : names;
  return r.views ? r.views(list) : paper_vector_views(list);
}

std::unique_ptr<Env> make_env(const std::string& name, ConfigReader& options) {
  auto env = registry().get(name, "env").make(options);
  options.finish();
  return env;
}

std::unique_ptr<Env> make_env(const std::string& name, const json& options) {
  ConfigReader r(options, "env.options");
  return make_env(name, r);
}

ViewSchedule read_schedule(ConfigReader& c, int num_views) {
  ViewSchedule s;
  s.kind = c.choice("mode", ViewSchedule::Kind::All,
                    {{"all", ViewSchedule::Kind::All},
                     {"fixed", ViewSchedule::Kind::Fixed},
                     {"round_robin", ViewSchedule::Kind::RoundRobin},
                     {"random", ViewSchedule::Kind::Random}});
  s.fixed_view = static_cast<int>(c.integer("view", 0, Range::closed(0, num_views - 1)));
  s.dropout = c.number("dropout", 0.0, Range::closed(0, 1));
  for (auto v : c.integers("dropout_views", {}, Range::closed(0, num_views - 1)))
    s.dropout_views.push_back(static_cast<int>(v));
  s.failure = c.choice("failure", s.failure, sensor_failure_names());
  s.failure_noise_std = c.number("failure_noise_std", 1.0, Range::at_least(0));
  c.finish();
  return s;
}

EnvConfig read_env_config(ConfigReader& c) {
  EnvConfig e;
  e.name = c.string("name", env_names());
  auto options = c.object_or_empty("options");
  auto env = make_env(e.name, options);  // validates the options now
  e.options = options.resolved();

  auto views = c.objects_or("views", json::array({json{{"name", "original"}, {"type", "identity"}}}));
  if (views.empty()) c.fail("views", "expected at least one view");
  for (size_t j = 0; j < views.size(); ++j) {
    auto& v = views[j];
    e.view_names.push_back(v.string("name", "view" + std::to_string(j)));
    auto view = make_view_for_env(make_view(v), *env);
    try {
      view->bind(env->spec().observation_space, env->spec());
    } catch (const std::invalid_argument& err) {
      throw ConfigError(v.path() + ": " + err.what());
    }
    json resolved = v.resolved();
    resolved.erase("name");
    e.views.push_back(resolved);
  }
  for (size_t a = 0; a < e.view_names.size(); ++a)
    for (size_t b = a + 1; b < e.view_names.size(); ++b)
      if (e.view_names[a] == e.view_names[b])
        throw ConfigError(views[b].key_path("name") + ": duplicate view name \"" + e.view_names[b] + "\"");
  auto sched = c.object_or_empty("schedule");
  e.schedule = read_schedule(sched, static_cast<int>(views.size()));
  // Only the random method and the Pong collector read it; a method with a
  // count of its own refuses a different one (trainer_registry.cpp), so when
  // the config leaves it out, the resolved config does too.
  e.num_envs_set = c.has("num_envs");
  if (e.num_envs_set) e.num_envs = static_cast<int>(c.integer("num_envs", Range::closed(1, 4096)));
  e.threads = static_cast<int>(c.integer("threads", 1, Range::closed(1, 256)));
  c.finish();
  return e;
}

std::unique_ptr<MultiViewEnv> make_multi_view_env(const EnvConfig& config, const ViewSchedule& schedule) {
  auto env = make_env(config.name, config.options);
  std::vector<std::unique_ptr<View>> views;
  for (const auto& v : config.views) {
    ConfigReader r(v, "env.views");
    views.push_back(make_view_for_env(make_view(r), *env));
  }
  return std::make_unique<MultiViewEnv>(std::move(env), std::move(views), config.view_names, schedule);
}

std::unique_ptr<MultiViewEnv> make_multi_view_env(const EnvConfig& config) {
  return make_multi_view_env(config, config.schedule);
}

}  // namespace mvrl
