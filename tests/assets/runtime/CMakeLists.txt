# The control loop's fault injector (runtime::FaultInjector) for the fault matrix, the soak and
# the watchdog test, and trocard built with it: `trocard-fault-hooks` is the shipped main.cpp plus
# hidden --test-stall-* options. The shipped trocard installs no injector and has no such option.
trocar_add_library(test_loop_faults SOURCES src/loop_faults.cpp src/stall_hold_client.cpp
  PUBLIC_DEPS trocar::runtime
  PRIVATE_DEPS trocar::test_control_access)

find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
trocar_add_executable(trocard-fault-hooks SOURCES ${PROJECT_SOURCE_DIR}/daemon/trocard/main.cpp
  DEPS trocar::app trocar::runtime trocar::bridge trocar::process trocar::text
       trocar::test_loop_faults CLI11::CLI11 spdlog::spdlog)
target_compile_definitions(trocard-fault-hooks PRIVATE TROCARD_FAULT_HOOKS=1)
