# trocard on the whole simulated arm (HAL backend `sim`): every actuated joint of the paper's
# Table 1 robot under PD + DRNN, joints 1-3 (joint 1 the prismatic column, in metres) and 7-9
# (the orienting wrist) as the arm's positioning joints and 10-11 the end effector with the
# instrument-side law of the shipped trocard-sim.yaml. The passive joints (η = 0 in Table 1:
# joints 4-6, the braked set-up wrist) are not controlled: the plant simulates them as free
# bodies of the coupled eq (1) dynamics held by their brakes' compliance, and the loop reads
# their joint-side encoders every tick (the HAL's passive channel, hal::JointBus::read_passive):
# the telemetry records carry them, and the ROS 2 profile's measured_js lists them after the
# actuated joints and measured_cp computes the tool tip from their measured angles.
#
# Gains: kp = J·ωn², kd = 2·ζ·J·ωn with ωn = 60 rad/s (the bandwidth of the paper's joint-10
# gains, √(120/0.03) = 63 rad/s) and ζ = 1, J the joint's motor-side inertia at the home pose
# (the plant's hold pose): D_ii(q_home) of the 11-body eq (1) mass matrix plus the reflected
# rotor. J [kg or kg·m²]: joint_1 19.17 (14.17 arm + 5 screw/rotor), joint_2 2.927, joint_3
# 1.300, joint_7 0.0513, joint_8 0.0537, joint_9 0.0501 (`trocar-bench arm --gains` prints them).
# So kd·T/J = 2·ωn·T = 0.12 on every rigid joint (the sampled velocity loop far from its limit
# near 1) and kd² = 4·J·kp > J·kp (feedback-error learning's strictly-positive-real condition).
# Joints 10-11 keep the paper's gains (section 4.2). Limits: the plant's drive peaks (600 N,
# 60, 10, 5 N·m) and travel about the hold pose.
arm_id: arm0
period_s: 0.001
mode: adaptive
learning: true
# The instrument-side law on joints 10-11 (see trocard-sim.yaml): deflection shaping (joints
# with a transmission only), anti-windup and |ω3| ≤ 0.99 where the torque allows it.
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
    # The built-in arm (sim/plant/config/laparoscopic_arm.yaml) with every actuated joint driven
    # by the loop, in the order of joints: below, and the passive set-up joints 4-6 free on their
    # brakes (scenario passive: braked), each read by its joint-side encoder.
    tracked: [1, 2, 3, 7, 8, 9, 10, 11]
    passive: braked
    # Each drive's holding brake (engaged while the drive is not enabled), sized to its joint:
    # the column's carries the arm's 139 N (0.7 mm sag), the others their plant hold loops'.
    brakes:
      - {stiffness: 2.0e5, damping: 4.0e3, torque_limit: 1000.0}  # joint_1 [N/m, N·s/m, N]
      - {stiffness: 3000.0, damping: 80.0, torque_limit: 60.0}    # joint_2
      - {stiffness: 3000.0, damping: 80.0, torque_limit: 60.0}    # joint_3
      - {stiffness: 400.0, damping: 8.0, torque_limit: 10.0}      # joint_7
      - {stiffness: 400.0, damping: 8.0, torque_limit: 10.0}      # joint_8
      - {stiffness: 400.0, damping: 8.0, torque_limit: 10.0}      # joint_9
      - {stiffness: 200.0, damping: 5.0, torque_limit: 5.0}       # joint_10
      - {stiffness: 200.0, damping: 5.0, torque_limit: 5.0}       # joint_11
