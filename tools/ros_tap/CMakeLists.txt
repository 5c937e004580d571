# trocar-ros-tap: raw ROS 2 samples to and from the wire, so bytes made by an encoder that is not
# ours (tools/ros2/node) reach trocard unchanged and trocard's bytes reach a decoder that is not
# ours. trocar::ros_tap holds the sample file format, the ROS 2 type table (idl/ros2.idl's
# descriptors) and the raw reader/writer; the executable is its command line.
find_package(CLI11 REQUIRED)
find_package(CycloneDDS REQUIRED)
trocar_add_library(ros_tap
  SOURCES src/sample_file.cpp src/ros_types.cpp src/raw_endpoints.cpp
  PUBLIC_DEPS trocar::dds trocar::ros2_idl CycloneDDS::ddsc)
trocar_add_executable(trocar-ros-tap SOURCES src/main.cpp DEPS trocar::ros_tap CLI11::CLI11)
