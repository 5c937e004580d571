# SocketCAN transport: an RAII CAN_RAW channel, classic CAN and CAN FD.
trocar_add_library(socketcan SOURCES src/channel.cpp src/frame.cpp)
