find_package(CLI11 REQUIRED)
trocar_add_executable(trocar-demo SOURCES main.cpp DEPS trocar::control trocar::plant CLI11::CLI11)
