trocar_add_gtest(trajectory_test
  SOURCES polynomial_test.cpp validation_test.cpp interpolation_test.cpp manager_test.cpp
          hold_stitch_test.cpp
  DEPS trocar::trajectory trocar::test_alloc
  TIMEOUT 120)
