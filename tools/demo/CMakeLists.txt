find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
# The main job: the daemon in-process on the simulated arm, tracking the paper's references.
trocar_add_executable(trocar-demo SOURCES main.cpp
  DEPS trocar::scenario trocar::app trocar::process CLI11::CLI11 spdlog::spdlog)
# The control core alone on a single simulated joint.
trocar_add_executable(trocar-joint-demo SOURCES single_joint.cpp
  DEPS trocar::control trocar::plant CLI11::CLI11)
