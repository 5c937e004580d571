# Runs trocar-bench paper on short runs and checks its --json rows (cmake -P; string(JSON)).
#   -DBENCH=<trocar-bench>
cmake_minimum_required(VERSION 3.25)

function(run_bench out)
  execute_process(COMMAND ${BENCH} paper --json --jobs 1 ${ARGN}
                  OUTPUT_VARIABLE json ERROR_VARIABLE err RESULT_VARIABLE rc TIMEOUT 100)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "trocar-bench paper ${ARGN} exited ${rc}:\n${err}")
  endif()
  set(${out} "${json}" PARENT_SCOPE)
endfunction()

function(check cond)
  if(NOT (${ARGN}))
    message(FATAL_ERROR "${cond}")
  endif()
endfunction()

# Every column of the Markdown table, per row.
set(columns rmse_rad rmse_steady_rad max_abs_error_rad peak_torque_nm link_rmse_rad
  link_rmse_steady_rad link_max_abs_error_rad tip_rmse_mm tip_rmse_steady_mm tip_max_mm
  nn_clamped_ticks learning_held_ticks max_abs_w3 final_stiffness saturated_ticks
  degraded_ticks duration_s measured_from_s)

# Row lookup: the value of `key` in the row of (variant, strategy, joint).
function(row_value json variant strategy joint key out)
  string(JSON n LENGTH "${json}")
  math(EXPR last "${n} - 1")
  foreach(i RANGE ${last})
    string(JSON v GET "${json}" ${i} variant)
    string(JSON s GET "${json}" ${i} strategy)
    string(JSON j GET "${json}" ${i} joint)
    if(v STREQUAL variant AND s STREQUAL strategy AND j EQUAL joint)
      string(JSON x GET "${json}" ${i} ${key})
      set(${out} ${x} PARENT_SCOPE)
      return()
    endif()
  endforeach()
  message(FATAL_ERROR "no row ${variant} ${strategy} joint ${joint}")
endfunction()

# if() compares real numbers, math() only integers: x·1e6 as an integer, for products.
# Fixed-point input only (what %.9g prints for values above 1e-4).
function(micro value out)
  if(value MATCHES "e")
    message(FATAL_ERROR "micro(): ${value} is not fixed-point")
  endif()
  string(REGEX MATCH "^([0-9]+)(\\.([0-9]*))?" m "${value}")
  set(int ${CMAKE_MATCH_1})
  set(frac "${CMAKE_MATCH_3}000000")
  string(SUBSTRING "${frac}" 0 6 frac)
  string(REGEX REPLACE "^0+([0-9])" "\\1" frac "${frac}")
  math(EXPR r "${int} * 1000000 + ${frac}")
  set(${out} ${r} PARENT_SCOPE)
endfunction()

# 1. Square, 4 s (two measured periods), every strategy.
run_bench(json --reference square --duration 4)
string(JSON n LENGTH "${json}")
check("square: expected 32 rows (2 variants x 8 strategies x 2 joints), got ${n}" n EQUAL 32)
math(EXPR last "${n} - 1")
foreach(i RANGE ${last})
  foreach(c IN LISTS columns)
    string(JSON t ERROR_VARIABLE e TYPE "${json}" ${i} ${c})
    check("row ${i}: column ${c} missing or not a number (${e})" t STREQUAL "NUMBER")
  endforeach()
  string(JSON tip GET "${json}" ${i} tip_rmse_mm)
  string(JSON tipmax GET "${json}" ${i} tip_max_mm)
  check("row ${i}: tip max ${tipmax} < tip RMS ${tip}" tipmax GREATER_EQUAL tip)
endforeach()

# PD on the smoothed square: the instrument is further off than the motor (transmission
# deflection), and the tip error is joint 10's link error times its lever (the tip lies on joint
# 11's roll axis, B3 = 0.27 m below joint 10's axis; 1 mrad ≈ 0.27 mm).
row_value("${json}" smoothed pd 10 rmse_steady_rad motor10)
row_value("${json}" smoothed pd 10 link_rmse_steady_rad link10)
row_value("${json}" smoothed pd 10 tip_rmse_steady_mm tip)
micro(${motor10} motor10_u)
micro(${link10} link10_u)
micro(${tip} tip_u)
math(EXPR motor12 "${motor10_u} * 12 / 10")
check("pd smoothed j10: link ${link10} should exceed motor ${motor10} by 1.2x"
      link10_u GREATER motor12)
# tip [mm] / link [rad] in (0.2, 0.3) m, both scaled by 1e6: tip_u ≈ lever·1e3·link_u.
math(EXPR lo "${link10_u} * 200")
math(EXPR hi "${link10_u} * 300")
check("pd smoothed: tip ${tip} mm not 0.2–0.3 m × joint 10's link error ${link10} rad"
      tip_u GREATER lo AND tip_u LESS hi)
