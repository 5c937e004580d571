# The test console of trocarctl (servo): the synthetic hand, the stream's schedule, the hand
# motion files, and the teleoperation analysis. No daemon, no DDS traffic.
if(NOT TARGET trocar_ctl)
  return()
endif()
trocar_add_gtest(console_test
  SOURCES hand_test.cpp stream_schedule_test.cpp hand_file_test.cpp teleop_analysis_test.cpp
  DEPS trocar::ctl)
