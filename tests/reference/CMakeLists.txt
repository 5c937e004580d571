trocar_add_gtest(reference_test SOURCES reference_test.cpp DEPS trocar::reference)
