# CiA 402 drive emulator (issue 6): logic in trocar::sim_drive (unit-tested), the process in
# build/bin/trocar-sim-drive. Joint physics: the project's plant (trocar::plant, the sim
# backend's physics; PlantArm + DriveGroup, one coupled plant for all nodes of one process) or
# the simple InertiaFrictionJoint per drive.
trocar_add_library(sim_drive
  SOURCES src/drive_emulator.cpp src/joint_model.cpp src/plant_arm.cpp src/drive_group.cpp
  PUBLIC_DEPS trocar::canopen trocar::plant)
trocar_add_executable(trocar-sim-drive SOURCES src/main.cpp DEPS trocar::sim_drive trocar::text)
