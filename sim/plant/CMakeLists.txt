# The simulated robot (issue: plant). For now only the single-joint plant (header-only).
trocar_add_library(plant)
