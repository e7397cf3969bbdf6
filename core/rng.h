// Seeding. One experiment `seed` drives everything: torch's generator and one
// independent stream per env (and per view inside an env), derived with
// splitmix64 so that stream i of seed s never depends on how many other
// streams exist. The distributions are written out here (not <random>'s) so
// that a seed gives the same numbers with any standard library.
#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace mvrl {

// splitmix64 finaliser: a well-mixed 64-bit hash.
uint64_t mix64(uint64_t x);

// The seed of stream `stream` (env index, view index, ...) under `seed`.
uint64_t derive_seed(uint64_t seed, uint64_t stream);

class Rng {
 public:
  explicit Rng(uint64_t seed = 0) { reseed(seed); }
  void reseed(uint64_t seed) {
    engine_.seed(mix64(seed));
    has_spare_ = false;
  }

  uint64_t next_u64() { return engine_(); }
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int64_t integer(int64_t n);  // uniform in [0, n)
  double normal();             // standard normal (Marsaglia polar method)
  double normal(double mean, double std) { return mean + std * normal(); }
  bool bernoulli(double p) { return uniform() < p; }

  // Full state, for checkpoints.
  std::string state() const;
  void set_state(const std::string& s);

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace mvrl
