# The simulated robot: Table 1 kinematics, eq (1) rigid-body dynamics (RNEA, CRBA),
# friction, u_d, Spong flexible transmissions, actuators and sensors, RK4 integration; plus the
# header-only single-joint plant used by the control core's tests.
find_package(yaml-cpp REQUIRED)
trocar_add_library(plant
  SOURCES src/rigid_body_model.cpp src/config.cpp src/plant.cpp src/model_adapter.cpp
          src/tool_tip.cpp
  PUBLIC_DEPS Eigen3::Eigen trocar::control
  PRIVATE_DEPS yaml-cpp)
trocar_add_subdirectories()
