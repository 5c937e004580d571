# Recording (tools/record): the MCAP encodings and files (GoogleTest), and the recorder end to
# end against a real trocard, each file checked by an independent reader (npm @mcap/core,
# installed by the test from js/package-lock.json).
trocar_add_gtest(mcap_records_test SOURCES mcap_records_test.cpp DEPS trocar::mcap TIMEOUT 60)
trocar_add_gtest(record_telemetry_tick_test SOURCES telemetry_tick_test.cpp DEPS trocar::record
                 TIMEOUT 60)
trocar_add_gtest(record_ros2_schema_test SOURCES ros2_schema_test.cpp DEPS trocar::record
                 TIMEOUT 60)
trocar_add_gtest(record_durability_test SOURCES recorder_durability_test.cpp
                 DEPS trocar::record trocar::dds LABELS dds TIMEOUT 60)
set_tests_properties(record_durability_test PROPERTIES
  ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml")

# The independent reader: its npm packages are installed by a test of their own from the
# committed lock file (npm ci); the recorder tests need it and fail without it.
set(_js ${CMAKE_CURRENT_BINARY_DIR}/js)
foreach(_f package.json package-lock.json check_mcap.mjs)
  configure_file(js/${_f} ${_js}/${_f} COPYONLY)
endforeach()
add_test(NAME record_js_setup
         COMMAND sh -c "cd '${_js}' && npm ci --no-audit --no-fund --loglevel=error")
set_tests_properties(record_js_setup PROPERTIES FIXTURES_SETUP record_js TIMEOUT 300)

# One DDS domain per case (211-219: used by no other test). Real trocard processes on a real 1 ms
# loop: label integration (tools/sanitize.sh leaves them out of the ASan run, as the others).
set(_domain 211)
foreach(_case lossless under_load sigkill_recover bad_input trocarctl_mcap stalled_recorder
              ros2_channels no_daemon_info late_recorder)
  add_test(NAME record_${_case}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/record_e2e.sh ${_case} ${_domain})
  set_tests_properties(record_${_case} PROPERTIES
    FIXTURES_REQUIRED record_js TIMEOUT 120 RUN_SERIAL ON LABELS "integration;dds;record"
    ENVIRONMENT "TROCARD=$<TARGET_FILE:trocard>;TROCARCTL=$<TARGET_FILE:trocarctl>;TROCAR_RECORD=$<TARGET_FILE:trocar-record>;TROCAR_ROS_TAP=$<TARGET_FILE:trocar-ros-tap>;JS_DIR=${_js};SIM_CONFIG=${PROJECT_SOURCE_DIR}/daemon/app/config/trocard-sim.yaml;ARM_CONFIG=${PROJECT_SOURCE_DIR}/daemon/app/config/trocard-sim-arm.yaml;CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml")
  math(EXPR _domain "${_domain} + 1")
endforeach()
