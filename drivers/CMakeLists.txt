trocar_add_subdirectories()
