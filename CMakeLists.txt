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

# trocar::version: "trocar_version.hpp" with TROCAR_VERSION, the project version and the commit
# (refreshed at every build, see cmake/TrocarVersion.cmake).
set(TROCAR_VERSION_HEADER ${PROJECT_BINARY_DIR}/generated/version/trocar_version.hpp)
add_custom_target(trocar_version_header
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${TROCAR_VERSION_HEADER}
          -DBASE=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/TrocarVersion.cmake
  BYPRODUCTS ${TROCAR_VERSION_HEADER}
  COMMENT "trocar version header")
add_library(trocar_version INTERFACE)
add_library(trocar::version ALIAS trocar_version)
target_include_directories(trocar_version INTERFACE
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated/version>)
add_dependencies(trocar_version trocar_version_header)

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
