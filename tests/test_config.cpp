#include <filesystem>
#include <fstream>

#include "core/cli.h"
#include "core/config.h"
#include "test_helpers.h"

using mvrl::ConfigError;
using mvrl::ConfigReader;
using mvrl::json;
using mvrl::Range;

namespace {

// A schema in the style of an experiment section.
struct Ppo {
  double clip = 0.2;
  int64_t epochs = 10;
  std::string activation = "tanh";
  bool norm_adv = true;
  std::vector<int64_t> hidden;
};

Ppo read_ppo(const json& root) {
  ConfigReader c(root);
  auto p = c.object("ppo");
  Ppo out;
  out.clip = p.number("clip", 0.2, Range::open_closed(0, 1));
  out.epochs = p.integer("epochs", 10, Range::closed(1, 1000));
  out.activation = p.string("activation", std::string("tanh"), {"tanh", "relu"});
  out.norm_adv = p.boolean("norm_adv", true);
  out.hidden = p.integers("hidden", {64, 64}, Range::at_least(1));
  p.finish();
  c.finish();
  return out;
}

void expect_error(const json& j, const std::string& text) {
  INFO(j.dump());
  MVRL_REQUIRE_THROWS_CONTAINING(read_ppo(j), text);
}

}  // namespace

TEST_CASE("config: defaults are filled in and recorded", "[config]") {
  json j = {{"ppo", json::object()}};
  ConfigReader c(j);
  auto p = c.object("ppo");
  REQUIRE(p.number("clip", 0.2, Range::open_closed(0, 1)) == Approx(0.2));
  REQUIRE(p.integer("epochs", 10) == 10);
  p.finish();
  c.finish();
  REQUIRE(c.resolved()["ppo"]["clip"] == 0.2);
  REQUIRE(c.resolved()["ppo"]["epochs"] == 10);
}

TEST_CASE("config: good values are read", "[config]") {
  const Ppo p = read_ppo({{"ppo", {{"clip", 0.1}, {"epochs", 4}, {"activation", "relu"}, {"hidden", {32}}}}});
  REQUIRE(p.clip == Approx(0.1));
  REQUIRE(p.epochs == 4);
  REQUIRE(p.activation == "relu");
  REQUIRE(p.hidden == std::vector<int64_t>{32});
}

TEST_CASE("config: bad inputs name the JSON path and what was expected", "[config]") {
  expect_error({{"ppo", {{"clip", "abc"}}}}, "ppo.clip: expected a number in (0, 1], got \"abc\"");
  expect_error({{"ppo", {{"clip", 0}}}}, "ppo.clip: expected a number in (0, 1], got 0");
  expect_error({{"ppo", {{"clip", 1.5}}}}, "ppo.clip: expected a number in (0, 1], got 1.5");
  expect_error({{"ppo", {{"epochs", 2.5}}}}, "ppo.epochs: expected an integer in [1, 1000], got 2.5");
  expect_error({{"ppo", {{"epochs", 0}}}}, "ppo.epochs: expected an integer in [1, 1000], got 0");
  expect_error({{"ppo", {{"epochs", true}}}}, "ppo.epochs: expected an integer");
  expect_error({{"ppo", {{"activation", "gelu"}}}}, "ppo.activation: expected one of \"tanh\", \"relu\", got \"gelu\"");
  expect_error({{"ppo", {{"activation", 3}}}}, "ppo.activation: expected one of");
  expect_error({{"ppo", {{"norm_adv", "yes"}}}}, "ppo.norm_adv: expected true or false, got \"yes\"");
  expect_error({{"ppo", {{"hidden", 64}}}}, "ppo.hidden: expected an array of integers >= 1, got 64");
  expect_error({{"ppo", {{"hidden", {64, 0}}}}}, "ppo.hidden[1]: expected an integer >= 1, got 0");
  expect_error({{"ppo", {{"clp", 0.1}}}}, "ppo.clp: unknown key");
  expect_error({{"ppo", json::object()}, {"extra", 1}}, "extra: unknown key");
  expect_error(json::object(), "ppo: missing required object");
  expect_error({{"ppo", 3}}, "ppo: expected an object, got 3");
}

