#include "algorithms/trained_run.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "core/checkpoint.h"
#include "core/run_dir.h"

namespace mvrl {
namespace {

namespace fs = std::filesystem;

json read_config(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::invalid_argument("cannot read " + file);
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw std::invalid_argument(file + ": not valid JSON (" + e.what() + ")");
  }
}

bool is_run_dir(const std::string& dir) {
  const std::string file = dir + "/config.json";
  return path_exists(file) && read_config(file).contains("method");
}

// The subdirectories of `dir` whose names pass `keep`, sorted.
std::vector<std::string> subdirs(const std::string& dir, bool (*keep)(const std::string&)) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_directory() && keep(e.path().filename().string())) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

std::string join(const std::vector<std::string>& xs) {
  std::string s;
  for (const auto& x : xs) s += (s.empty() ? "" : ", ") + x;
  return s;
}

bool any_name(const std::string& n) { return !n.empty() && n[0] != '.' && n != "plots" && n != "checkpoints"; }
bool seed_name(const std::string& n) { return n.rfind("seed_", 0) == 0; }

}  // namespace

std::string find_run_dir(const std::string& path, const std::string& method, std::optional<uint64_t> seed) {
  if (!fs::is_directory(path)) throw std::invalid_argument(path + ": no such run directory");
  if (is_run_dir(path)) return path;
  std::string m = method;
  if (m.empty()) {
    std::vector<std::string> methods;
    for (const auto& d : subdirs(path, any_name))
      if (!subdirs(path + "/" + d, seed_name).empty()) methods.push_back(d);
    if (methods.empty()) throw std::invalid_argument(path + ": no method/seed_<s> runs in it");
    if (methods.size() > 1) throw std::invalid_argument(path + ": name the method, one of " + join(methods));
    m = methods.front();
  }
  const std::string mdir = path + "/" + m;
  const auto seeds = subdirs(mdir, seed_name);
  if (seeds.empty()) throw std::invalid_argument(mdir + ": no seed_<s> runs (is \"" + m + "\" a method of this run?)");
  std::string s;
  if (seed) {
    s = "seed_" + std::to_string(*seed);
    if (std::find(seeds.begin(), seeds.end(), s) == seeds.end())
      throw std::invalid_argument(mdir + ": no " + s + " (there are " + join(seeds) + ")");
  } else {
    if (seeds.size() > 1) throw std::invalid_argument(mdir + ": name the seed, one of " + join(seeds));
    s = seeds.front();
  }
  return mdir + "/" + s;
}

int view_index(const std::string& v, const std::vector<std::string>& names, const std::string& what) {
  for (size_t j = 0; j < names.size(); ++j)
    if (names[j] == v) return static_cast<int>(j);
  try {
    size_t used = 0;
    const int j = std::stoi(v, &used);
    if (used == v.size() && j >= 0 && j < static_cast<int>(names.size())) return j;
  } catch (const std::exception&) {
  }
  throw std::invalid_argument(what + ": \"" + v + "\" is not one of the run's views (" + join(names) + ")");
}

TrainedRun load_trained_run(const std::string& run_dir, const std::string& checkpoint) {
  TrainedRun r;
  r.dir = run_dir;
  const std::string config_file = run_dir + "/config.json", checkpoints = run_dir + "/checkpoints";
  if (!path_exists(config_file))
    throw std::invalid_argument(run_dir + ": no config.json (expected a method/seed run directory)");
  r.config = read_config(config_file);
  for (const char* key : {"env", "method", "seed", "total_interactions"})
    if (!r.config.contains(key))
      throw std::invalid_argument(config_file + " has no \"" + key + "\" (expected a method/seed run's config)");
  r.method = r.config["method"].get<std::string>();
  r.seed = r.config["seed"].get<uint64_t>();
  ConfigReader env_reader(r.config["env"], "env");
  r.env = read_env_config(env_reader);
  ConfigReader section(r.config.value(r.method, json::object()), r.method);
  r.trainer = make_trainer(r.method, section,
                           TrainerContext{r.env, r.seed, r.config["total_interactions"].get<int64_t>()});
  r.checkpoint = checkpoint.empty() ? latest_checkpoint(checkpoints) : checkpoint;
  if (r.checkpoint.empty()) throw std::invalid_argument(run_dir + ": no checkpoint in " + checkpoints);
  CheckpointReader ck(r.checkpoint, "policy_learning");
  r.trainer->load(ck);
  return r;
}

}  // namespace mvrl
