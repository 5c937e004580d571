# The per-joint adaptive controller (PD + DRNN, eqs 14 and 23–32) and the computed-torque
# baseline (eqs 2–3). No I/O beyond weight files; depends only on Eigen.
trocar_add_library(control
  SOURCES src/config.cpp src/drnn.cpp src/controller.cpp src/weights_io.cpp
    src/weights_digest.cpp
  PUBLIC_DEPS trocar::base Eigen3::Eigen)
