find_package(GTest REQUIRED)

# TROCAR_FUZZ: libFuzzer targets in tests/fuzz (clang only; see tests/fuzz/README.md and
# tools/sanitize.sh). Without it (or with GCC) tests/fuzz builds only its corpus-replay tests.
option(TROCAR_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
if(TROCAR_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "TROCAR_FUZZ=ON needs clang (libFuzzer); ${CMAKE_CXX_COMPILER_ID} builds no fuzzers")
endif()

trocar_add_subdirectories()
