// Hostile input through the real executables, each run as a child process
// with a timeout: every config in experiments/configs through --check, a
// few hundred mutated configs, bad command lines, corrupted checkpoints and
// datasets, bad action files; and mvrl_eval on a trained run. Each child must exit (no crash, no hang) with
// status 0, or 1/2 and one line on stderr saying what is wrong. Seeded, so
// a failure reproduces; the mutation that failed is printed.
#include <algorithm>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "algorithms/model_based/model_based_experiment.h"
#include "algorithms/multi_view_model/pong_model.h"
#include "algorithms/policy_learning.h"
#include "core/cli.h"
#include "core/config.h"
#include "envs/pong/collect.h"
#include "core/resume.h"
#include "test_helpers.h"

extern char** environ;

using mvrl::json;
namespace fs = std::filesystem;

namespace {

struct ChildResult {
  int status = -1;  // exit status, when the child exited
  int signal = 0;   // the signal that ended it (a crash), 0 if none
  bool timed_out = false;
  std::string err;  // its stderr (the first 64 KiB)
};

// Runs argv (argv[0] the executable) with stdout discarded, killing it after `timeout_s`.
ChildResult run_child(const std::vector<std::string>& argv, double timeout_s) {
  int pipe_fd[2];
  REQUIRE(::pipe2(pipe_fd, O_CLOEXEC) == 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, pipe_fd[1], STDERR_FILENO);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fd[1]);
  REQUIRE(rc == 0);
  ChildResult r;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  char buf[4096];
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      r.timed_out = true;
      ::kill(pid, SIGKILL);
      break;
    }
    pollfd p{pipe_fd[0], POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
    const ssize_t n = ::read(pipe_fd[0], buf, sizeof buf);
    if (n <= 0) break;  // EOF: the child is done (or closed stderr)
    if (r.err.size() < 65536) r.err.append(buf, static_cast<size_t>(n));
  }
  ::close(pipe_fd[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status) && !r.timed_out) r.signal = WTERMSIG(status);
  if (WIFEXITED(status)) r.status = WEXITSTATUS(status);
  return r;
}

// "" when `r` is an acceptable answer to bad input, else what is wrong.
std::string judge(const ChildResult& r, const std::string& program) {
  if (r.timed_out) return "hung (killed after the timeout)";
  if (r.signal) return "crashed with signal " + std::to_string(r.signal) + " (" + strsignal(r.signal) + "): " + r.err;
  if (r.status == 0) return "";
  if (r.status != 1 && r.status != 2) return "exit status " + std::to_string(r.status) + ": " + r.err;
  if (r.err.empty() || r.err.back() != '\n' || r.err.find('\n') != r.err.size() - 1)
    return "expected one line on stderr, got: " + r.err;
  if (r.err.rfind(program + ": ", 0) != 0) return "the line does not start with \"" + program + ": \": " + r.err;
  return "";
}

std::string bin(const std::string& exe) { return std::string(MVRL_BIN_DIR) + "/" + exe; }
std::string configs_dir() { return std::string(MVRL_SOURCE_DIR) + "/experiments/configs"; }

// Which executable reads which config.
std::string executable_for(const std::string& config_name) {
  if (config_name.rfind("pong_dataset", 0) == 0) return "mvrl_pong_collect";
  if (config_name.rfind("pong_model", 0) == 0) return "mvrl_pong_model";
  if (config_name.rfind("table1", 0) == 0) return "mvrl_model_based";
  return "mvrl_policy_learning";
}

std::string read_file(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}
void write_file(const std::string& f, const std::string& bytes) { std::ofstream(f, std::ios::binary) << bytes; }

// Tallies trials and reports every bad one with how to reproduce it.
struct Tally {
  int trials = 0, ok = 0, refused = 0;
  std::vector<std::string> bad, accepted;
  void add(const ChildResult& r, const std::string& program, const std::string& what) {
    ++trials;
    const std::string verdict = judge(r, program);
    if (!verdict.empty()) bad.push_back(what + ": " + verdict);
    else if (r.status == 0) ++ok, accepted.push_back(what);
    else ++refused;
  }
  void require() const {
    for (const auto& a : accepted) std::printf("accepted: %s\n", a.c_str());
    for (const auto& b : bad) UNSCOPED_INFO(b);
    INFO(trials << " trials: " << ok << " accepted, " << refused << " refused with one line, " << bad.size() << " bad");
    CHECK(bad.empty());
    std::printf("%d trials: %d accepted, %d refused with one line, %zu bad\n", trials, ok, refused, bad.size());
  }
};

