# Test assets: helpers shared by test executables (never linked into the product).

# Counts heap allocations by replacing operator new/delete and malloc & co. Link it into a test
# executable to prove that an RT path allocates nothing.
trocar_add_library(test_alloc SOURCES src/allocation_counter.cpp)
