trocar_add_gtest(rt_test
  SOURCES spsc_ring_test.cpp triple_buffer_test.cpp latency_histogram_test.cpp rt_thread_test.cpp
  DEPS trocar::rt trocar::test_alloc
  TIMEOUT 120)

# Two-thread stress tests: no allocation counter linked, so they also run under ThreadSanitizer.
trocar_add_gtest(rt_concurrency_test
  SOURCES concurrency_test.cpp
  DEPS trocar::rt
  TIMEOUT 120)