// ---- Config mutations ----

// Every path in `j` (JSON pointers), objects and arrays included.
void all_pointers(const json& j, const json::json_pointer& at, std::vector<json::json_pointer>& out) {
  out.push_back(at);
  if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it) all_pointers(*it, at / it.key(), out);
  else if (j.is_array())
    for (size_t i = 0; i < j.size(); ++i) all_pointers(j[i], at / i, out);
}

const std::vector<json>& odd_values() {
  static const std::vector<json> v{
      "x", true, nullptr, json::array(), json::object(), 1.5, -1, 0, -0.0, 1e308, -1e308, 1e19, 9223372036854775807LL,
      9007199254740993LL, json::array({1, 2}), std::string(20000, 'a'), "\u00e9\u2603", json::array({json::object()}),
      json::object({{"a", 1}})};
  return v;
}

// One mutation of `base` (seeded by `rng`); `what` says which.
std::string mutate(const json& base, std::mt19937_64& rng, std::string& what) {
  auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  std::vector<json::json_pointer> ptrs;
  all_pointers(base, json::json_pointer(), ptrs);
  const json::json_pointer p = ptrs[pick(ptrs.size())];
  json j = base;
  const std::string text = base.dump(1);
  switch (pick(11)) {
    case 0:  // delete a key or element
      if (p.empty()) return "";
      j[p.parent_pointer()].is_object() ? (void)j[p.parent_pointer()].erase(p.back())
                                        : j[p.parent_pointer()].erase(static_cast<size_t>(std::stoul(p.back())));
      what = "delete " + p.to_string();
      return j.dump(1);
    case 1: case 2: {  // another value, often of another type
      const json& v = odd_values()[pick(odd_values().size())];
      j[p] = v;
      what = "set " + p.to_string() + " = " + v.dump().substr(0, 40);
      return j.dump(1);
    }
    case 3: {  // a number becomes a non-JSON literal
      if (!j[p].is_number()) return "";
      const char* lit[] = {"NaN", "Infinity", "-Infinity", "nan", "1e400", "0x10", "+1", "01"};
      const std::string l = lit[pick(8)];
      j[p] = "__LITERAL__";
      std::string t = j.dump(1);
      t.replace(t.find("\"__LITERAL__\""), 13, l);
      what = "literal " + l + " at " + p.to_string();
      return t;
    }
    case 4: {  // an unknown key in some object
      if (!j[p].is_object()) return "";
      j[p]["zz_unknown_key"] = 1;
      what = "unknown key in " + p.to_string();
      return j.dump(1);
    }
    case 5: {  // deep nesting
      std::string deep;
      const int d = 50 + static_cast<int>(pick(2000));
      const bool arrays = pick(2) == 0;
      for (int i = 0; i < d; ++i) deep += arrays ? "[" : "{\"a\":";
      deep += "1";
      for (int i = 0; i < d; ++i) deep += arrays ? "]" : "}";
      j[p] = "__DEEP__";
      std::string t = j.dump(1);
      t.replace(t.find("\"__DEEP__\""), 10, deep);
      what = "nesting depth " + std::to_string(d) + " at " + p.to_string();
      return t;
    }
    case 6: {  // truncated
      const size_t at = pick(text.size());
      what = "truncated at byte " + std::to_string(at);
      return text.substr(0, at);
    }
    case 7: {  // binary junk, alone or spliced in
      std::string junk(1 + pick(300), '\0');
      for (auto& c : junk) c = static_cast<char>(rng());
      const size_t at = pick(text.size());
      what = "junk of " + std::to_string(junk.size()) + " bytes at " + std::to_string(at);
      return pick(3) == 0 ? junk : text.substr(0, at) + junk + text.substr(at);
    }
    case 8: {  // a duplicate key
      if (!j[p].is_object() || j[p].empty()) return "";
      const std::string key = j[p].begin().key();
      j[p]["__DUP__"] = 0;
      std::string t = j.dump(1);
      t.replace(t.find("\"__DUP__\""), 9, json(key).dump());
      what = "duplicate key " + key + " in " + p.to_string();
      return t;
    }
    case 9: {  // the top level is not an object
      const char* tops[] = {"", "[]", "null", "1", "\"s\"", "{}", "{", "\xef\xbb\xbf{}", "// only a comment\n"};
      what = "top level replaced";
      return tops[pick(9)];
    }
    default: {  // numbers at the edges
      if (!j[p].is_number()) return "";
      const json edge[] = {-1, 0, 1, 1e15, 1e300, -1e300, 0.5, 4096, 4097, 1e-320, 2147483648LL, -2147483649LL};
      const json& v = edge[pick(12)];
      j[p] = v;
      what = "number " + v.dump() + " at " + p.to_string();
      return j.dump(1);
    }
  }
}

