# systemd integration (sd_notify, watchdog) and logging setup for the daemon's non-RT threads.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(spdlog REQUIRED)
trocar_add_library(process
  SOURCES src/notify.cpp src/logging.cpp
  PUBLIC_DEPS spdlog::spdlog
  PRIVATE_DEPS PkgConfig::SYSTEMD trocar::text)
