# Joint trajectories: validation, quintic/cubic interpolation, stitching, tolerances, hold, and the
# wait-free non-RT → RT handoff (TrajectoryManager).
trocar_add_library(trajectory
  SOURCES src/polynomial.cpp src/limits.cpp src/plan.cpp src/manager.cpp
  PUBLIC_DEPS trocar::rt)
