# CANopen test assets: an in-memory loopback CAN bus (LoopbackHub/LoopbackEndpoint) and
# the EmulatedDrives harness (drive emulators + CanopenBus stepped in simulated time), shared by
# tests/canopen and any other test that needs a CANopen bus without a kernel. Header-only.
trocar_add_library(test_canopen_assets PUBLIC_DEPS trocar::canopen trocar::sim_drive)
