#include "core/signals.h"

#include <csignal>
#include <cstdlib>
#include <unistd.h>

namespace mvrl {

namespace {
volatile std::sig_atomic_t g_signal = 0;

extern "C" void on_signal(int sig) {
  if (g_signal != 0) _exit(128 + sig);  // second signal: give up at once
  g_signal = sig;
  const char msg[] = "\nstop requested: finishing the current step and writing a checkpoint (signal again to abort)\n";
  (void)!write(STDERR_FILENO, msg, sizeof msg - 1);
}
}  // namespace

void install_stop_handler() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // file writes in progress finish instead of failing with EINTR
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGUSR1}) sigaction(sig, &sa, nullptr);
}

bool stop_requested() { return g_signal != 0; }
void request_stop() { g_signal = SIGTERM; }
void clear_stop_request() { g_signal = 0; }
int stop_signal() { return g_signal; }

}  // namespace mvrl
