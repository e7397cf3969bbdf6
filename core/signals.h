// A clean stop on SIGINT/SIGTERM: the handler only sets a flag; long loops
// poll stop_requested(), write a checkpoint, flush their logs and return.
// A second signal exits at once.
#pragma once

namespace mvrl {

void install_stop_handler();
bool stop_requested();
void request_stop();  // as if a signal had arrived (tests)
int stop_signal();    // the signal that asked to stop, 0 if none

}  // namespace mvrl
