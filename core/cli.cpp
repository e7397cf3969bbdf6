#include "core/cli.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <stdexcept>

#include <c10/util/Exception.h>

namespace mvrl {

int64_t parse_int_flag(const std::string& flag, const std::string& text, int64_t lo, int64_t hi) {
  size_t used = 0;
  long long x = 0;
  try {
    x = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || x < lo || x > hi)
    throw std::invalid_argument(flag + ": expected an integer in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "], got \"" + text.substr(0, 40) + "\"");
  return x;
}

double parse_number_flag(const std::string& flag, const std::string& text, double lo, double hi) {
  size_t used = 0;
  double x = 0;
  try {
    x = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(x) || x < lo || x > hi)
    throw std::invalid_argument(flag + ": expected a number in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "], got \"" + text.substr(0, 40) + "\"");
  return x;
}

json parse_key_values(const std::vector<std::string>& assignments, const std::string& flag) {
  json out = json::object();
  for (const auto& a : assignments) {
    try {
      apply_override(out, a);
    } catch (const std::exception& e) {
      throw std::invalid_argument(flag + " " + a + ": " + e.what());
    }
  }
  return out;
}

ExperimentArgs parse_experiment_args(int argc, char** argv, const std::string& usage, bool parallel_runs) {
  ExperimentArgs a;
  const std::string see = " (see --help)";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const std::string& flag) -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(flag + ": missing value" + see);
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::cout << usage << "\n";
      std::exit(0);
    } else if (arg == "--set") {
      a.overrides.push_back(value(arg));
    } else if (arg.rfind("--set=", 0) == 0) {
      a.overrides.push_back(arg.substr(6));
    } else if (arg == "--out") {
      a.out = value(arg);
    } else if (arg == "--resume") {
      a.resume = value(arg);
    } else if (arg == "--overwrite") {
      a.overwrite = true;
    } else if (arg == "--check") {
      a.check = true;
    } else if (parallel_runs && (arg == "--jobs" || arg == "-j")) {
      a.jobs = static_cast<int>(parse_int_flag(arg, value(arg), 1, 256));
    } else if (parallel_runs && arg == "--worker") {
      a.worker = value(arg);
    } else if (!arg.empty() && arg[0] == '-') {
      throw std::invalid_argument("unknown option " + arg + see);
    } else if (a.config_file.empty()) {
      a.config_file = arg;
    } else {
      throw std::invalid_argument("unexpected argument " + arg + " (config already given: " + a.config_file + ")" +
                                  see);
    }
  }
  if (a.config_file.empty() && a.resume.empty()) throw std::invalid_argument("missing CONFIG (or --resume RUN_DIR)" + see);
  if (!a.resume.empty() && !a.config_file.empty())
    throw std::invalid_argument("--resume RUN_DIR continues the run's own config.json; drop " + a.config_file + see);
  if (!a.resume.empty() && (!a.out.empty() || a.overwrite))
    throw std::invalid_argument("--resume RUN_DIR writes into RUN_DIR; --out and --overwrite are for fresh runs" + see);
  if (!a.worker.empty() && a.resume.empty())
    throw std::invalid_argument("--worker is internal to --jobs: it runs one run of a run directory given by --resume" + see);
  if (a.overwrite && a.out.empty() && a.config_file.empty())
    throw std::invalid_argument("--overwrite needs a fresh run (CONFIG)" + see);
  return a;
}