TEST_CASE("config: required values and nested arrays of objects", "[config]") {
  json j = {{"views", {{{"type", "identity"}}, {{"type", 7}}}}};
  ConfigReader c(j);
  auto views = c.objects("views");
  REQUIRE(views.size() == 2);
  REQUIRE(views[0].string("type", std::vector<std::string>{}) == "identity");
  MVRL_REQUIRE_THROWS_CONTAINING(views[1].string("type", std::vector<std::string>{}),
                                 "views[1].type: expected a string, got 7");
  ConfigReader d(json{{"a", 1}});
  MVRL_REQUIRE_THROWS_CONTAINING(d.number("b", Range::any()), "b: missing required number");
}

TEST_CASE("config: --set overrides apply with the same checks", "[config]") {
  json j = {{"ppo", {{"clip", 0.2}}}};
  mvrl::apply_override(j, "ppo.clip=0.3");
  mvrl::apply_override(j, "ppo.activation=relu");  // bare word -> string
  mvrl::apply_override(j, "ppo.hidden=[8,8]");
  const Ppo p = read_ppo(j);
  REQUIRE(p.clip == Approx(0.3));
  REQUIRE(p.activation == "relu");
  REQUIRE(p.hidden == std::vector<int64_t>{8, 8});

  mvrl::apply_override(j, "ppo.clip=abc");
  expect_error(j, "ppo.clip: expected a number in (0, 1], got \"abc\"");
  json k = {{"ppo", {{"clip", 0.2}}}};
  mvrl::apply_override(k, "ppo.typo=1");
  expect_error(k, "ppo.typo: unknown key");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::apply_override(k, "novalue"), "expected KEY.PATH=VALUE");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::apply_override(k, "ppo.clip.x=1"), "ppo.clip is not an object, so it has no key \"x\"");
}

TEST_CASE("config: --set reaches into arrays by index", "[config]") {
  json j = {{"env", {{"views", json::array({{{"name", "a"}}, {{"name", "b"}, {"noise_std", 0.1}}})}}},
            {"grid", json::array({json::array({1, 2}), json::array({3, 4})})}};
  mvrl::apply_override(j, "env.views[1].noise_std=0.2");
  mvrl::apply_override(j, "env.views[0].type=pad");
  mvrl::apply_override(j, "grid[1][0]=30");
  REQUIRE(j["env"]["views"][1]["noise_std"].get<double>() == Approx(0.2));
  REQUIRE(j["env"]["views"][0]["type"] == "pad");
  REQUIRE(j["grid"] == json::array({json::array({1, 2}), json::array({30, 4})}));
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::apply_override(j, "env.views[2].name=c"),
                                 "env.views has 2 elements, so no element 2");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::apply_override(j, "env[0]=1"), "env is not an array");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::apply_override(j, "env.views[x]=1"), "INDEX a non-negative integer");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::apply_override(j, "env.views[-1]=1"), "INDEX a non-negative integer");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::apply_override(j, "env.views[0]x=1"), "unexpected text after ]");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::apply_override(j, "[0]=1"), "empty key");
}

TEST_CASE("config: extends composes a config from a base file", "[config]") {
  const std::string dir = mvrl_test::temp_dir("config_extends");
  std::filesystem::create_directories(dir + "/base");
  std::ofstream(dir + "/base/root.json") << R"({"name": "root", "ppo": {"lr": 0.001, "clip": 0.2}, "seeds": [0, 1]})";
  std::ofstream(dir + "/base/middle.json") << R"({"extends": "root.json", "ppo": {"clip": 0.1}})";
  std::ofstream(dir + "/child.json") << R"({"extends": "base/middle.json", "name": "child", "seeds": [5]})";
  const json c = mvrl::load_config_file(dir + "/child.json");
  // Objects merge key by key; anything else (a number, an array) is replaced.
  REQUIRE(c == json::parse(R"({"name": "child", "ppo": {"lr": 0.001, "clip": 0.1}, "seeds": [5]})"));
  mvrl::ExperimentArgs args;
  args.config_file = dir + "/child.json";
  args.overrides = {"ppo.lr=0.01"};
  REQUIRE(mvrl::load_experiment_config(args)["ppo"]["lr"].get<double>() == Approx(0.01));

  std::ofstream(dir + "/loop_a.json") << R"({"extends": "loop_b.json"})";
  std::ofstream(dir + "/loop_b.json") << R"({"extends": "loop_a.json"})";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/loop_a.json"), "goes round in a circle");
  std::ofstream(dir + "/missing.json") << R"({"extends": "nowhere.json"})";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/missing.json"), "nowhere.json");
  std::ofstream(dir + "/number.json") << R"({"extends": 3})";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/number.json"), "extends: expected the path");
}

