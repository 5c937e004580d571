# DDS Security tests: real Cyclone participants with the built-in security plugins
# (Debian's libddsc0debian), a PKI made at test time by tools/trocar-pki, loopback only.
# Every identity runs in its own process (sec_peer), as on the cart.
trocar_add_executable(sec_peer SOURCES sec_peer.cpp DEPS trocar::dds)

trocar_add_gtest(security_test
  SOURCES security_test.cpp
  LABELS security
  TIMEOUT 300)
add_dependencies(security_test sec_peer)
target_compile_definitions(security_test PRIVATE
  TROCAR_PKI="${PROJECT_SOURCE_DIR}/tools/trocar-pki"
  TROCAR_SEC_PEER="$<TARGET_FILE:sec_peer>"
  TROCAR_DDS_LOOPBACK_CONFIG="${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml"
  TROCAR_SEC_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")

# The PKI tool is bash: lint it where shellcheck is installed (Debian package shellcheck).
find_program(TROCAR_SHELLCHECK shellcheck)
if(TROCAR_SHELLCHECK)
  add_test(NAME trocar_pki_shellcheck
           COMMAND ${TROCAR_SHELLCHECK} ${PROJECT_SOURCE_DIR}/tools/trocar-pki)
  set_tests_properties(trocar_pki_shellcheck PROPERTIES LABELS security TIMEOUT 60)
endif()

# End to end with the real daemon and client, once both exist in the tree (tools/ and daemon/
# are added before tests/).
if(TARGET trocard AND TARGET trocarctl)
  trocar_add_gtest(security_e2e_test
    SOURCES security_e2e_test.cpp
    DEPS trocar::ctl
    LABELS security
    TIMEOUT 300)
  add_dependencies(security_e2e_test trocard trocarctl)
  # Skipped (not passed) when trocard cannot run at all, whatever the reason.
  set_tests_properties(security_e2e_test PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  target_compile_definitions(security_e2e_test PRIVATE
    TROCAR_PKI="${PROJECT_SOURCE_DIR}/tools/trocar-pki"
    TROCAR_SEC_PEER="$<TARGET_FILE:sec_peer>"
    TROCAR_TROCARD="$<TARGET_FILE:trocard>"
    TROCAR_TROCARCTL="$<TARGET_FILE:trocarctl>"
    TROCAR_DDS_LOOPBACK_CONFIG="${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml"
    TROCAR_SEC_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
endif()
