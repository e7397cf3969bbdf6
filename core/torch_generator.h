// An agent's own torch generator: its action sampling, minibatch shuffles and
// replay draws come from it, so what one agent draws depends neither on
// another agent's draws nor on the evaluations between its iterations
// (those, and parameter initialisation, stay on torch's default generator).
#pragma once

#include <cstdint>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

namespace mvrl {

inline at::Generator make_cpu_generator(uint64_t seed) { return at::make_generator<at::CPUGeneratorImpl>(seed); }

// `own` for draws into tensors on the CPU; on another device (CUDA) its
// default generator, since a CPU generator cannot fill a device tensor.
inline c10::optional<at::Generator> generator_for(const at::Generator& own, const torch::Device& device) {
  if (device.is_cpu()) return own;
  return c10::nullopt;
}

}  // namespace mvrl
