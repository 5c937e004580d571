# Strict YAML configuration loading (key paths and values in every message).
find_package(yaml-cpp REQUIRED)
trocar_add_library(config SOURCES src/yaml_reader.cpp PUBLIC_DEPS trocar::base yaml-cpp)
