trocar_add_gtest(identify_test SOURCES identify_test.cpp
  DEPS trocar::identify trocar::sim_bus trocar::plant TIMEOUT 300)
