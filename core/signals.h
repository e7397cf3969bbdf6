// A clean stop on SIGINT, SIGTERM, SIGHUP or SIGUSR1: the handler only sets a
// flag; long loops poll stop_requested() at every boundary where their state
// is complete (a training iteration, an evaluation step), write a
// checkpoint, flush their logs and return. A second signal exits at once.
#pragma once

namespace mvrl {

void install_stop_handler();
bool stop_requested();
void request_stop();        // as if a signal had arrived (tests)
void clear_stop_request();  // forget a stop (tests that stop a run and resume it in one process)
int stop_signal();          // the signal that asked to stop, 0 if none

}  // namespace mvrl
