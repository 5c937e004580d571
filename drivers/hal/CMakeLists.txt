trocar_add_library(hal SOURCES src/joint_bus.cpp)
