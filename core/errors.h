// Errors that the run loop (core/run_loop.h) treats apart from the rest.
#pragma once

#include <stdexcept>

namespace mvrl {

// A loss or gradient norm that is NaN or infinite: the step is not taken,
// so the parameters stay finite; the run loop stops that run and keeps its
// last good checkpoint.
class NonFiniteLoss : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace mvrl