TEST_CASE("config: a section extends a part file, several bases merge in order", "[config]") {
  const std::string dir = mvrl_test::temp_dir("config_extends_sections");
  std::filesystem::create_directories(dir + "/parts");
  std::ofstream(dir + "/parts/ppo.json") << R"({"lr": 0.001, "clip": 0.2, "hidden": [64, 64]})";
  std::ofstream(dir + "/parts/small.json") << R"({"extends": "ppo.json", "hidden": [16]})";
  std::ofstream(dir + "/parts/env.json") << R"({"env": {"name": "cartpole"}, "seeds": [0]})";
  std::ofstream(dir + "/parts/eval.json") << R"({"eval": {"episodes": 3}, "seeds": [1, 2]})";
  // The same part serves three sections and a nested one; a later base wins over an earlier one.
  std::ofstream(dir + "/c.json") << R"({"extends": ["parts/env.json", "parts/eval.json"], "name": "c",
      "ppo": {"extends": "parts/ppo.json"}, "mv-mf": {"extends": "parts/ppo.json", "clip": 0.1},
      "mv-pt": {"ppo": {"extends": "parts/small.json"}, "views": [{"extends": "parts/ppo.json"}]}})";
  const json c = mvrl::load_config_file(dir + "/c.json");
  REQUIRE(c == json::parse(R"({"env": {"name": "cartpole"}, "eval": {"episodes": 3}, "seeds": [1, 2], "name": "c",
      "ppo": {"lr": 0.001, "clip": 0.2, "hidden": [64, 64]}, "mv-mf": {"lr": 0.001, "clip": 0.1, "hidden": [64, 64]},
      "mv-pt": {"ppo": {"lr": 0.001, "clip": 0.2, "hidden": [16]},
                "views": [{"lr": 0.001, "clip": 0.2, "hidden": [64, 64]}]}})"));
  // Errors name the file and the JSON path of the bad "extends".
  std::ofstream(dir + "/bad_list.json") << R"({"ppo": {"extends": ["parts/ppo.json", 4]}})";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/bad_list.json"), "bad_list.json: ppo.extends: expected the path");
  std::ofstream(dir + "/empty_list.json") << R"({"ppo": {"extends": []}})";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/empty_list.json"), "ppo.extends: expected the path");
  std::ofstream(dir + "/parts/array.json") << R"([1, 2])";
  std::ofstream(dir + "/not_object.json") << R"({"eval": {"extends": "parts/array.json"}})";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/not_object.json"), "not_object.json: eval.extends)");
  std::ofstream(dir + "/parts/self.json") << R"({"inner": {"extends": "self.json"}})";
  std::ofstream(dir + "/cycle.json") << R"({"ppo": {"extends": "parts/self.json"}})";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/cycle.json"), "goes round in a circle");
  // An error inside a base names the extends that led to it.
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/cycle.json"), "cycle.json: ppo.extends: ");
  std::ofstream(dir + "/missing_part.json") << R"({"eval": {"extends": "parts/nowhere.json"}})";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/missing_part.json"), "missing_part.json: eval.extends: ");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_config_file(dir + "/missing_part.json"), "nowhere.json");
}

TEST_CASE("config: a broken JSON file names the file", "[config]") {
  const std::string dir = mvrl_test::temp_dir("config");
  const std::string f = dir + "/bad.json";
  std::ofstream(f) << "{\"a\": 1,,}";
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_json_file(f), f + ": invalid JSON");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::load_json_file(dir + "/missing.json"), "cannot open config file");
}

