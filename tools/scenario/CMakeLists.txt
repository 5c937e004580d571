# The paper's comparison as a client of the daemon (used by trocar-demo, trocarctl and tests).
trocar_add_library(scenario SOURCES src/paper_run.cpp
  PUBLIC_DEPS trocar::runtime trocar::reference trocar::trajectory)
