// See stop_request.h.
#include "stop_request.h"

#include <ros/ros.h>

#include <csignal>

namespace granular_drag {

namespace {
volatile std::sig_atomic_t g_stop = 0;  // written only by the handler
void onSignal(int) { g_stop = 1; }
}  // namespace

void installStopHandlers() {
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
}

bool stopRequested() { return g_stop != 0 || !ros::ok(); }

}  // namespace granular_drag
