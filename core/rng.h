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

// Every named stream derived from a seed, in one place. A stream's number
// is the one its user always passed, so seeds give the numbers they gave
// before the names existed; streams that take an index (an agent, a view,
// a rollout) add it to their base, so bases are spaced apart. Streams of
// different owners may share a number: an env derives from its own seed,
// an experiment from the run seed, the Pong experiments from theirs.
enum class RngStream : uint64_t {
  // From a multi-view env's seed (MultiViewEnv::reset).
  kBaseEnv = 0,             // the wrapped env
  kViewNoise = 1,           // + view index: each view's own noise
  kViewSchedule = 1000003,  // which views are present (dropout, failures)
  // From a run's seed (trainers and the experiment loops).
  kRandomPolicyEnvs = 17,   // the random baseline's envs
  kTrainEnvs = 31,          // the agents' training envs (+ agent index for one agent per view)
  kRandomRollouts = 41,     // MV-PT and MV-MB random rollouts (D_rand)
  kMpcEnv = 43,             // MV-MB's training env
  kEpisodeResets = 1000,    // + episode index: MV-PT target episodes, model-based training rollouts
  kEvalEnvs = 7777,         // + view index: the test envs of each view
  kRobustnessEval = 9999,   // the robustness sweep's test envs
  kDataParallelRank = 5000, // + rank: a data-parallel rank's torch generator (rank 0 keeps the run's seed)
  // From an agent's seed (its training envs' seed).
  kAgent = 6000,            // + data-parallel rank: the agent's own torch generator (core/torch_generator.h);
                            // its envs take indices 0, 1, ... of the same seed, so below 6,000 envs per agent
  // From a Pong dataset or model experiment's seed.
  kPongPairModel = 0,       // + partner view index: the pair's torch generator
  kPongPairData = 100,      // + partner view index: its training sequences
  kPongValidation = 200,    // the held-out sequences, the same for every pair
  kPongBenchmark = 300,     // the benchmark's sequences
  kWorldModelsTorch = 400,  // World Models' torch generator
  kWorldModelsData = 401,   // World Models' training sequences
  kPongCenterInputs = 500,  // the encoder's input offsets
  kPongCollectPolicy = 777, // the collecting policy's actions
  // From a tool's --seed.
  kObsStatsRandom = 1,      // mvrl_obs_stats: random-action episodes
  kObsStatsPolicy = 2,      // mvrl_obs_stats: the trained policy's episodes
  kEnvToolActions = 424242, // mvrl_env: random actions of rollout, frames and bench
};

// derive_seed(seed, stream's number + index).
inline uint64_t derive_seed(uint64_t seed, RngStream stream, uint64_t index = 0) {
  return derive_seed(seed, static_cast<uint64_t>(stream) + index);
}

// A data-parallel rank's torch seed: rank 0 keeps `seed` (a one-process run
// draws what it always drew), rank r > 0 its own stream.
inline uint64_t rank_seed(uint64_t seed, int rank) {
  return rank == 0 ? seed : derive_seed(seed, RngStream::kDataParallelRank, static_cast<uint64_t>(rank));
}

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
