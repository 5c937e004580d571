find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
trocar_add_executable(trocard SOURCES main.cpp
  DEPS trocar::app trocar::runtime trocar::bridge trocar::process trocar::text CLI11::CLI11 spdlog::spdlog)
