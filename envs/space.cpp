#include "envs/space.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mvrl {

Space Space::box(std::vector<int64_t> shape, float low, float high) {
  Space s;
  s.kind = Kind::Box;
  s.shape = std::move(shape);
  const int64_t n = s.flat_size();
  s.low.assign(static_cast<size_t>(n), low);
  s.high.assign(static_cast<size_t>(n), high);
  return s;
}

Space Space::box(std::vector<int64_t> shape, Vec low, Vec high) {
  Space s;
  s.kind = Kind::Box;
  s.shape = std::move(shape);
  if (static_cast<int64_t>(low.size()) != s.flat_size() || low.size() != high.size())
    throw std::invalid_argument("Space::box: bounds do not match the shape");
  s.low = std::move(low);
  s.high = std::move(high);
  return s;
}

Space Space::discrete(int64_t n) {
  if (n <= 0) throw std::invalid_argument("Space::discrete: n must be positive");
  Space s;
  s.kind = Kind::Discrete;
  s.n = n;
  return s;
}

int64_t Space::flat_size() const {
  if (is_discrete()) return 1;
  int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

std::vector<int64_t> flat_sizes(const std::vector<Space>& spaces) {
  std::vector<int64_t> sizes;
  for (const auto& s : spaces) sizes.push_back(s.flat_size());
  return sizes;
}

std::string Space::describe() const {
  std::ostringstream os;
  if (is_discrete()) {
    os << "Discrete(" << n << ")";
  } else {
    os << "Box(";
    for (size_t i = 0; i < shape.size(); ++i) os << shape[i] << (shape.size() == 1 || i + 1 < shape.size() ? "," : "");
    os << ")";
  }
  return os.str();
}

namespace {
// check()'s test without its message: it runs for every action of every
// step, and building an ostringstream costs more than a Cartpole step.
bool accepts(const Space& s, const Vec& x, bool check_bounds) {
  if (s.is_discrete()) {
    if (x.size() != 1) return false;
    const float a = x[0];
    return std::isfinite(a) && std::floor(a) == a && a >= 0 && a < static_cast<float>(s.n);
  }
  if (static_cast<int64_t>(x.size()) != s.flat_size()) return false;
  for (size_t i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i]) || (check_bounds && (x[i] < s.low[i] || x[i] > s.high[i]))) return false;
  return true;
}
}  // namespace

std::string Space::check(const Vec& x, bool check_bounds) const {
  if (accepts(*this, x, check_bounds)) return "";
  std::ostringstream os;
  if (is_discrete()) {
    if (x.size() != 1) {
      os << "expected one integer action in [0, " << n << "), got " << x.size() << " values";
      return os.str();
    }
    os << "expected an integer action in [0, " << n << "), got " << x[0];
    return os.str();
  }
  if (static_cast<int64_t>(x.size()) != flat_size()) {
    os << "expected " << flat_size() << " values for " << describe() << ", got " << x.size();
    return os.str();
  }
  for (size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) {
      os << "element " << i << " is " << x[i] << " (not finite)";
      return os.str();
    }
    if (check_bounds && (x[i] < low[i] || x[i] > high[i])) {
      os << "element " << i << " = " << x[i] << " is outside [" << low[i] << ", " << high[i] << "]";
      return os.str();
    }
  }
  return "";
}

}  // namespace mvrl