const std::vector<std::string>& config_files() {
  static std::vector<std::string> files = [] {
    std::vector<std::string> f;
    for (const auto& e : fs::directory_iterator(configs_dir()))
      if (e.path().extension() == ".json") f.push_back(e.path().filename().string());
    std::sort(f.begin(), f.end());
    return f;
  }();
  return files;
}

}  // namespace

TEST_CASE("hostile inputs: every config in experiments/configs passes --check", "[hostile]") {
  const std::string dir = mvrl_test::temp_dir("hostile_configs");
  REQUIRE(config_files().size() > 10);
  for (const auto& name : config_files()) {
    const std::string exe = executable_for(name);
    const ChildResult r = run_child({bin(exe), configs_dir() + "/" + name, "--check"}, 120);
    INFO(exe << " " << name << ": " << r.err);
    CHECK(judge(r, exe).empty());
    CHECK(r.status == 0);
  }
}

// The --check of `exe` on `file` in this process, as run_main would report
// it: "" when accepted, else "config error: ...", "error: ..." (bad input)
// or "failure: ..." (any other exception). A crash or hang fails the test.
static std::string check_in_process(const std::string& exe, const std::string& file) {
  mvrl::ExperimentArgs args;
  args.config_file = file;
  args.check = true;
  try {
    if (exe == "mvrl_policy_learning") mvrl::run_policy_learning(args);
    else if (exe == "mvrl_model_based") mvrl::run_model_based(args);
    else if (exe == "mvrl_pong_model") mvrl::run_pong_model(args);
    else {
      mvrl::ConfigReader r(mvrl::load_experiment_config(args));
      mvrl::pong::read_collect_config(r);
    }
    return "";
  } catch (const mvrl::ConfigError& e) {
    return std::string("config error: ") + e.what();
  } catch (const std::invalid_argument& e) {
    return std::string("error: ") + e.what();
  } catch (const std::exception& e) {
    return std::string("failure: ") + e.what();
  }
}

// A config error names where: "a.b[2].c: ..." or "FILE: ...".
static bool names_a_path(const std::string& message) {
  const std::string prefix = "config error: ";
  if (message.rfind(prefix, 0) != 0) return false;
  const std::string rest = message.substr(prefix.size());
  const size_t colon = rest.find(": ");
  return colon != std::string::npos && colon > 0 && rest.substr(0, colon).find(' ') == std::string::npos;
}

