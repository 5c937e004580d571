# The daemon's runtime: the fixed-rate control loop and the service loop around it. It knows no
# backend, no DDS and no config file: trocar::app composes it with those.
find_package(Threads REQUIRED)

trocar_add_library(runtime
  SOURCES src/loop_config.cpp src/control_loop.cpp src/service.cpp
  PUBLIC_DEPS trocar::control trocar::trajectory trocar::safety trocar::rt trocar::hal
              trocar::tick trocar::stream Threads::Threads
  PRIVATE_DEPS trocar::process trocar::text)
