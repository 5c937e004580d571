# The safety supervisor: state machine, commands, fault sources, bumpless mode switch and the
# torque limits applied last. Pure logic, cycle-based (no clock), RT-safe step. It selects the
# controller's law, so it names control::ControlMode (control depends on base and Eigen only).
trocar_add_library(safety
  SOURCES src/config.cpp src/supervisor.cpp
  PUBLIC_DEPS trocar::hal trocar::rt trocar::control)