// The mutated configs: the bulk in this process (a child costs ~1 s of
// LibTorch start-up), every tenth also through the executable itself.
TEST_CASE("hostile inputs: mutated configs through --check exit cleanly with one line", "[hostile]") {
  const std::string dir = mvrl_test::temp_dir("hostile_fuzz");
  // Small configs of each executable (bullet envs and Pong models cost
  // more per --check, so they get fewer trials).
  const std::vector<std::pair<std::string, int>> bases{
      {"quickstart.json", 80},         {"cartpole_mvpt.json", 30},      {"parking_ddpg_quick.json", 30},
      {"cartpole_mvmb.json", 20},      {"hopper_ppo.json", 20},         {"table1_quick.json", 40},
      {"pong_dataset_quick.json", 40}, {"pong_model_quick.json", 40}};
  std::mt19937_64 rng(20240617);
  Tally children;
  int trials = 0, accepted = 0, config_errors = 0, path_named = 0;
  std::vector<std::string> bad;
  for (const auto& [name, count] : bases) {
    const json base = mvrl::load_config_file(configs_dir() + "/" + name);
    const std::string exe = executable_for(name);
    for (int t = 0; t < count; ++t, ++trials) {
      std::string what, text;
      while (text.empty() && what.empty()) text = mutate(base, rng, what);
      const std::string f = dir + "/trial_" + std::to_string(trials) + ".json";
      write_file(f, text);
      const std::string label = name + " trial " + std::to_string(trials) + " (" + what + ")";
      INFO(label);
      const std::string result = check_in_process(exe, f);
      if (result.empty()) ++accepted;
      else if (result.rfind("config error: ", 0) == 0) ++config_errors;
      if (names_a_path(result)) ++path_named;
      // Anything but a ConfigError or a bad-input error means a check is missing.
      if (!result.empty() && result.rfind("config error: ", 0) != 0 && result.rfind("error: ", 0) != 0)
        bad.push_back(label + ": " + result);
      if (trials % 10 == 0) children.add(run_child({bin(exe), f, "--check"}, 60), exe, label);
    }
  }
  for (const auto& b : bad) UNSCOPED_INFO(b);
  CHECK(bad.empty());
  std::printf("%d mutated configs: %d accepted, %d config errors (%d naming a JSON path or file), %zu other\n",
              trials, accepted, config_errors, path_named, bad.size());
  CHECK(path_named == config_errors);
  children.require();
}

namespace {

int policy_body(int argc, char** argv) { return mvrl::run_policy_learning(mvrl::parse_experiment_args(argc, argv, "")); }
int model_based_body(int argc, char** argv) { return mvrl::run_model_based(mvrl::parse_experiment_args(argc, argv, "")); }
int pong_model_body(int argc, char** argv) { return mvrl::run_pong_model(mvrl::parse_experiment_args(argc, argv, "")); }
int collect_check_body(int argc, char** argv) {  // mvrl_pong_collect up to its --check
  mvrl::ConfigReader r(mvrl::load_experiment_config(mvrl::parse_experiment_args(argc, argv, "")));
  mvrl::pong::read_collect_config(r);
  return 0;
}

// run_main of `body` in this process as program `exe`, its stderr captured.
ChildResult run_body_in_process(const std::string& exe, int (*body)(int, char**), const std::vector<std::string>& argv);

// run_main of `exe`'s body in this process, its stderr captured.
ChildResult run_main_in_process(const std::string& exe, const std::vector<std::string>& argv) {
  int (*body)(int, char**) = exe == "mvrl_policy_learning" ? policy_body
                             : exe == "mvrl_model_based"   ? model_based_body
                             : exe == "mvrl_pong_model"    ? pong_model_body
                                                           : collect_check_body;
  return run_body_in_process(exe, body, argv);
}

ChildResult run_body_in_process(const std::string& exe, int (*body)(int, char**), const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const std::string err_file = mvrl_test::temp_dir("stderr") + "/err.txt";
  std::fflush(stderr);
  const int saved = ::dup(STDERR_FILENO);
  const int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ::dup2(fd, STDERR_FILENO);
  ::close(fd);
  ChildResult r;
  r.status = mvrl::run_main(exe, body, static_cast<int>(argv.size()), args.data());
  std::fflush(stderr);
  ::dup2(saved, STDERR_FILENO);
  ::close(saved);
  r.err = read_file(err_file);
  return r;
}

}  // namespace

namespace {
int torch_error_body(int, char**) {
  TORCH_CHECK(false, "The size of tensor a (2) must match the size of tensor b (6)");
  return 0;
}
}  // namespace

TEST_CASE("hostile inputs: an error raised inside LibTorch is reported on one line, without its stack trace",
          "[hostile]") {
  const ChildResult r = run_body_in_process("mvrl_tool", torch_error_body, {"mvrl_tool"});
  CHECK(r.status == 1);
  CHECK(r.err.find("mvrl_tool: error: The size of tensor a (2) must match the size of tensor b (6)") == 0);
  CHECK(r.err.find("frame #") == std::string::npos);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
}

