# trocard on the simulated arm (HAL backend `sim`): the paper's end effector, joints 10 and 11,
# tracked by PD + DRNN with the paper's adaptive gains (section 4.2). The other joints are held
# by the plant's scenario (sim/plant/config/laparoscopic_arm.yaml).
arm_id: arm0
period_s: 0.001
mode: adaptive
learning: true
# The instrument-side law, the best of `trocar-bench paper` on the link (docs/BENCHMARKS.md,
# adaptive_deflection): joints 10 and 11 are flexible, and the paper's law tracks the motor
# while the instrument sits behind the transmission, off by the deflection that carries the
# link's torque (3.7e-3 rad steady on joint 10, smoothed square). Deflection shaping moves the
# motor target by that predicted deflection (link-side model of `model`, the transmission's
# stiffness below), so the link follows θd (6e-5 rad); the motor is then off θd by the
# deflection (≈ 3.4e-3 rad on joint 10), which is the point. Anti-windup trains the network
# only on torque the drive can deliver, and drnn.output_weight_limit keeps Theorem 1's |ω3| < 1
# online. deflection_compensation: false and anti_windup: false give the paper's law.
deflection_compensation: true
anti_windup: true
# Reference derivatives matched to the sampled loop (see README, Configuration).
reference_timing: sampled
log_level: info
state_directory: ""
telemetry_decimation: 1
# RT -> service ring: 1024 records = 1 s of service-thread stall at 1 kHz before a record is
# dropped (and counted); each record holds 16 joints (1.9 KiB), so the ring is 1.9 MiB, locked.
telemetry_ring: 1024
# lock_memory (mlockall) keeps every page the process maps resident: all of it is RSS. The RT
# thread's heap prefault (rt.heap_prefault_bytes) defaults to 1 MiB: it allocates nothing once it
# runs (trocar-perf: 0 allocations per tick) and what it touches is preallocated before it starts,
# so this is headroom, not a working set. Thread stacks are 1 MiB each (runtime::Service).
rt:
  fifo: true
  priority: 80
  lock_memory: true
hal:
  backend: sim
  sim:
    plant_file: ""
    # A missed control period lets the physics run on under the held torque, as hardware would.
    real_time: true
trajectory:
  # Storage: submission_slots (4) x max_points x joints x 80 bytes, preallocated and locked
  # (2 joints: 1.6 MiB, 11 joints: 9.0 MiB). A DDS JointTrajectory carries at most 1024 points
  # (idl kMaxPoints); the longest in-process trajectory is the paper run of trocar-demo and the
  # loop tests (6 periods of 2 s at 5 ms = 2400 points + the approach), hence 2560.
  max_points: 2560
  goal_time_tolerance: 0.5
  # Longest trajectory accepted [s]: time_from_start of its last point (in (0, 86400]); a longer
  # one is refused with duration_too_long.
  max_duration_s: 3600
# A surgeon's console streaming set points (servo_jp / interpolate_jp on DDS; idl/README.md,
# Streaming). Each sample is checked on its own (joints, finite, soft limits, age, sequence, the
# step within max_velocity / max_acceleration); a stream starts only within capture_tolerance of
# the set point (capped per joint at max_velocity · period_s) and, quiet for longer than
# deadline_s, ends: the arm holds, braking within max_acceleration.
stream:
  deadline_s: 0.02
  max_age_s: 0.05
  capture_tolerance: 0.002
  interpolate_delay_s: 0.006
  interpolate_bandwidth_hz: 30
safety:
  following_error_timeout_cycles: 100
  max_feedback_age_cycles: 3
  max_consecutive_overruns: 50
  mode_blend_cycles: 200
joints:
  - name: joint_10
    kp: 120
    kd: 8
    # The plant's transmission (laparoscopic_arm.yaml j10: cable drive, K = 30 N·m/rad).
    transmission: {stiffness: 30.0, damping: 0.03}
    drnn:
      hidden: 10
      inputs: desired
      position_scale: 0.5
      velocity_scale: 2.0
      acceleration_scale: 10.0
      delta1: 0.02
      delta2: 0.02
      delta3: 0.19
      output_limit: 5.0
      # |ω3| ≤ 0.99: Theorem 1's premise |ω3| < 1 held online by projection.
      output_weight_limit: 0.99
    limits:
      soft_min_position: -1.2
      soft_max_position: 1.2
      hard_min_position: -1.5
      hard_max_position: 1.5
      max_velocity: 10.0
      max_acceleration: 500.0
      max_torque: 5.0
    path_tolerance: 0.2
    goal_tolerance: 0.02
    following_error_window: 0.3
  - name: joint_11
    kp: 179
    kd: 7
    # The plant's transmission (laparoscopic_arm.yaml j11: capstan cable, K = 2 N·m/rad).
    transmission: {stiffness: 2.0, damping: 6.4e-4}
    drnn:
      hidden: 10
      inputs: desired
      position_scale: 0.5
      velocity_scale: 2.0
      acceleration_scale: 10.0
      delta1: 0.02
      delta2: 0.02
      delta3: 0.19
      output_limit: 5.0
      # |ω3| ≤ 0.99: Theorem 1's premise |ω3| < 1 held online by projection.
      output_weight_limit: 0.99
    limits:
      soft_min_position: -1.2
      soft_max_position: 1.2
      hard_min_position: -1.5
      hard_max_position: 1.5
      max_velocity: 10.0
      max_acceleration: 500.0
      max_torque: 5.0
    path_tolerance: 0.2
    goal_tolerance: 0.02
    following_error_window: 0.3
# The dynamics model (computed torque, deflection shaping). Empty file: the sim backend's plant.
model:
  file: ""
dds:
  enabled: true
  domain_id: 0
  # Empty: the project's loopback-only Cyclone config (tools/config/cyclonedds-loopback.xml, built
  # in). On the cart, point this at the site's Cyclone XML for the real network.
  config: ""
  telemetry_decimation: 1
  status_period_s: 0.1
  on_client_lost: hold
# The ROS 2 / CRTK profile (idl/README.md, ROS 2 / CRTK profile): ROS 2 tools see the arm as
# /<namespace>/measured_js, setpoint_js, measured_cp, operating_state and drive it with
# state_command, servo_jp, interpolate_jp and move_jp, beside the native topics. Off with
# dds.enabled false.
ros2:
  enabled: true
  # Empty: "/<arm_id>" (characters outside [A-Za-z0-9_] become '_').
  namespace: ""
  # Empty: "<arm_id>_base".
  base_frame: ""