trajectory:
  # Storage: submission_slots (4) x max_points x joints x 80 bytes, preallocated and locked
  # (8 joints: 6.6 MiB). A DDS JointTrajectory carries at most 1024 points (idl kMaxPoints); the
  # longest in-process trajectory is a paper run (6 periods of 2 s at 5 ms = 2400 points + the
  # approach), hence 2560.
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
  # The column lift (prismatic, metres: positions [m], velocities [m/s], forces [N]). It carries
  # the arm's weight, 139 N: the network learns it on its bias input. Theorem 1's premise
  # |ω3| < 1 would cap the output at h = 10 N, so the box is wider here (|ω3| ≤ 50, |N| ≤ the
  # 300 N output_limit): the learning stays bounded, the premise is not held on this joint.
  - name: joint_1
    kp: 69000
    kd: 2300
    drnn:
      hidden: 10
      inputs: desired
      position_scale: 0.05
      velocity_scale: 0.05
      acceleration_scale: 0.1
      delta1: 0.02
      delta2: 0.02
      delta3: 0.19
      output_limit: 300.0
      output_weight_limit: 50.0
    limits:
      soft_min_position: -0.08
      soft_max_position: 0.08
      hard_min_position: -0.1
      hard_max_position: 0.1
      max_velocity: 0.05
      max_acceleration: 0.5
      max_torque: 600.0
    path_tolerance: 0.01
    goal_tolerance: 0.005
    following_error_window: 0.01
  # The SCARA shoulder and elbow (vertical axes: no gravity torque).
  - name: joint_2
    kp: 10500
    kd: 350
    drnn:
      hidden: 10
      inputs: desired
      position_scale: 2.0
      velocity_scale: 0.2
      acceleration_scale: 0.5
      delta1: 0.02
      delta2: 0.02
      delta3: 0.19
      output_limit: 10.0
      # |ω3| ≤ 0.99: Theorem 1's premise |ω3| < 1 held online by projection.
      output_weight_limit: 0.99
    limits:
      soft_min_position: -2.5
      soft_max_position: 2.5
      hard_min_position: -2.7
      hard_max_position: 2.7
      max_velocity: 1.0
      max_acceleration: 5.0
      max_torque: 60.0
    path_tolerance: 0.1
    goal_tolerance: 0.01
    following_error_window: 0.05
  - name: joint_3
    kp: 4700
    kd: 156
    drnn:
      hidden: 10
      inputs: desired
      position_scale: 2.0
      velocity_scale: 0.2
      acceleration_scale: 0.5
      delta1: 0.02
      delta2: 0.02
      delta3: 0.19
      output_limit: 10.0
      # |ω3| ≤ 0.99: Theorem 1's premise |ω3| < 1 held online by projection.
      output_weight_limit: 0.99
    limits:
      soft_min_position: -2.5
      soft_max_position: 2.5
      hard_min_position: -2.7
      hard_max_position: 2.7
      max_velocity: 1.0
      max_acceleration: 5.0
      max_torque: 60.0
    path_tolerance: 0.1
    goal_tolerance: 0.01
    following_error_window: 0.05
  # The orienting wrist at the pivot (100:1 gearheads, 10 N·m).
  - name: joint_7
    kp: 185
    kd: 6.2
    drnn:
      hidden: 10
      inputs: desired
      position_scale: 1.0
      velocity_scale: 0.5
      acceleration_scale: 2.0
      delta1: 0.02
      delta2: 0.02
      delta3: 0.19
      output_limit: 2.0
      # |ω3| ≤ 0.99: Theorem 1's premise |ω3| < 1 held online by projection.
      output_weight_limit: 0.99
    limits:
      soft_min_position: -1.5
      soft_max_position: 1.5
      hard_min_position: -1.7
      hard_max_position: 1.7
      max_velocity: 3.0
      max_acceleration: 50.0
      max_torque: 10.0
    path_tolerance: 0.1
    goal_tolerance: 0.01
    following_error_window: 0.1
  - name: joint_8
    kp: 193
    kd: 6.4
    drnn:
      hidden: 10
      inputs: desired
      position_scale: 1.0
      velocity_scale: 0.5
      acceleration_scale: 2.0
      delta1: 0.02
      delta2: 0.02
      delta3: 0.19
      output_limit: 2.0
      # |ω3| ≤ 0.99: Theorem 1's premise |ω3| < 1 held online by projection.
      output_weight_limit: 0.99
    limits:
      soft_min_position: -1.5
      soft_max_position: 1.5
      hard_min_position: -1.7
      hard_max_position: 1.7
      max_velocity: 3.0
      max_acceleration: 50.0
      max_torque: 10.0
    path_tolerance: 0.1
    goal_tolerance: 0.01
    following_error_window: 0.1
  - name: joint_9
    kp: 180
    kd: 6.0
    drnn:
      hidden: 10
      inputs: desired
      position_scale: 1.0
      velocity_scale: 0.5
      acceleration_scale: 2.0
      delta1: 0.02
      delta2: 0.02
      delta3: 0.19
      output_limit: 2.0
      # |ω3| ≤ 0.99: Theorem 1's premise |ω3| < 1 held online by projection.
      output_weight_limit: 0.99
    limits:
      soft_min_position: -1.5
      soft_max_position: 1.5
      hard_min_position: -1.7
      hard_max_position: 1.7
      max_velocity: 3.0
      max_acceleration: 50.0
      max_torque: 10.0
    path_tolerance: 0.1
    goal_tolerance: 0.01
    following_error_window: 0.1
  # The end effector: the shipped trocard-sim.yaml's joints, unchanged.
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
# The ROS 2 / CRTK profile (see trocard-sim.yaml): on in the demo.
ros2:
  enabled: true
  namespace: ""
  base_frame: ""