namespace {

// `over` on top of `base`: objects merged key by key, anything else replaced.
void merge_into(json& base, const json& over) {
  if (!base.is_object() || !over.is_object()) {
    base = over;
    return;
  }
  for (auto it = over.begin(); it != over.end(); ++it) {
    if (base.contains(it.key())) merge_into(base[it.key()], it.value());
    else base[it.key()] = it.value();
  }
}

json load_extending(const std::string& file, std::vector<std::string>& chain);

// Resolves every "extends" in `node` (at JSON path `where` of `file`), the
// deepest first: an object holding "extends" (a path relative to `file`, or
// a list of them) becomes its bases merged in order with its own keys on top.
void resolve_extends(json& node, const std::string& file, const std::string& where, std::vector<std::string>& chain) {
  if (node.is_array()) {
    for (size_t i = 0; i < node.size(); ++i) resolve_extends(node[i], file, where + "[" + std::to_string(i) + "]", chain);
    return;
  }
  if (!node.is_object()) return;
  for (auto it = node.begin(); it != node.end(); ++it)
    if (it.key() != "extends") resolve_extends(it.value(), file, where.empty() ? it.key() : where + "." + it.key(), chain);
  if (!node.contains("extends")) return;
  const std::string key = where.empty() ? "extends" : where + ".extends";
  const json& spec = node["extends"];
  std::vector<std::string> bases;
  if (spec.is_string()) bases.push_back(spec.get<std::string>());
  if (spec.is_array())
    for (const auto& b : spec)
      if (b.is_string()) bases.push_back(b.get<std::string>());
  const bool valid = !bases.empty() && (spec.is_string() || bases.size() == spec.size()) &&
                     std::none_of(bases.begin(), bases.end(), [](const std::string& b) { return b.empty(); });
  if (!valid)
    throw ConfigError(file + ": " + key + ": expected the path of a config file (relative to this one) or a list of them");
  json merged = json::object();
  for (const auto& b : bases) {
    const std::string base_path = (std::filesystem::path(file).parent_path() / b).string();
    json base;
    try {
      base = load_extending(base_path, chain);
    } catch (const ConfigError& e) {
      throw ConfigError(file + ": " + key + ": " + e.what());  // which extends led there
    }
    if (!base.is_object()) throw ConfigError(base_path + ": expected a JSON object at the top level (" + file + ": " + key + ")");
    merge_into(merged, base);
  }
  node.erase("extends");
  merge_into(merged, node);
  node = std::move(merged);
}

json load_extending(const std::string& file, std::vector<std::string>& chain) {
  const std::string canonical = std::filesystem::weakly_canonical(file).string();
  for (const auto& f : chain)
    if (f == canonical) throw ConfigError(file + ": \"extends\" goes round in a circle back to this file");
  // `chain` holds the files being read, outermost first: a file may serve as a base twice, not within itself.
  chain.push_back(canonical);
  json config = load_json_file(file);
  resolve_extends(config, file, "", chain);
  chain.pop_back();
  return config;
}

}  // namespace

json load_config_file(const std::string& file) {
  std::vector<std::string> chain;
  return load_extending(file, chain);
}

json load_experiment_config(const ExperimentArgs& args) {
  json config = args.resume.empty() ? load_config_file(args.config_file)
                                    : load_json_file(args.resume + "/config.json");
  if (!config.is_object()) throw ConfigError("config: expected a JSON object at the top level");
  for (const auto& o : args.overrides) apply_override(config, o);
  return config;
}

namespace {

// One line, whatever the message holds (a bad key or value may carry newlines).
std::string one_line(const std::string& s) {
  std::string out;
  const size_t kMax = 4000;  // a huge bad value stays readable
  for (unsigned char c : s.size() > kMax ? s.substr(0, kMax) + "..." : s) {
    if (c == '\n') out += "\\n";
    else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

}  // namespace

int run_main(const std::string& program, int (*body)(int, char**), int argc, char** argv) {
  try {
    return body(argc, argv);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: config error: %s\n", program.c_str(), one_line(e.what()).c_str());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), one_line(e.what()).c_str());
    return 2;
  } catch (const c10::Error& e) {
    // what() would append LibTorch's stack trace (as core/checkpoint.cpp does, keep the message).
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), one_line(e.what_without_backtrace()).c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), one_line(e.what()).c_str());
    return 1;
  }
}

}  // namespace mvrl
