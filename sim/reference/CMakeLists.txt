# Reference signals of the paper's comparison: square, sawtooth, sine, chirp; raw or smoothed by a
# 4th-order critically damped prefilter (θd and its derivatives from the filter states).
trocar_add_library(reference SOURCES src/reference.cpp)
