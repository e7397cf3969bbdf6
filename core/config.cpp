#include "core/config.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <type_traits>

namespace mvrl {

namespace {

std::string fmt_num(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream os;
  os << v;
  return os.str();
}

const json& empty_object() {
  static const json e = json::object();
  return e;
}

}  // namespace

bool Range::contains(double v) const {
  if (std::isnan(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

std::string Range::describe() const {
  const bool lo_inf = std::isinf(lo), hi_inf = std::isinf(hi);
  if (lo_inf && hi_inf) return "";
  if (hi_inf) return (lo_open ? "> " : ">= ") + fmt_num(lo);
  if (lo_inf) return (hi_open ? "< " : "<= ") + fmt_num(hi);
  return std::string("in ") + (lo_open ? "(" : "[") + fmt_num(lo) + ", " + fmt_num(hi) +
         (hi_open ? ")" : "]");
}

ConfigReader::ConfigReader(const json& node, std::string path)
    : keep_(std::make_shared<const json>(node)),
      node_(keep_.get()),
      path_(std::move(path)),
      root_(std::make_shared<json>(json::object())),
      out_(root_.get()) {
  if (!node_->is_object())
    throw ConfigError((path_.empty() ? std::string("config") : path_) +
                      ": expected an object, got " + got(*node_));
}

ConfigReader::ConfigReader(const json& node, std::string path, std::shared_ptr<json> root,
                           json* out)
    : node_(&node), path_(std::move(path)), root_(std::move(root)), out_(out) {
  if (!node_->is_object()) throw ConfigError(path_ + ": expected an object, got " + got(*node_));
}

std::string ConfigReader::key_path(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

bool ConfigReader::has(const std::string& key) const { return node_->contains(key); }

void ConfigReader::fail(const std::string& key, const std::string& what) const {
  throw ConfigError(key_path(key) + ": " + what);
}

std::string ConfigReader::got(const json& v) const {
  std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  const char* type = v.is_string()            ? "string"
                     : v.is_boolean()         ? "boolean"
                     : v.is_number_integer()  ? "integer"
                     : v.is_number()          ? "number"
                     : v.is_array()           ? "array"
                     : v.is_object()          ? "object"
                                              : "null";
  if (v.is_string() || v.is_boolean() || v.is_null()) return s;
  if (v.is_number()) return s;
  return std::string(type) + " " + s;
}

const json* ConfigReader::find(const std::string& key) {
  used_.insert(key);
  auto it = node_->find(key);
  return it == node_->end() ? nullptr : &*it;
}

namespace {

void check_number(const ConfigReader& r, const std::string& key, const json& v, Range range,
                  bool integer, const std::string& got) {
  const std::string kind = integer ? "an integer" : "a number";
  const std::string desc = range.describe();
  const std::string expected = "expected " + kind + (desc.empty() ? "" : " " + desc);
  bool ok_type = integer ? (v.is_number_integer() ||
                            (v.is_number_float() && std::floor(v.get<double>()) == v.get<double>() &&
                             std::isfinite(v.get<double>())))
                         : v.is_number();
  if (!ok_type) r.fail(key, expected + ", got " + got);
  if (!range.contains(v.get<double>())) r.fail(key, expected + ", got " + got);
}

// The value of an integer-typed (already range-checked) JSON number, which
// must be one an int64 holds exactly: a casted double beyond 2^63 is
// undefined behaviour, and one written as a float beyond 2^53 may not be the
// integer that was written.
int64_t exact_integer(const ConfigReader& r, const std::string& key, const json& v, const std::string& got) {
  constexpr double kExact = 9007199254740992.0;  // 2^53
  if (v.is_number_unsigned()) {
    const uint64_t u = v.get<uint64_t>();
    if (u > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
      r.fail(key, "expected an integer that a 64-bit signed integer holds, got " + got);
    return static_cast<int64_t>(u);
  }
  if (v.is_number_integer()) return v.get<int64_t>();
  const double d = v.get<double>();
  if (!(std::abs(d) < kExact))
    r.fail(key, "expected an integer written without exponent or fraction (a float beyond 2^53 is not exact), got " +
                    got);
  return static_cast<int64_t>(d);
}

}  // namespace

double ConfigReader::number(const std::string& key, Range r) {
  const json* v = find(key);
  if (!v) fail(key, "missing required number" + (r.describe().empty() ? "" : " " + r.describe()));
  check_number(*this, key, *v, r, false, got(*v));
  (*out_)[key] = v->get<double>();
  return v->get<double>();
}

int64_t ConfigReader::integer(const std::string& key, Range r) {
  const json* v = find(key);
  if (!v) fail(key, "missing required integer" + (r.describe().empty() ? "" : " " + r.describe()));
  check_number(*this, key, *v, r, true, got(*v));
  const int64_t i = exact_integer(*this, key, *v, got(*v));
  (*out_)[key] = i;
  return i;
}

std::string ConfigReader::string(const std::string& key, const std::vector<std::string>& choices) {
  const json* v = find(key);
  if (!v) fail(key, "missing required string");
  return string(key, std::string(), choices);
}

double ConfigReader::number(const std::string& key, double def, Range r) {
  const json* v = find(key);
  if (!v) {
    (*out_)[key] = def;
    return def;
  }
  return number(key, r);
}

int64_t ConfigReader::integer(const std::string& key, int64_t def, Range r) {
  const json* v = find(key);
  if (!v) {
    (*out_)[key] = def;
    return def;
  }
  return integer(key, r);
}

bool ConfigReader::boolean(const std::string& key, bool def) {
  const json* v = find(key);
  if (!v) {
    (*out_)[key] = def;
    return def;
  }
  if (!v->is_boolean()) fail(key, "expected true or false, got " + got(*v));
  (*out_)[key] = v->get<bool>();
  return v->get<bool>();
}

std::string ConfigReader::string(const std::string& key, const std::string& def,
                                 const std::vector<std::string>& choices) {
  const json* v = find(key);
  std::string s = def;
  if (v) {
    if (!v->is_string()) {
      std::string expected = "expected a string";
      if (!choices.empty()) expected = "expected one of";
      if (!choices.empty())
        for (size_t i = 0; i < choices.size(); ++i)
          expected += (i ? ", \"" : " \"") + choices[i] + "\"";
      fail(key, expected + ", got " + got(*v));
    }
    s = v->get<std::string>();
  }
  if (!choices.empty()) {
    bool ok = false;
    for (const auto& c : choices) ok = ok || c == s;
    if (!ok) {
      std::string expected = "expected one of";
      for (size_t i = 0; i < choices.size(); ++i)
        expected += (i ? ", \"" : " \"") + choices[i] + "\"";
      fail(key, expected + ", got " + got(json(s)));
    }
  }
  (*out_)[key] = s;
  return s;
}

// Arrays of numbers, element by element, each error naming its index.
template <typename T>
std::vector<T> ConfigReader::number_array(const std::string& key, const std::vector<T>& def, Range r) {
  constexpr bool integer = std::is_integral<T>::value;
  const json* v = find(key);
  if (!v) {
    (*out_)[key] = def;
    return def;
  }
  const std::string desc = r.describe();
  if (!v->is_array())
    fail(key, std::string("expected an array of ") + (integer ? "integers" : "numbers") +
                  (desc.empty() ? "" : " " + desc) + ", got " + got(*v));
  std::vector<T> out;
  for (size_t i = 0; i < v->size(); ++i) {
    const std::string k = key + "[" + std::to_string(i) + "]";
    check_number(*this, k, (*v)[i], r, integer, got((*v)[i]));
    if constexpr (integer)
      out.push_back(static_cast<T>(exact_integer(*this, k, (*v)[i], got((*v)[i]))));
    else
      out.push_back(static_cast<T>((*v)[i].get<double>()));
  }
  (*out_)[key] = out;
  return out;
}

std::vector<double> ConfigReader::numbers(const std::string& key, const std::vector<double>& def, Range r) {
  return number_array(key, def, r);
}

std::vector<int64_t> ConfigReader::integers(const std::string& key, const std::vector<int64_t>& def, Range r) {
  return number_array(key, def, r);
}

std::vector<std::string> ConfigReader::strings(const std::string& key,
                                              const std::vector<std::string>& def,
                                              const std::vector<std::string>& choices) {
  const json* v = find(key);
  if (!v) {
    (*out_)[key] = def;
    return def;
  }
  std::string expected = "expected an array of strings";
  if (!choices.empty()) {
    expected += " from";
    for (size_t i = 0; i < choices.size(); ++i) expected += (i ? ", \"" : " \"") + choices[i] + "\"";
  }
  if (!v->is_array()) fail(key, expected + ", got " + got(*v));
  std::vector<std::string> out;
  for (size_t i = 0; i < v->size(); ++i) {
    const std::string k = key + "[" + std::to_string(i) + "]";
    const json& e = (*v)[i];
    bool ok = e.is_string();
    if (ok && !choices.empty()) ok = std::find(choices.begin(), choices.end(), e.get<std::string>()) != choices.end();
    if (!ok) fail(k, expected + ", got " + got(e));
    out.push_back(e.get<std::string>());
  }
  (*out_)[key] = out;
  return out;
}

ConfigReader ConfigReader::object(const std::string& key) {
  const json* v = find(key);
  if (!v) fail(key, "missing required object");
  if (!v->is_object()) fail(key, "expected an object, got " + got(*v));
  json& slot = (*out_)[key] = json::object();
  return ConfigReader(*v, key_path(key), root_, &slot);
}

ConfigReader ConfigReader::object_or_empty(const std::string& key) {
  const json* v = find(key);
  if (v && !v->is_object()) fail(key, "expected an object, got " + got(*v));
  json& slot = (*out_)[key] = json::object();
  return ConfigReader(v ? *v : empty_object(), key_path(key), root_, &slot);
}

std::vector<ConfigReader> ConfigReader::objects(const std::string& key) {
  const json* v = find(key);
  if (!v) fail(key, "missing required array of objects");
  return objects_or(key, json());
}

std::vector<ConfigReader> ConfigReader::objects_or(const std::string& key, const json& def) {
  const json* v = find(key);
  std::shared_ptr<const json> keep;
  if (!v) {
    keep = std::make_shared<const json>(def);
    v = keep.get();
  }
  if (!v->is_array()) fail(key, "expected an array of objects, got " + got(*v));
  // Size the resolved array first: element pointers must stay valid.
  json& slot = (*out_)[key] = json::array();
  for (size_t i = 0; i < v->size(); ++i) slot.push_back(json::object());
  std::vector<ConfigReader> out;
  for (size_t i = 0; i < v->size(); ++i) {
    const std::string p = key_path(key) + "[" + std::to_string(i) + "]";
    if (!(*v)[i].is_object()) throw ConfigError(p + ": expected an object, got " + got((*v)[i]));
    out.push_back(ConfigReader((*v)[i], p, root_, &slot[i]));
    out.back().keep_ = keep;
  }
  return out;
}

void ConfigReader::finish() const {
  for (auto it = node_->begin(); it != node_->end(); ++it) {
    if (!used_.count(it.key())) {
      std::string known;
      for (const auto& k : used_) known += (known.empty() ? "" : ", ") + k;
      throw ConfigError(key_path(it.key()) + ": unknown key" +
                        (known.empty() ? std::string() : " (known keys here: " + known + ")"));
    }
  }
}

namespace {

constexpr int kMaxDepth = 64;

// Tracks where the parser is, for duplicate keys and nesting depth: what
// nlohmann accepts silently (the last duplicate wins) or recursively (a
// deeply nested value overflows the stack when printed or destroyed).
class StrictParse {
 public:
  explicit StrictParse(std::string source) : source_(std::move(source)) {}

  bool operator()(int depth, json::parse_event_t event, const json& parsed) {
    using E = json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        element_started();
        if (depth >= kMaxDepth)
          throw ConfigError(where() + ": nesting deeper than " + std::to_string(kMaxDepth) + " levels");
        frames_.push_back({event == E::object_start, {}, {}, 0});
        break;
      case E::object_end:
      case E::array_end:
        if (!frames_.empty()) frames_.pop_back();
        break;
      case E::key: {
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) throw ConfigError(where() + ": duplicate key");
        break;
      }
      case E::value:
        element_started();
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool object;
    std::set<std::string> keys;
    std::string key;  // objects: the key being read
    size_t count;     // arrays: elements begun so far
  };
  void element_started() {
    if (!frames_.empty() && !frames_.back().object) ++frames_.back().count;
  }
  // The JSON path of the current element ("env.views[1].name").
  std::string where() const {
    std::string p;
    for (const auto& f : frames_) {
      if (f.object) p += (p.empty() ? "" : ".") + f.key;
      else p += "[" + std::to_string(f.count == 0 ? 0 : f.count - 1) + "]";
    }
    return p.empty() ? source_ : p;
  }

  std::string source_;
  std::vector<Frame> frames_;
};

}  // namespace

json parse_json_strict(const std::string& text, const std::string& source) {
  try {
    return json::parse(text, StrictParse(source), /*allow_exceptions=*/true, /*ignore_comments=*/true);
  } catch (const json::exception& e) {
    // parse_error, and out_of_range for a number beyond a double ("1e400").
    throw ConfigError(source + ": invalid JSON: " + e.what());
  }
}

json load_json_file(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ConfigError(file + ": cannot open config file");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(file + ": cannot read config file");
  try {
    return parse_json_strict(ss.str(), file);
  } catch (const ConfigError& e) {
    // Duplicate keys and deep nesting name the JSON path; say which file too.
    const std::string what = e.what();
    if (what.rfind(file + ":", 0) == 0) throw;
    throw ConfigError(file + ": " + what);
  }
}

namespace {
// A string value for an error message: quoted, escaped, at most 60 characters.
std::string quoted(const std::string& s) {
  return json(s.size() > 60 ? s.substr(0, 57) + "..." : s).dump(-1, ' ', false, json::error_handler_t::replace);
}
}  // namespace

std::string read_run_name(ConfigReader& c, const std::string& key) {
  const std::string name = c.string(key);
  bool control = false;
  for (unsigned char ch : name) control = control || ch < 0x20 || ch == 0x7f;
  if (name.empty() || name.size() > 200 || name.find_first_of("/\\") != std::string::npos ||
      name.find("..") != std::string::npos || control)
    c.fail(key, "expected a directory name (1-200 characters, no '/', '\\', \"..\" or control characters), got " +
                    quoted(name));
  return name;
}

void apply_override(json& config, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set " + assignment + ": expected KEY.PATH=VALUE");
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  json value;
  try {
    value = parse_json_strict(text, "--set " + path);
  } catch (const ConfigError& e) {
    // A bare word is a string; a duplicate key or deep nesting is an error.
    const std::string what = e.what();
    if (what.find("invalid JSON") == std::string::npos) throw;
    value = text;
  }
  // The path: keys separated by dots, each followed by any number of array
  // indices ("env.views[1].noise_std"); an index must name an existing element.
  json* node = &config;
  std::string walked;
  size_t start = 0;
  auto fail = [&](const std::string& why) { throw ConfigError("--set " + assignment + ": " + why); };
  while (true) {
    const auto dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    const bool last_part = dot == std::string::npos;
    const auto bracket = part.find('[');
    const std::string key = part.substr(0, bracket);
    if (key.empty()) fail("empty key in path");
    std::vector<size_t> indices;
    for (size_t b = bracket; b != std::string::npos;) {
      const auto close = part.find(']', b);
      const std::string digits = close == std::string::npos ? "" : part.substr(b + 1, close - b - 1);
      if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos)
        fail("\"" + part + "\": expected KEY[INDEX] with INDEX a non-negative integer");
      indices.push_back(static_cast<size_t>(std::stoul(digits)));
      b = close + 1 < part.size() ? close + 1 : std::string::npos;
      if (b != std::string::npos && part[b] != '[') fail("\"" + part + "\": unexpected text after ]");
    }
    if (!node->is_object())
      fail((walked.empty() ? std::string("the config") : walked) + " is not an object, so it has no key \"" + key + "\"");
    walked += (walked.empty() ? "" : ".") + key;
    if (last_part && indices.empty()) {
      (*node)[key] = value;
      return;
    }
    node = &(*node)[key];
    for (size_t k = 0; k < indices.size(); ++k) {
      if (!node->is_array()) fail(walked + " is not an array, so it has no element " + std::to_string(indices[k]));
      if (indices[k] >= node->size())
        fail(walked + " has " + std::to_string(node->size()) + " elements, so no element " + std::to_string(indices[k]));
      walked += "[" + std::to_string(indices[k]) + "]";
      node = &(*node)[indices[k]];
    }
    if (last_part) {
      *node = value;
      return;
    }
    if (node->is_null()) *node = json::object();
    start = dot + 1;
  }
}

}  // namespace mvrl
