# A measuring aid, never linked into the daemon: counts heap allocations by replacing operator
# new/delete (and, outside sanitizer builds, malloc & co). The allocation tests link it to prove an
# RT path allocates nothing, and trocar-perf to report it; so it is built with or without the tests.
trocar_add_library(test_alloc SOURCES src/allocation_counter.cpp)
if(TROCAR_SANITIZE)
  # Sanitizer runtimes own malloc: count the operator new family only (see the header).
  target_compile_definitions(trocar_test_alloc PRIVATE TROCAR_TEST_ALLOC_NEW_ONLY=1)
endif()
