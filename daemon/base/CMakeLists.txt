# The neutral base every component may use (drivers too): the one configuration error and value
# formatter, the checks every per-joint config list shares, and the one clock helper
# (trocar/base/clock.hpp, header only, RT-safe).
trocar_add_library(base SOURCES src/config_error.cpp src/joint_checks.cpp)
