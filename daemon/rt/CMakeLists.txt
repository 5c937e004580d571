# RT primitives: wait-free SPSC ring, triple buffer / try-lock box, fixed-bucket latency histogram
# and the control-thread setup helpers (SCHED_FIFO, affinity, mlockall, prefault).
find_package(Threads REQUIRED)
trocar_add_library(rt
  SOURCES src/latency_histogram.cpp src/rt_thread.cpp
  PUBLIC_DEPS trocar::base Threads::Threads)
