# The DDS interface types (trocar.idl, module trocar::v1), compiled to C by Cyclone's idlc at
# build time. trocar::idl is a static library holding the generated descriptors and the header
# "trocar.h"; trocar::dds wraps them for C++.
find_package(CycloneDDS REQUIRED)

idlc_generate(TARGET trocar_idl_generated FILES ${CMAKE_CURRENT_SOURCE_DIR}/trocar.idl
              WARNINGS no-implicit-extensibility)

# idlc_generate makes an INTERFACE library whose sources would be compiled again into every
# consumer; compile them once here instead.
add_library(trocar_idl STATIC)
target_link_libraries(trocar_idl PRIVATE trocar_idl_generated trocar::warnings
                      PUBLIC CycloneDDS::ddsc)
target_include_directories(trocar_idl PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
add_library(trocar::idl ALIAS trocar_idl)

# The ROS 2 message types of the ROS 2 / CRTK profile (ros2.idl: rmw_cyclonedds's type names and
# layouts), header "ros2.h", types sensor_msgs_msg_dds__JointState_ etc.
idlc_generate(TARGET trocar_ros2_idl_generated FILES ${CMAKE_CURRENT_SOURCE_DIR}/ros2.idl
              WARNINGS no-implicit-extensibility)
add_library(trocar_ros2_idl STATIC)
target_link_libraries(trocar_ros2_idl PRIVATE trocar_ros2_idl_generated trocar::warnings
                      PUBLIC CycloneDDS::ddsc)
target_include_directories(trocar_ros2_idl PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
add_library(trocar::ros2_idl ALIAS trocar_ros2_idl)

trocar_add_subdirectories()
