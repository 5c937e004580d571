trocar_add_gtest(safety_test
  SOURCES supervisor_test.cpp
  DEPS trocar::safety trocar::test_alloc
  TIMEOUT 120)
