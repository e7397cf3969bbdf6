// Torch-facing half of core/runtime.h.
#pragma once

#include <torch/torch.h>

#include "core/runtime.h"

namespace mvrl {

// The device chosen by init_runtime(); every module and tensor of a run lives there.
torch::Device runtime_device();

}  // namespace mvrl
