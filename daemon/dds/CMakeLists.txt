# The DDS building blocks (issue 5): a thin RAII C++ layer over Cyclone DDS's C API, the QoS
# table, validated conversions between the IDL samples (trocar::idl) and the daemon's types, and
# the non-RT publisher of the per-tick streams. Nothing here may run on the RT thread.
find_package(CycloneDDS REQUIRED)
trocar_add_library(dds
  SOURCES src/entity.cpp src/qos.cpp src/participant.cpp src/waitset.cpp src/convert.cpp
          src/tick_publisher.cpp
  PUBLIC_DEPS trocar::idl CycloneDDS::ddsc trocar::trajectory trocar::control)