TEST_CASE("hostile inputs: bad command lines exit cleanly with one line", "[hostile]") {
  const std::string dir = mvrl_test::temp_dir("hostile_cli");
  const std::string cfg = configs_dir() + "/quickstart.json";
  write_file(dir + "/empty.json", "");
  const std::string big(100000, 'x');
  Tally tally;
  for (const std::string exe : {"mvrl_policy_learning", "mvrl_model_based", "mvrl_pong_model", "mvrl_pong_collect"}) {
    const std::vector<std::vector<std::string>> cases{
        {},
        {"--bogus"},
        {cfg, "--set"},
        {cfg, "--set", "novalue"},
        {cfg, "--set", "=1"},
        {cfg, "--set", "a..b=1"},
        {cfg, "--set", ".=1"},
        {cfg, "--set", "name=" + big},
        {cfg, "--set", "env.name.x=1", "--check"},
        {cfg, "--set", "seeds=[-1]", "--check"},
        {cfg, "--set", "methods=[]", "--check"},
        {cfg, "--set", "name=../up", "--check"},
        {cfg, cfg},
        {cfg, "--out"},
        {cfg, "--resume", dir + "/no_such_run"},
        {"--resume", dir + "/no_such_run"},
        {"--resume", dir},
        {cfg, "--overwrite", "--resume", dir},
        {dir + "/missing.json"},
        {dir + "/empty.json"},
        {dir},
        {"/dev/null"},
        {cfg, "--out", "/proc/version/x", "--set", "total_interactions=10"},
        {std::string("\xff\xfe"), "--check"},
        {"--set", "a=1"},
    };
    // In this process through run_main (as the executable would: no case
    // gets as far as running), and the first two as the executable itself.
    for (size_t i = 0; i < cases.size(); ++i) {
      std::vector<std::string> argv{bin(exe)};
      argv.insert(argv.end(), cases[i].begin(), cases[i].end());
      std::string what = exe;
      for (const auto& a : cases[i]) what += " " + a.substr(0, 60);
      tally.add(run_main_in_process(exe, argv), exe, what + " (in process)");
      if (i < 2) tally.add(run_child(argv, 60), exe, what);
    }
  }
  for (const std::vector<std::string>& c : std::vector<std::vector<std::string>>{
           {"mvrl_env"}, {"mvrl_env", "fly"}, {"mvrl_env", "rollout"}, {"mvrl_env", "rollout", "--steps", "-3", "--out", dir + "/t.csv"},
           {"mvrl_env", "rollout", "--steps", "1e99", "--out", dir + "/t.csv"}, {"mvrl_env", "rollout", "--env", "nope", "--out", dir + "/t.csv"},
           {"mvrl_env", "rollout", "--seed", "-1", "--out", dir + "/t.csv"}, {"mvrl_env", "bench", "--num-envs", "0"},
           {"mvrl_env", "rollout", "--env-config", dir + "/empty.json", "--out", dir + "/t.csv"},
           {"mvrl_env", "rollout", "--option", "version=v9", "--out", dir + "/t.csv"},
           {"mvrl_env", "frames", "--env", "pong", "--views", ",,", "--steps", "1", "--out", dir + "/f"},
           {"mvrl_env", "rollout", "--env", "hopper", "--init-joints", "1,nan,2", "--out", dir + "/t.csv"},
           {"mvrl_plot"}, {"mvrl_plot", dir}, {"mvrl_plot", "--tags"}, {"mvrl_plot", dir + "/none"},
           {"mvrl_gp_bench", "--sizes", "x"}, {"mvrl_gp_bench", "--sizes", ""}, {"mvrl_gp_bench", "--bogus"},
           {"mvrl_gp_bench", "--sizes", "-5"}}) {
    std::vector<std::string> argv{bin(c[0])};
    argv.insert(argv.end(), c.begin() + 1, c.end());
    std::string what;
    for (const auto& a : c) what += a.substr(0, 60) + " ";
    tally.add(run_child(argv, 60), c[0], what);
  }
  tally.require();
}

