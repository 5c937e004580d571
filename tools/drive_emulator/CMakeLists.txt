# CiA 402 drive emulator (issue 6): logic in trocar::drive_emulator (unit-tested), the process in
# build/bin/trocar-drive-emulator. Joint physics: the project's plant (trocar::plant, the sim
# backend's physics; PlantArm + DriveGroup, one coupled plant for all nodes of one process) or
# the simple InertiaFrictionJoint per drive.
trocar_add_library(drive_emulator
  SOURCES src/drive_emulator.cpp src/joint_model.cpp src/plant_arm.cpp src/drive_group.cpp
  PUBLIC_DEPS trocar::canopen trocar::plant)
trocar_add_executable(trocar-drive-emulator SOURCES src/main.cpp DEPS trocar::drive_emulator)
