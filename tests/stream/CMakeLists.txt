# The stream component alone: the gate's per-sample checks and ownership, the RT follower (servo,
# interpolate, capture, deadline) and the move planner.
trocar_add_gtest(stream_test
  SOURCES gate_test.cpp follower_test.cpp move_test.cpp fuzz_regression_test.cpp
  DEPS trocar::stream trocar::test_alloc
  TIMEOUT 120)