TEST_CASE("hostile inputs: corrupted checkpoints are skipped or refused with one line", "[hostile]") {
  const std::string dir = mvrl_test::temp_dir("hostile_ckpt");
  const std::string exe = "mvrl_policy_learning";
  json c = {{"name", "tiny"}, {"seeds", {0}}, {"threads", 1},
            {"env", {{"name", "cartpole"}, {"num_envs", 2}}},
            {"methods", {"random"}}, {"total_interactions", 200}, {"checkpoint_every", 40},
            {"eval", {{"every", 100}, {"episodes", 2}, {"num_envs", 2}}}, {"plot", false}};
  write_file(dir + "/c.json", c.dump());
  // A run stopped half-way: its two newest checkpoints are what a resume reads.
  c["total_interactions"] = 100;
  write_file(dir + "/half.json", c.dump());
  const ChildResult made = run_child({bin(exe), dir + "/half.json", "--out", dir + "/run"}, 120);
  REQUIRE(made.status == 0);
  {  // the resumed run should go on to 200
    json top = mvrl::load_json_file(dir + "/run/config.json");
    top["total_interactions"] = 200;
    write_file(dir + "/run/config.json", top.dump());
    const std::string seed = dir + "/run/random/seed_0";
    json sc = mvrl::load_json_file(seed + "/config.json");
    sc["total_interactions"] = 200;
    write_file(seed + "/config.json", sc.dump());
    fs::remove(seed + "/summary.json");
  }
  const std::string ck_dir = "/random/seed_0/checkpoints";
  std::vector<std::string> ckpts;  // oldest first
  for (const auto& [n, f] : mvrl::list_checkpoints(dir + "/run" + ck_dir)) ckpts.push_back(fs::path(f).filename().string());
  REQUIRE(ckpts.size() == 2);
  std::mt19937_64 rng(7);
  Tally tally;
  int fallbacks = 0;
  for (int t = 0; t < 12; ++t) {
    const std::string run = dir + "/trial_" + std::to_string(t);
    fs::copy(dir + "/run", run, fs::copy_options::recursive);
    fs::remove(run + "/.lock");
    // Corrupt the newest, and in every fourth trial both.
    std::string what;
    for (size_t k = ckpts.size(); k-- > 0;) {
      if (k + 1 < ckpts.size() && t % 4 != 3) break;
      const std::string f = run + ck_dir + "/" + ckpts[k];
      std::string bytes = read_file(f);
      switch (t % 3) {
        case 0:
          bytes.resize(rng() % bytes.size());
          what += " truncated " + ckpts[k];
          break;
        case 1:
          for (int i = 0; i < 1 + static_cast<int>(rng() % 8); ++i) bytes[rng() % bytes.size()] ^= static_cast<char>(1 << (rng() % 8));
          what += " bit-flipped " + ckpts[k];
          break;
        default:
          bytes = read_file(configs_dir() + "/quickstart.json");
          what += " foreign " + ckpts[k];
      }
      write_file(f, bytes);
    }
    const ChildResult r = run_child({bin(exe), "--resume", run}, 120);
    if (r.status == 0 && r.err.find("cannot resume from") != std::string::npos) ++fallbacks;
    // Every corrupt file was noticed: the resumed run fell back, or said none could be read.
    if (r.status == 0) CHECK(r.err.find("cannot resume from") != std::string::npos);
    else CHECK(r.err.find("no checkpoint can be read") != std::string::npos);
    // One line is required of a failure, but a resume that falls back says more: judge only failures' format.
    ChildResult last_line = r;
    if (r.status != 0) last_line.err = r.err.substr(r.err.rfind('\n', r.err.size() - 2) + 1);
    tally.add(last_line, exe, "resume with" + what);
  }
  tally.require();
  CHECK(fallbacks == 9);
}

