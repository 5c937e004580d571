find_package(GTest REQUIRED)
trocar_add_subdirectories()
