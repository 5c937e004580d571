# trocar::test_process: a child process for tests that run the real programs (trocard, trocarctl,
# the tools, node): output in a file, every wait bounded, killed when the test lets go of it.
add_library(trocar_test_process INTERFACE)
add_library(trocar::test_process ALIAS trocar_test_process)
target_include_directories(trocar_test_process INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
