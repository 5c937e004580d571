# CiA 402 drive emulator (issue 6): logic in trocar::drive_emulator (unit-tested), the process in
# build/bin/trocar-drive-emulator.
trocar_add_library(drive_emulator SOURCES src/drive_emulator.cpp src/joint_model.cpp
  PUBLIC_DEPS trocar::canopen)
trocar_add_executable(trocar-drive-emulator SOURCES src/main.cpp DEPS trocar::drive_emulator)
