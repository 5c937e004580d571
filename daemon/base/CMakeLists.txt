# The neutral base every component may use (drivers too): the one configuration error and value
# formatter, and the one clock helper (trocar/base/clock.hpp, header only, RT-safe).
trocar_add_library(base SOURCES src/config_error.cpp)