TEST_CASE("hostile inputs: corrupted Pong datasets are refused with one line", "[hostile]") {
  const std::string dir = mvrl_test::temp_dir("hostile_dataset");
  json collect = mvrl::load_json_file(configs_dir() + "/pong_dataset_quick.json");
  collect["episodes"] = 2;
  collect["env"]["num_envs"] = 1;
  collect["env"]["threads"] = 1;
  collect["env"]["options"]["max_episode_steps"] = 20;
  write_file(dir + "/collect.json", collect.dump());
  REQUIRE(run_child({bin("mvrl_pong_collect"), dir + "/collect.json", "--out", dir + "/data"}, 120).status == 0);
  const std::string good = read_file(dir + "/data/dataset.mvds");
  REQUIRE(good.size() > 1000);
  json model = mvrl::load_json_file(configs_dir() + "/pong_model_quick.json");
  model["data"] = {{"file", dir + "/bad.mvds"}};
  model["validation_data"] = {{"file", dir + "/data/dataset.mvds"}};
  write_file(dir + "/model.json", model.dump());
  std::mt19937_64 rng(11);
  Tally tally;
  for (int t = 0; t < 30; ++t) {
    std::string bytes = good, what;
    switch (t % 5) {
      case 0: bytes.resize(rng() % bytes.size()); what = "truncated"; break;
      case 1: bytes[rng() % 32] ^= static_cast<char>(1 << (rng() % 8)); what = "header bit flip"; break;
      case 2: bytes[32 + rng() % 32] ^= static_cast<char>(1 << (rng() % 8)); what = "chunk header bit flip"; break;
      case 3: bytes[rng() % bytes.size()] ^= static_cast<char>(1 << (rng() % 8)); what = "bit flip"; break;
      default:
        for (size_t i = 8; i < 32; ++i) bytes[i] = static_cast<char>(rng());
        what = "random header fields";
    }
    write_file(dir + "/bad.mvds", bytes);
    const std::vector<std::string> argv{bin("mvrl_pong_model"), dir + "/model.json", "--check"};
    const std::string label = "dataset " + what + " (trial " + std::to_string(t) + ")";
    tally.add(run_main_in_process("mvrl_pong_model", argv), "mvrl_pong_model", label + " in process");
    if (t % 10 == 0) tally.add(run_child(argv, 60), "mvrl_pong_model", label);
  }
  tally.require();
}

TEST_CASE("hostile inputs: bad action files for mvrl_env rollout exit cleanly with one line", "[hostile]") {
  const std::string dir = mvrl_test::temp_dir("hostile_actions");
  std::string junk(2000, '\0');
  std::mt19937_64 rng(3);
  for (auto& ch : junk) ch = static_cast<char>(rng());
  const std::vector<std::pair<std::string, std::string>> files{
      {"empty", ""}, {"nan", "nan\n"}, {"huge", "1e50\n"}, {"negative", "-1\n"}, {"fraction", "0.5\n"},
      {"out_of_range", "2\n"}, {"two_dims", "1,0\n"}, {"inf", "inf\n"}, {"text", "left\n"}, {"junk", junk},
      {"long_line", std::string(1 << 20, '1') + "\n"}, {"many_columns", [] { std::string s; for (int i = 0; i < 10000; ++i) s += "0,"; return s + "0\n"; }()},
      {"ok", "0\n1\n0\n"}, {"comments", "# header\n\n1\n"}, {"crlf", "1\r\n0\r\n"}};
  Tally tally;
  for (const char* env : {"cartpole", "pendulum"}) {
    for (const auto& [name, text] : files) {
      // A Box action space: the cases that differ from a discrete one.
      if (std::string(env) == "pendulum" && name != "nan" && name != "inf" && name != "two_dims" && name != "ok") continue;
      write_file(dir + "/" + name + ".txt", text);
      tally.add(run_child({bin("mvrl_env"), "rollout", "--env", env, "--actions", dir + "/" + name + ".txt", "--out",
                           dir + "/t.csv"},
                          60),
                "mvrl_env", std::string(env) + " actions " + name);
    }
  }
  tally.require();
}

