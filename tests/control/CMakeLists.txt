trocar_add_gtest(control_test
  SOURCES drnn_test.cpp controller_test.cpp weights_io_test.cpp config_test.cpp
    weights_digest_test.cpp
  DEPS trocar::control trocar::plant trocar::test_alloc trocar::test_control_access)
