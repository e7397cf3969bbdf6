// Command-line handling shared by the experiment executables:
//   EXE CONFIG.json [--set a.b=v]... [--out DIR] [--overwrite] [--resume RUN_DIR] [--check]
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/config.h"

namespace mvrl {

struct ExperimentArgs {
  std::string config_file;
  std::vector<std::string> overrides;  // "a.b=v"
  std::string out;                     // run directory (default runs/<name>)
  std::string resume;                  // run directory to continue
  bool overwrite = false;              // a fresh run may replace the run directory's old contents
  bool check = false;                  // read the config, build everything, exit without running
  int jobs = 1;                        // independent runs (method x seed) at once, one process each
  std::string worker;                  // internal: "METHOD:SEED", one run of --jobs (the parent holds the lock)
};

// Throws std::invalid_argument naming the bad flag (one line); "--help"
// prints usage and exits 0.
// `parallel_runs`: the executable takes --jobs (and the internal --worker).
ExperimentArgs parse_experiment_args(int argc, char** argv, const std::string& usage, bool parallel_runs = false);

// A config file with its "extends" resolved: {"extends": "base.json", ...}
// is base.json (a path relative to the file, itself possibly extending
// another) with this object's keys on top, objects merged key by key and
// anything else replaced. Any object of the file may extend (a section
// `"ppo": {"extends": "parts/ppo.json", "lr": 0.001}`), and "extends" may
// list several bases, merged in order; the result has no "extends".
json load_config_file(const std::string& file);

// The config file (extends resolved) with every --set applied (for --resume: the run's saved
// config.json, then the overrides).
json load_experiment_config(const ExperimentArgs& args);

// A flag's value as an integer (or number) in [lo, hi]; throws
// std::invalid_argument naming the flag and the text otherwise.
int64_t parse_int_flag(const std::string& flag, const std::string& text, int64_t lo, int64_t hi);
double parse_number_flag(const std::string& flag, const std::string& text, double lo, double hi);
// "KEY=VALUE" assignments (as --set takes them) applied to an empty object.
json parse_key_values(const std::vector<std::string>& assignments, const std::string& flag);

// Runs `body`, turning any exception into one line "PROGRAM: error: ..." on
// stderr (control characters escaped) and exit code 2 (bad input) or 1
// (anything else) instead of a crash.
int run_main(const std::string& program, int (*body)(int, char**), int argc, char** argv);

}  // namespace mvrl
