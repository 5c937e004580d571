# Streaming set points from a surgeon's console (CRTK servo / interpolate / move): the non-RT
# per-sample checks and ownership (StreamGate), the RT follower that turns samples into the
# desired state at each tick (StreamFollower), and the planner that makes a move a trajectory.
trocar_add_library(stream
  SOURCES src/stream.cpp src/gate.cpp src/follower.cpp src/move.cpp
  PUBLIC_DEPS trocar::trajectory trocar::tick trocar::base
  PRIVATE_DEPS trocar::rt)
