# Stiffness identification of a flexible joint from recorded data (the analysis behind
# `trocarctl identify`): a step excitation the daemon can run, and the fit of the joint's two-mass
# model (Spong, eqs 6–9) to what the drive measured.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
trocar_add_library(identify SOURCES src/stiffness.cpp src/excitation.cpp
  PRIVATE_DEPS Eigen3::Eigen)
