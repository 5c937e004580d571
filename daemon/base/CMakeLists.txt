# The neutral base every component may use: the one configuration error and value formatter.
trocar_add_library(base SOURCES src/config_error.cpp)
