// Strict JSON configuration: every key is read through a ConfigReader that
// records its JSON path, so an unknown key, a wrong type, a missing required
// key or an out-of-range value is reported as "a.b.c: expected ..., got ...".
// Every value read (including defaults) is copied into resolved(), which is
// what a run saves as its config.json.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace mvrl {

using json = nlohmann::json;

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A closed or open numeric interval, used to validate and to describe values.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  static Range any() { return {}; }
  static Range at_least(double v) { return {v, std::numeric_limits<double>::infinity(), false, false}; }
  static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
  static Range closed(double a, double b) { return {a, b, false, false}; }
  static Range open_closed(double a, double b) { return {a, b, true, false}; }
  static Range open(double a, double b) { return {a, b, true, true}; }

  bool contains(double v) const;
  std::string describe() const;  // "in (0, 1]", "" for any
};

// The name of `value` in a choice table (ConfigReader::choice); throws
// std::invalid_argument for a value the table lacks.
template <class E>
const std::string& choice_name(E value, const std::vector<std::pair<std::string, E>>& names) {
  for (const auto& [name, v] : names)
    if (v == value) return name;
  throw std::invalid_argument("a value with no name in its choice table");
}

// The value named `name` in a choice table; throws std::invalid_argument
// listing the names (for options that come from code, not a config).
template <class E>
E parse_choice(const std::string& what, const std::string& name, const std::vector<std::pair<std::string, E>>& names) {
  std::string known;
  for (const auto& [n, v] : names) {
    if (n == name) return v;
    known += (known.empty() ? "" : ", ") + n;
  }
  throw std::invalid_argument("unknown " + what + " \"" + name + "\" (" + known + ")");
}

class ConfigReader {
 public:
  // `path` is the JSON path of `node` ("" for the root).
  ConfigReader(const json& node, std::string path = "");

  const std::string& path() const { return path_; }
  std::string key_path(const std::string& key) const;
  bool has(const std::string& key) const;

  // Required values (missing key -> error).
  double number(const std::string& key, Range r = Range::any());
  int64_t integer(const std::string& key, Range r = Range::any());
  std::string string(const std::string& key, const std::vector<std::string>& choices = {});

  // Values with defaults (the default is recorded in resolved()).
  double number(const std::string& key, double def, Range r = Range::any());
  int64_t integer(const std::string& key, int64_t def, Range r = Range::any());
  bool boolean(const std::string& key, bool def);
  std::string string(const std::string& key, const std::string& def,
                     const std::vector<std::string>& choices = {});
  std::vector<double> numbers(const std::string& key, const std::vector<double>& def,
                              Range r = Range::any());
  std::vector<std::string> strings(const std::string& key, const std::vector<std::string>& def,
                                   const std::vector<std::string>& choices = {});
  std::vector<int64_t> integers(const std::string& key, const std::vector<int64_t>& def,
                                Range r = Range::any());
  // One of a fixed set of names, returned as its value (an enum): the
  // option is parsed once here, never compared as a string where it is used.
  // `names` lists the accepted names in the order errors list them.
  template <class E>
  E choice(const std::string& key, E def, const std::vector<std::pair<std::string, E>>& names) {
    std::vector<std::string> keys;
    std::string def_name;
    for (const auto& [name, value] : names) {
      keys.push_back(name);
      if (value == def && def_name.empty()) def_name = name;
    }
    const std::string picked = string(key, def_name, keys);
    for (const auto& [name, value] : names)
      if (name == picked) return value;
    fail(key, "no value for \"" + picked + "\"");
  }

  // Nested objects. A child writes its resolved values straight into this
  // reader's resolved tree; whoever parses the child calls its finish().
  ConfigReader object(const std::string& key);  // required
  ConfigReader object_or_empty(const std::string& key);  // absent -> {}
  std::vector<ConfigReader> objects(const std::string& key);  // array of objects, required
  std::vector<ConfigReader> objects_or(const std::string& key, const json& def);

  // Accepts `key` without reading it (so finish() does not call it unknown)
  // and leaves it out of resolved(): a comparison config's section for a
  // method that --set methods=[...] left out.
  void ignore(const std::string& key) { used_.insert(key); }
  // Replaces the resolved value of a key read here: a request that cannot be
  // met is resolved to what is done instead (PPO's fused_update on a model
  // the fused path does not support).
  void set_resolved(const std::string& key, const json& value) { (*out_)[key] = value; }

  // Errors for the first key that was never read. Call once all keys are read.
  void finish() const;

  // The values read so far, defaults included. Owned by the root reader.
  const json& resolved() const { return *out_; }
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

 private:
  ConfigReader(const json& node, std::string path, std::shared_ptr<json> root, json* out);
  const json* find(const std::string& key);
  template <typename T>
  std::vector<T> number_array(const std::string& key, const std::vector<T>& def, Range r);
  std::string got(const json& v) const;

  std::shared_ptr<const json> keep_;  // root only: a copy of the input
  const json* node_;
  std::string path_;
  std::set<std::string> used_;
  std::shared_ptr<json> root_;  // the resolved tree, shared by all readers
  json* out_;                   // this reader's object inside root_
};

// Parses a file strictly: syntax errors name the file and position; a
// duplicate key, or nesting deeper than 64 levels, names its JSON path.
json load_json_file(const std::string& file);
// The same for text; `source` names it in errors.
json parse_json_strict(const std::string& text, const std::string& source);

// Reads the run name `key` (required): it names a directory under runs/, so
// it must be non-empty, without '/', '\\', "..", or control characters.
std::string read_run_name(ConfigReader& c, const std::string& key = "name");

// Applies "a.b.c=value" to `config`; value is parsed as JSON when it parses
// ("3", "true", "[1,2]", "\"s\""), else taken as a string. Intermediate
// objects must exist or be absent (then created); the strict reader later
// rejects keys that the schema does not know.
void apply_override(json& config, const std::string& assignment);

}  // namespace mvrl
