# Packaging tests: the systemd units and the Debian package. Shell scripts, label
# `packaging`; each one fails when what it checks is wrong (the directive checker and the verify
# step each prove it on deliberately broken units first).
#   packaging_unit_directives                  required directives present, forbidden ones absent
#   packaging_unit_directives_catch_violations the checker catches each of 17 mutations
#   packaging_systemd_verify                   systemd-analyze verify + security --offline on the
#                                              units installed into a scratch root
#   packaging_deb                              cpack → dpkg -x into a scratch root → files, Depends,
#                                              conffiles, installed trocard --check-config (0 / 2)
if(NOT TARGET trocard)
  return()  # the installed tree and the package are about trocard
endif()

set(_units ${TROCAR_SYSTEMD_SOURCE_DIR}/trocard.service ${TROCAR_SYSTEMD_SOURCE_DIR}/trocard@.service)
set(_here ${CMAKE_CURRENT_SOURCE_DIR})

add_test(NAME packaging_unit_directives
         COMMAND bash ${_here}/check_unit_directives.sh ${_units})
add_test(NAME packaging_unit_directives_catch_violations
         COMMAND bash -c "for u in \"$@\"; do bash '${_here}/check_unit_directives.sh' --self-test \"$u\" || exit 1; done"
                 self-test ${_units})
add_test(NAME packaging_systemd_verify
         COMMAND bash ${_here}/verify_installed_units.sh ${PROJECT_BINARY_DIR})
add_test(NAME packaging_deb
         COMMAND bash ${_here}/check_deb.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})

set_tests_properties(packaging_unit_directives packaging_unit_directives_catch_violations
                     PROPERTIES TIMEOUT 180 LABELS packaging)
set_tests_properties(packaging_systemd_verify PROPERTIES TIMEOUT 180 LABELS packaging)
# cpack runs the tree's preinstall step (an up-to-date check of the build), then packs.
set_tests_properties(packaging_deb PROPERTIES TIMEOUT 900 LABELS packaging)
