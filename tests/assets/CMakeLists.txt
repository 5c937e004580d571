# Test assets: helpers shared by test executables (never linked into the product).

# Counts heap allocations by replacing operator new/delete (and, outside sanitizer builds, malloc
# & co). Link it into a test executable to prove that an RT path allocates nothing.
trocar_add_library(test_alloc SOURCES src/allocation_counter.cpp)
if(TROCAR_SANITIZE)
  # Sanitizer runtimes own malloc: count the operator new family only (see the header).
  target_compile_definitions(trocar_test_alloc PRIVATE TROCAR_TEST_ALLOC_NEW_ONLY=1)
endif()

# The counter's own test: it must count (so allocation tests can fail), in every build.
trocar_add_gtest(test_alloc_test SOURCES test/allocation_counter_test.cpp DEPS trocar::test_alloc
  TIMEOUT 60)
add_subdirectory(canopen)
