trocar_add_gtest(text_test
  SOURCES printable_test.cpp
  DEPS trocar::text
  TIMEOUT 60)
