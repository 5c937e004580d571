# Runs trocar-perf --short --json and checks its JSON (cmake -P; string(JSON) needs CMake ≥ 3.19).
#   -DPERF=<trocar-perf> -DBIN_DIR=<dir of trocard, trocar-bench> -DOUT=<json file>
#   -DJSON_FILE=<file>: check an existing file instead of running the tool (self test).
cmake_minimum_required(VERSION 3.25)

# Every row the table must have; a row may be "not measured" only with a reason.
set(required
  wake_p50 wake_p99 wake_p999 wake_max
  scale_1arm_wake_p99 scale_1arm_tick_cpu scale_2arm_wake_p99 scale_2arm_tick_cpu
  scale_3arm_wake_p99 scale_3arm_tick_cpu scale_4arm_wake_p99 scale_4arm_tick_cpu
  rate_scalar rate_vector rate_sigmoid flops_per_joint bound_per_joint
  compute_tick_2j compute_tick_11j compute_tick_44j
  compute_joint_2j compute_joint_11j compute_joint_44j compute_linearity
  loop_tick_2j_fake loop_tick_11j_fake loop_tick_2j_sim
  loop_tick_11j_bound loop_tick_arm_fake loop_tick_arm_sim allocs_tick_arm
  network_tick_11j loop_rest_11j allocs_networks_11j
  rss_trocard_2j rss_trocard_2j_dds rss_arm_2j rss_arm_11j
  mem11_total mem11_preallocated mem11_heap_prefault mem11_thread_stacks mem11_code mem11_small_heap
  memdds_total memdds_code memdds_thread_stacks memdds_anonymous memdds_small_heap
  rss_trocard_11j_dds_estimate
  allocs_rt_2j allocs_rt_11j allocs_tick_2j allocs_tick_11j allocs_controller_44j
  paper_realtime_factor
  ddsperf_rtt dds_trajectory_to_tick dds_trajectory_to_tick_p99 dds_telemetry_throughput
  dds_telemetry_loss dds_telemetry_loss_reliable
  can_sync_tpdo_rpdo can_tpdo_rpdo can_frames_per_cycle can_bus_load_classic can_bus_load_fd)
# Rows that must be measured (they need nothing beyond this build) and whose figure must be 0.
set(must_be_zero allocs_rt_2j allocs_rt_11j allocs_tick_2j allocs_tick_11j allocs_tick_arm
  allocs_controller_44j allocs_networks_11j)
# Rows that, when measured, must stand beside a numeric limit from the same run (the DDS rows:
# ddsperf's median and the tick rate; the memory parts: what the config sizes).
set(needs_limit dds_trajectory_to_tick dds_trajectory_to_tick_p99 dds_telemetry_throughput
  mem11_preallocated mem11_heap_prefault mem11_thread_stacks)
# Percentages: a measured figure must lie in [0, 100].
set(percent dds_telemetry_loss dds_telemetry_loss_reliable)

if(JSON_FILE)
  file(READ ${JSON_FILE} json)
else()
  execute_process(COMMAND ${PERF} --short --json --bin-dir ${BIN_DIR}
                  OUTPUT_VARIABLE json ERROR_VARIABLE err RESULT_VARIABLE rc TIMEOUT 170)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "trocar-perf --short --json exited ${rc}:\n${err}")
  endif()
  if(OUT)
    file(WRITE ${OUT} "${json}")
  endif()
endif()

string(JSON rows ERROR_VARIABLE jerr GET "${json}" rows)
if(jerr)
  message(FATAL_ERROR "not trocar-perf JSON (${jerr}):\n${json}")
endif()
string(JSON n LENGTH "${json}" rows)
set(seen "")
set(failures "")
math(EXPR last "${n} - 1")
foreach(i RANGE ${last})
  string(JSON id GET "${json}" rows ${i} id)
  string(JSON type TYPE "${json}" rows ${i} figure)
  string(JSON reason_type TYPE "${json}" rows ${i} not_measured)
  list(APPEND seen ${id})
  if(type STREQUAL "NUMBER")
    string(JSON figure GET "${json}" rows ${i} figure)
    if(id IN_LIST must_be_zero AND NOT figure EQUAL 0)
      list(APPEND failures "${id}: ${figure} allocations per tick (must be 0)")
    endif()
    if(id IN_LIST needs_limit)
      string(JSON limit_type TYPE "${json}" rows ${i} limit)
      if(NOT limit_type STREQUAL "NUMBER")
        list(APPEND failures "${id}: measured (${figure}) but no limit beside it")
      endif()
    endif()
    if(id IN_LIST percent AND (figure LESS 0 OR figure GREATER 100))
      list(APPEND failures "${id}: ${figure} % is not a percentage")
    endif()
  elseif(reason_type STREQUAL "STRING")
    string(JSON reason GET "${json}" rows ${i} not_measured)
    if(reason STREQUAL "")
      list(APPEND failures "${id}: no figure and an empty reason")
    elseif(id IN_LIST must_be_zero)
      list(APPEND failures "${id}: not measured (${reason}); allocations per tick must be measured")
    else()
      message(STATUS "${id}: not measured: ${reason}")
    endif()
  else()
    list(APPEND failures "${id}: neither a numeric figure nor a not-measured reason")
  endif()
endforeach()
foreach(id IN LISTS required)
  if(NOT id IN_LIST seen)
    list(APPEND failures "${id}: row missing")
  endif()
endforeach()
if(failures)
  list(JOIN failures "\n  " text)
  message(FATAL_ERROR "trocar-perf --short --json:\n  ${text}")
endif()
list(LENGTH seen count)
message(STATUS "trocar-perf --short: ${count} rows, all with a figure or a reason; 0 allocations per tick")
