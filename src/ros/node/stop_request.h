// The node's stop request: SIGINT (Ctrl-C, what roslaunch sends) and SIGTERM
// (kill, systemd, docker stop) set it, and main() stops the rig *before*
// roscpp shuts down.  roscpp's own SIGINT handler shuts ROS down first, so a
// pending `step` or `reset` call and a running `advance` goal were answered
// after their connections had gone: the caller got a transport error or
// waited forever.  Now they are answered ("rig shutting down") while ROS is
// still up, and then the node unregisters and exits.
#pragma once

namespace granular_drag {

// Installs the handlers (call after ros::init with NoSigintHandler).
void installStopHandlers();
// A signal asked the node to stop, or roscpp is shutting down on its own
// (rosnode kill, the master restarted).  Any thread; the packing's and the
// checkpoint load's hooks poll it.
bool stopRequested();

}  // namespace granular_drag