check("pd smoothed: tip steady ${tip} mm outside 0.3–5 mm" tip GREATER 0.3 AND tip LESS 5)

# Deflection shaping (measured on 4 s: ideal 5.8e-6 / 4.9e-6 rad, 0.0016 mm; computed torque
# shaped 1.1e-4 / 1.8e-5 rad, 0.029 mm; adaptive shaped, hardly learned yet, 1.5e-4 rad on j10):
# the link follows θd an order of magnitude better than the paper's laws, the motor is off θd by
# the deflection, and the ideal elastic-joint row is the floor.
function(expect_below variant strategy joint key bound)
  row_value("${json}" ${variant} ${strategy} ${joint} ${key} v)
  check("${variant} ${strategy} j${joint}: ${key} = ${v}, expected < ${bound}" v LESS ${bound})
endfunction()
expect_below(smoothed ideal_elastic 10 link_rmse_steady_rad 2e-5)
expect_below(smoothed ideal_elastic 11 link_rmse_steady_rad 2e-5)
expect_below(smoothed ideal_elastic 10 tip_rmse_steady_mm 0.005)
expect_below(smoothed computed_torque_deflection 10 link_rmse_steady_rad 3e-4)
expect_below(smoothed computed_torque_deflection 11 link_rmse_steady_rad 1e-4)
expect_below(smoothed computed_torque_deflection 10 tip_rmse_steady_mm 0.08)
expect_below(smoothed adaptive_deflection 10 link_rmse_steady_rad 4e-4)
expect_below(smoothed adaptive_deflection 10 tip_rmse_steady_mm 0.1)
# Anti-windup (adaptive_deflection): on the raw square the drives saturate; the paper's law
# winds ω(3) up to hundreds (4 s: 770 / 1790); training on the deliverable torque and the box
# |ω3| ≤ 0.99 keep Theorem 1's premise |ω3| < 1 on every run.
row_value("${json}" raw adaptive 11 max_abs_w3 w3_paper)
check("raw adaptive j11: max |w3| ${w3_paper}, expected the paper's law to wind up (> 50)"
      w3_paper GREATER 50)
foreach(variant raw smoothed)
  foreach(joint 10 11)
    expect_below(${variant} adaptive_deflection ${joint} max_abs_w3 1)
  endforeach()
endforeach()
row_value("${json}" raw adaptive_deflection 11 learning_held_ticks held)
check("raw adaptive_deflection j11: anti-windup held learning on ${held} ticks, expected > 100"
      held GREATER 100)
row_value("${json}" smoothed computed_torque 10 link_rmse_steady_rad ct_link)
check("computed torque j10 (paper's law): link ${ct_link} rad, expected > 2e-3 (deflection)"
      ct_link GREATER 2e-3)
row_value("${json}" smoothed computed_torque_deflection 10 rmse_steady_rad ctd_motor)
check("shaped computed torque j10: motor ${ctd_motor} rad should be off θd by the deflection"
      ctd_motor GREATER 1e-3)

# 2. Stiffness configured 30 % low (K̂ = 21 / 1.4 for the plant's 30 / 2 N·m/rad): with a link
# encoder the compliance is learned back (4 s, smoothed: 29.9 / 1.96), without one it stays.
run_bench(json --reference square --duration 4 --stiffness-scale 0.7
          --strategy adaptive_link_encoder)
row_value("${json}" smoothed adaptive_link_encoder 10 final_stiffness k10)
row_value("${json}" smoothed adaptive_link_encoder 11 final_stiffness k11)
check("link encoder, K 30 % low: j10 K̂ = ${k10}, expected 28.5–31.5 (plant: 30)"
      k10 GREATER 28.5 AND k10 LESS 31.5)
check("link encoder, K 30 % low: j11 K̂ = ${k11}, expected 1.9–2.1 (plant: 2)"
      k11 GREATER 1.9 AND k11 LESS 2.1)
run_bench(json --reference square --duration 4 --stiffness-scale 0.7 --strategy adaptive_deflection)
row_value("${json}" smoothed adaptive_deflection 10 final_stiffness k10)
check("motor encoder only: j10 K̂ = ${k10}, expected the configured 21" k10 EQUAL 21)

# 3. Chirp with the default run lengths (adaptive longer than the others): every strategy's
# measured window starts at the same reference time.
run_bench(json --reference chirp --periods 2 --adaptive-periods 3 --period 1)
string(JSON n LENGTH "${json}")
math(EXPR last "${n} - 1")
string(JSON from0 GET "${json}" 0 measured_from_s)
foreach(i RANGE ${last})
  string(JSON from GET "${json}" ${i} measured_from_s)
  string(JSON s GET "${json}" ${i} strategy)
  check("chirp: ${s} measured from t = ${from} s, the first row from ${from0} s"
        from STREQUAL from0)
endforeach()
message(STATUS "bench_paper_short: ${n} chirp rows aligned at t = ${from0} s; pd tip ${tip} mm")
