trocar_add_gtest(sim_bus_test SOURCES sim_bus_test.cpp DEPS trocar::sim_bus trocar::plant trocar::rt)