TEST_CASE("config: duplicate keys, deep nesting and numbers beyond a double are errors naming where", "[config]") {
  const std::string dir = mvrl_test::temp_dir("config_strict");
  auto load = [&](const std::string& text) {
    const std::string f = dir + "/c.json";
    std::ofstream(f) << text;
    return mvrl::load_json_file(f);
  };
  MVRL_REQUIRE_THROWS_CONTAINING(load(R"({"ppo": {"clip": 0.1, "clip": 0.2}})"), "ppo.clip: duplicate key");
  MVRL_REQUIRE_THROWS_CONTAINING(load(R"({"env": {"views": [{"name": "a"}, {"name": "b", "name": "c"}]}})"),
                                 "env.views[1].name: duplicate key");
  MVRL_REQUIRE_THROWS_CONTAINING(load(R"({"a": 1, "a": 1})"), "a: duplicate key");
  // The same key in sibling objects is no duplicate.
  REQUIRE(load(R"({"x": {"a": 1}, "y": {"a": 2}, "z": [{"a": 1}, {"a": 2}]})")["y"]["a"] == 2);
  MVRL_REQUIRE_THROWS_CONTAINING(load(std::string(100, '[') + std::string(100, ']')), "nesting deeper than 64");
  MVRL_REQUIRE_THROWS_CONTAINING(load(R"({"total_interactions": 1e400})"), "invalid JSON");
  MVRL_REQUIRE_THROWS_CONTAINING(load(R"({"lr": NaN})"), "invalid JSON");
  MVRL_REQUIRE_THROWS_CONTAINING(load(R"({"lr": Infinity})"), "invalid JSON");
  json j = json::object();
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::apply_override(j, R"(ppo={"a":1,"a":2})"), "a: duplicate key");
}

TEST_CASE("config: integers must be ones an int64 holds exactly", "[config]") {
  auto read = [](const std::string& text) {
    ConfigReader c(mvrl::parse_json_strict(text, "test"));
    const int64_t v = c.integer("n", Range::at_least(1));
    c.finish();
    return v;
  };
  REQUIRE(read(R"({"n": 9223372036854775807})") == INT64_MAX);
  REQUIRE(read(R"({"n": 1e15})") == 1000000000000000);
  MVRL_REQUIRE_THROWS_CONTAINING(read(R"({"n": 9223372036854775808})"), "n: expected an integer that a 64-bit");
  MVRL_REQUIRE_THROWS_CONTAINING(read(R"({"n": 18446744073709551616})"), "n: expected an integer written without");
  MVRL_REQUIRE_THROWS_CONTAINING(read(R"({"n": 1e19})"), "n: expected an integer written without");
  MVRL_REQUIRE_THROWS_CONTAINING(read(R"({"n": 9007199254740993.0})"), "n: expected an integer written without");
  ConfigReader arr(json::parse(R"({"v": [1, 1e300]})"));
  MVRL_REQUIRE_THROWS_CONTAINING(arr.integers("v", {}, Range::any()), "v[1]: expected an integer written without");
}

TEST_CASE("config: a run name is a plain directory name", "[config]") {
  auto name = [](const std::string& n) {
    ConfigReader c(json{{"name", n}});
    return mvrl::read_run_name(c);
  };
  REQUIRE(name("cartpole_ppo-2.v1") == "cartpole_ppo-2.v1");
  for (const std::string& bad : std::vector<std::string>{"", "a/b", "..", "x..y", "a\\b", "/abs", "a\nb"}) {
    INFO(bad);
    MVRL_REQUIRE_THROWS_CONTAINING(name(bad), "name: expected a directory name");
  }
}

TEST_CASE("config: a choice is read into its enum once, and its name is what the resolved config records", "[config]") {
  enum class Colour { kRed, kGreen };
  const std::vector<std::pair<std::string, Colour>> names{{"red", Colour::kRed}, {"green", Colour::kGreen}};
  {
    ConfigReader c(json{{"colour", "green"}});
    REQUIRE(c.choice("colour", Colour::kRed, names) == Colour::kGreen);
    REQUIRE(c.resolved()["colour"] == "green");
  }
  {
    ConfigReader c(json::object());
    REQUIRE(c.choice("colour", Colour::kGreen, names) == Colour::kGreen);  // the default, recorded by name
    REQUIRE(c.resolved()["colour"] == "green");
  }
  ConfigReader bad(json{{"env", {{"colour", "blue"}}}});
  auto env = bad.object("env");
  MVRL_REQUIRE_THROWS_CONTAINING(env.choice("colour", Colour::kRed, names),
                                 "env.colour: expected one of \"red\", \"green\", got \"blue\"");
  REQUIRE(mvrl::choice_name(Colour::kGreen, names) == "green");
  REQUIRE(mvrl::parse_choice("colour", "red", names) == Colour::kRed);
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::parse_choice("colour", "blue", names), "unknown colour \"blue\" (red, green)");
}
