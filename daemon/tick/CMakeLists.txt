# The one record of a control tick: the control loop fills it on the RT thread, the service
# thread's clients read it, and the DDS publisher writes its samples straight from it. Header
# only; it names the HAL's drive state and the supervisor's state and mode, nothing of DDS.
trocar_add_library(tick PUBLIC_DEPS trocar::hal trocar::safety)
