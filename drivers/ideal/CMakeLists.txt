# `IdealBus`: n rigid joints behind ideal drives, in-process. Not a daemon backend (trocard's
# registry does not list it): the measuring aid trocar-perf serves wide arms with, and the bus
# unit tests use where the sim plant's joint count is in the way.
trocar_add_library(ideal_bus SOURCES src/ideal_bus.cpp
  PUBLIC_DEPS trocar::hal)
