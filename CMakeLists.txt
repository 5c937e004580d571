cmake_minimum_required(VERSION 3.25)
project(trocar VERSION 0.1.0 DESCRIPTION "Real-time joint-control daemon of a laparoscopic surgical robot"
        LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every executable lands in build/bin, every library in build/lib.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

option(TROCAR_WERROR "Treat warnings as errors (CI)" OFF)
option(TROCAR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TROCAR_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
set(TROCAR_SANITIZE "" CACHE STRING "Sanitizers to build with: address,undefined | thread | empty")

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(TrocarTargets)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

if(TROCAR_BUILD_TESTS)
  enable_testing()
endif()

# Components. Each folder adds its own libraries (trocar::<name>) and executables.
add_subdirectory(daemon)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(idl)
add_subdirectory(tools)
add_subdirectory(systemd)
if(TROCAR_BUILD_TESTS)
  add_subdirectory(tests)
endif()
include(TrocarInstall)
include(TrocarBuildEdges)  # fails the configuration if a promised build edge is broken
