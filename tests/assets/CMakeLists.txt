# Test assets: helpers shared by test executables (never linked into the product).

# trocar::test_alloc (the allocation counter) lives in tools/alloc_counter: trocar-perf uses it too.

# The counter's own test: it must count (so allocation tests can fail), in every build.
trocar_add_gtest(test_alloc_test SOURCES test/allocation_counter_test.cpp DEPS trocar::test_alloc
  TIMEOUT 60)
add_subdirectory(canopen)
add_subdirectory(process)
add_subdirectory(control)
add_subdirectory(runtime)
