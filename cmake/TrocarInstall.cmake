# Installation and the Debian package. Included last from the top-level CMakeLists.txt,
# when every target exists.
#
#   cmake --install build --prefix /usr          the layout of the package (configs in /etc)
#   cmake --install build --prefix /tmp/root     a scratch tree (configs in /tmp/root/etc)
#   cpack --config build/CPackConfig.cmake       trocar_<version>_<arch>.deb (+ trocar-tools)
#
# Two components, two packages:
#   daemon → `trocar`:       trocard, trocarctl, trocar-record, units, sysusers/tmpfiles, /etc/trocar/arm0.yaml
#                            (a conffile), examples, IDL files, docs. What the cart runs.
#   tools  → `trocar-tools`: trocar-bench, trocar-demo, trocar-sim-drive. Development and
#                            commissioning tools, kept out of the cart's package on purpose: a drive
#                            emulator on a cart could answer on the real CAN bus.
# The units, sysusers/tmpfiles and example configs are installed by systemd/CMakeLists.txt.
include(GNUInstallDirs)

# `make install` / cpack package what is built and do not build `all` first: the package test
# (tests/packaging) reuses the built tree, bounded in time and independent of unrelated targets.
# Build first (cmake --build), then install or package.
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY ON)

# Executables: whichever are part of this build (folders can be left out, TROCAR_SKIP_DIRS).
set(_trocar_daemon_programs trocard trocarctl trocar-record)
set(_trocar_tools_programs trocar-bench trocar-demo trocar-sim-drive trocar-perf trocar-dds-bench)
set(_trocar_components daemon)  # units, configs and docs even without an executable
foreach(_component daemon tools)
  foreach(_program IN LISTS _trocar_${_component}_programs)
    if(TARGET ${_program})
      install(TARGETS ${_program} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
              COMPONENT ${_component})
      list(APPEND _trocar_components ${_component})
    endif()
  endforeach()
endforeach()
list(REMOVE_DUPLICATES _trocar_components)

# The DDS interface definitions, for consoles written against trocar's types.
file(GLOB _trocar_idl_files ${PROJECT_SOURCE_DIR}/idl/*.idl)
if(_trocar_idl_files)
  install(FILES ${_trocar_idl_files} DESTINATION ${CMAKE_INSTALL_DATADIR}/trocar/idl
          COMPONENT daemon)
endif()

# DDS Security: the PKI tool (bin) and its example configs; the loopback Cyclone config.
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/trocar-pki DESTINATION ${CMAKE_INSTALL_BINDIR}
        COMPONENT daemon)
# (The cart's secure example, bound to the cart network, lives with the other cart examples.)
file(GLOB _trocar_dds_configs ${PROJECT_SOURCE_DIR}/tools/config/*.xml
     ${PROJECT_SOURCE_DIR}/tools/config/security/*.xml
     ${PROJECT_SOURCE_DIR}/systemd/examples/*.xml)
if(_trocar_dds_configs)
  install(FILES ${_trocar_dds_configs} DESTINATION ${CMAKE_INSTALL_DATADIR}/trocar/dds
          COMPONENT daemon)
endif()

# Docs: /usr/share/doc/trocar.
foreach(_doc README.md docs/INSTALL.md docs/BENCHMARKS.md docs/SECURITY.md)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${_doc})
    install(FILES ${PROJECT_SOURCE_DIR}/${_doc} DESTINATION ${CMAKE_INSTALL_DOCDIR}
            COMPONENT daemon)
  endif()
endforeach()

install(FILES ${PROJECT_SOURCE_DIR}/idl/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR}
        RENAME DDS-INTERFACE.md COMPONENT daemon)

# ---- CPack: Debian packages ----------------------------------------------------------------------
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME trocar)
set(CPACK_PACKAGE_VENDOR "trocar")
set(CPACK_PACKAGE_CONTACT "trocar maintainers <trocar@localhost>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DIRECTORY ${PROJECT_BINARY_DIR}/packages)
# The package layout: binaries in /usr/bin, units in /usr/lib/systemd/system, configs in /etc.
# DESTDIR staging (CPACK_SET_DESTDIR) so the install-time prefix is /usr, as on the cart: the
# unit install script maps /usr to /etc for the conffile (systemd/CMakeLists.txt).
set(CPACK_SET_DESTDIR ON)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES OFF)  # keep symbols: a watchdog abort leaves a core dump worth reading

set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL ${_trocar_components})
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# Runtime dependencies from the linked shared libraries (dpkg-shlibdeps: libyaml-cpp0.7,
# libspdlog1.10, libfmt9, libsystemd0, libstdc++6, libc6, and libddsc0debian once DDS is built in).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)

set(CPACK_DEBIAN_DAEMON_PACKAGE_NAME trocar)
string(CONCAT CPACK_COMPONENT_DAEMON_DESCRIPTION
    "trocard, the real-time joint-control daemon of a laparoscopic surgical robot\n"
    "PD + online-learned DRNN joint control (trocard), its systemd units (trocard.service,\n"
    "trocard@<arm>.service), the trocar system user and an example arm config in /etc/trocar.")
# systemd: systemd-sysusers and systemd-tmpfiles in postinst, and the units themselves.
set(CPACK_DEBIAN_DAEMON_PACKAGE_DEPENDS "systemd, openssl")
set(CPACK_DEBIAN_DAEMON_PACKAGE_CONTROL_EXTRA
    ${TROCAR_SYSTEMD_SOURCE_DIR}/debian/conffiles ${TROCAR_SYSTEMD_SOURCE_DIR}/debian/postinst
    ${TROCAR_SYSTEMD_SOURCE_DIR}/debian/prerm ${TROCAR_SYSTEMD_SOURCE_DIR}/debian/postrm)
set(CPACK_DEBIAN_DAEMON_PACKAGE_CONTROL_STRICT_PERMISSION ON)

set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME trocar-tools)
string(CONCAT CPACK_COMPONENT_TOOLS_DESCRIPTION
    "trocar development and commissioning tools\n"
    "trocar-bench (the paper's scenarios on the simulated arm), trocar-demo and the CiA 402 drive\n"
    "emulator. Not needed on a cart.")

include(CPack)
