# Text from outside (ids, joint names, file names, reason texts) made safe to log or print: one
# function that daemon and tools share. No dependencies, so every component can link it.
trocar_add_library(text SOURCES src/printable.cpp)