TEST_CASE("mvrl_eval: a trained run's test returns are its final evaluation's, and it records the episode", "[eval]") {
  const std::string dir = mvrl_test::temp_dir("mvrl_eval");
  const std::string run = dir + "/run";
  const ChildResult trained =
      run_child({bin("mvrl_policy_learning"), configs_dir() + "/cartpole_ppo.json", "--set", "methods=[\"ppo\"]",
                 "--set", "seeds=[0]", "--set", "total_interactions=4096", "--set", "eval.every=2048", "--set",
                 "eval.episodes=4", "--out", run},
                120);
  REQUIRE(judge(trained, "mvrl_policy_learning") == "");
  REQUIRE(trained.status == 0);
  const ChildResult evaluated = run_child({bin("mvrl_eval"), run, "--json", dir + "/eval.json", "--video",
                                           dir + "/episode.avi", "--frame", dir + "/frame.png", "--view", "noisy"},
                                          120);
  INFO(evaluated.err);
  REQUIRE(evaluated.status == 0);
  const json summary = json::parse(read_file(run + "/ppo/seed_0/summary.json"));
  const json eval = json::parse(read_file(dir + "/eval.json"));
  CHECK(eval["views"]["noisy"]["mean_return"].get<double>() ==
        Approx(summary["final_eval_return"]["noisy"].get<double>()).margin(1e-9));
  CHECK(eval["views"]["noisy"]["returns"].size() == 4);
  CHECK_FALSE(eval["views"].contains("original"));  // --view picks one
  // The video holds a frame per step plus the first; the PNG is a picture.
  const int64_t length = eval["recorded"]["length"].get<int64_t>();
  CHECK(length > 0);
  cv::VideoCapture video(dir + "/episode.avi");
  REQUIRE(video.isOpened());
  int64_t frames = 0;
  for (cv::Mat f; video.read(f);) ++frames;
  CHECK(frames == length + 1);
  const cv::Mat png = cv::imread(dir + "/frame.png");
  CHECK_FALSE(png.empty());
  // The same episode as MP4 (mp4v).
  const ChildResult mp4 = run_child({bin("mvrl_eval"), run, "--view", "noisy", "--episodes", "1", "--video",
                                     dir + "/episode.mp4", "--json", dir + "/mp4.json"},
                                    120);
  INFO(mp4.err);
  REQUIRE(mp4.status == 0);
  CHECK(json::parse(read_file(dir + "/mp4.json"))["recorded"]["length"] == length);
  cv::VideoCapture mp4_video(dir + "/episode.mp4");
  REQUIRE(mp4_video.isOpened());
  int64_t mp4_frames = 0;
  for (cv::Mat f; mp4_video.read(f);) ++mp4_frames;
  CHECK(mp4_frames == length + 1);
  // Both views without --view, and the same numbers for the noisy one.
  const ChildResult both = run_child({bin("mvrl_eval"), run, "--json", dir + "/both.json"}, 120);
  REQUIRE(both.status == 0);
  const json b = json::parse(read_file(dir + "/both.json"));
  CHECK(b["views"]["original"]["mean_return"].get<double>() ==
        Approx(summary["final_eval_return"]["original"].get<double>()).margin(1e-9));
  CHECK(b["views"]["noisy"]["returns"] == eval["views"]["noisy"]["returns"]);
  // The recorded episode is test episode 0 (env 0's first), or env E's first with --record-env E.
  CHECK(eval["recorded"]["return"].get<double>() == Approx(eval["views"]["noisy"]["returns"][0].get<double>()));
  const ChildResult third = run_child({bin("mvrl_eval"), run, "--json", dir + "/third.json", "--frame",
                                       dir + "/third.png", "--view", "noisy", "--record-env", "2"},
                                      120);
  REQUIRE(third.status == 0);
  const json t = json::parse(read_file(dir + "/third.json"));
  CHECK(t["recorded"]["env"] == 2);
  CHECK(t["recorded"]["return"].get<double>() == Approx(eval["views"]["noisy"]["returns"][2].get<double>()));

  // Bad input: one line, exit 1 or 2, never a crash.
  Tally tally;
  for (const std::vector<std::string>& c : std::vector<std::vector<std::string>>{
           {}, {"--bogus"}, {dir + "/nowhere"}, {run, "--view", "sideways"}, {run, "--failure", "2"},
           {run, "--video", dir + "/episode.gif"}, {run, "--method", "dqn"}, {run, "--seed", "9"},
           {run, "--checkpoint", dir + "/eval.json"}, {run, "--frame-step", "3"}, {run, "--episodes", "0"},
           {run, "--record-env", "1"}, {run, "--frame", dir + "/x.png", "--record-env", "4"}}) {  // 4 episodes: test envs 0-3
    std::vector<std::string> argv{bin("mvrl_eval")};
    argv.insert(argv.end(), c.begin(), c.end());
    std::string what = "mvrl_eval";
    for (const auto& a : c) what += " " + a;
    const ChildResult r = run_child(argv, 60);
    if (r.status == 0) FAIL_CHECK(what + ": accepted");
    tally.add(r, "mvrl_eval", what);
  }
  tally.require();
}
