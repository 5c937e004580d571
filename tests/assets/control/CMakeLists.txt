# What tests reach inside the control core for (weights and training signals poisoned on
# purpose): friends of Drnn and Controller, header-only, never linked into the daemon.
trocar_add_library(test_control_access PUBLIC_DEPS trocar::control)
