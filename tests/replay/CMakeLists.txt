# trocar-bench replay end to end: a recording made by the real trocar-record from a real trocard
# commanded by trocarctl, replayed into a fresh trocard. Record domains 221-223, replay domains
# 224-226 (used by no other test). Real 1 ms loops: label integration (tools/sanitize.sh leaves
# them out of the ASan run).
if(TARGET trocar-bench AND TARGET trocar-record)
  trocar_add_executable(replay_client SOURCES replay_client.cpp DEPS trocar::dds)
  set(_domain 221)
  foreach(_case match worse_gains bad_input)
    math(EXPR _replay_domain "${_domain} + 3")
    add_test(NAME replay_${_case}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/replay_e2e.sh ${_case} ${_domain} ${_replay_domain})
    set_tests_properties(replay_${_case} PROPERTIES
      TIMEOUT 180 RUN_SERIAL ON LABELS "integration;dds;replay"
      ENVIRONMENT "TROCARD=$<TARGET_FILE:trocard>;REPLAY_CLIENT=$<TARGET_FILE:replay_client>;TROCAR_RECORD=$<TARGET_FILE:trocar-record>;TROCAR_BENCH=$<TARGET_FILE:trocar-bench>;SIM_CONFIG=${PROJECT_SOURCE_DIR}/daemon/app/config/trocard-sim.yaml;CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml")
    math(EXPR _domain "${_domain} + 1")
  endforeach()
endif()
