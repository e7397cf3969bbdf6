// Observation and action spaces, as in Gymnasium: Box (a float array with
// per-element bounds) and Discrete (integers 0..n-1, carried as one float).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace mvrl {

using Vec = std::vector<float>;

struct Space {
  enum class Kind { Box, Discrete };
  Kind kind = Kind::Box;
  std::vector<int64_t> shape;  // Box: the array shape; Discrete: {}
  Vec low, high;               // Box: one bound per element (flat)
  int64_t n = 0;               // Discrete: number of values

  static Space box(std::vector<int64_t> shape, float low, float high);
  static Space box(std::vector<int64_t> shape, Vec low, Vec high);
  static Space discrete(int64_t n);

  bool is_discrete() const { return kind == Kind::Discrete; }
  // Elements of one sample: product of shape (Box), 1 (Discrete).
  int64_t flat_size() const;
  // As a tensor dimension of a policy input/output: flat_size (Box), n (Discrete).
  int64_t dim() const { return is_discrete() ? n : flat_size(); }
  std::string describe() const;  // "Box(4,)", "Discrete(2)"

  // "" when `x` is a valid sample, else what is wrong with it ("expected 3 values, got 2").
  std::string check(const Vec& x, bool check_bounds = true) const;
};

// Each space's flat_size(), in order (the widths of a multi-view observation's views).
std::vector<int64_t> flat_sizes(const std::vector<Space>& spaces);

constexpr float kInf = std::numeric_limits<float>::infinity();

}  // namespace mvrl
