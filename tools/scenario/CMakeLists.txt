# The paper's comparison as a client of the daemon (used by trocar-demo, trocarctl and tests).
trocar_add_library(scenario SOURCES src/paper_run.cpp
  PUBLIC_DEPS trocar::runtime trocar::reference trocar::trajectory)

# The whole arm in simulated time (trocar-bench arm, the whole-arm tests): the daemon's loop on
# the sim backend built from a DaemonConfig, measured against the plant's truth.
trocar_add_library(scenario_arm SOURCES src/arm_run.cpp
  PUBLIC_DEPS trocar::app trocar::runtime trocar::reference trocar::trajectory
  PRIVATE_DEPS trocar::sim_bus trocar::plant)
