# /etc/trocar/arm0.yaml: the cart config of arm arm0, read by trocard@arm0.service.
# Check it after every edit:  trocard --check-config /etc/trocar/arm0.yaml   (0 valid, 2 invalid)
#
# Backend `sim` for now (the simulated arm: the paper's end effector, joints 10 and 11, tracked by
# PD + DRNN with the paper's adaptive gains, section 4.2); the CANopen backend replaces the `hal`
# section on a cart with drives. Keys are strict: an unknown or misspelt key is refused.
arm_id: arm0
period_s: 0.001
mode: adaptive
learning: true
# Reference derivatives matched to the sampled loop (README, Configuration).
reference_timing: sampled
log_level: info
# Learned weights are saved here as <arm_id>.weights on every controlled stop and loaded at
# start; it is the units' StateDirectory= (the only writable place under ProtectSystem=strict).
state_directory: /var/lib/trocar
telemetry_decimation: 1
# rt.priority must stay <= LimitRTPRIO= of the units (90).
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
  max_points: 4096
  goal_time_tolerance: 0.5
  # Longest trajectory accepted [s]: time_from_start of its last point (in (0, 86400]); a longer
  # one is refused with duration_too_long.
  max_duration_s: 3600
safety:
  following_error_timeout_cycles: 100
  max_feedback_age_cycles: 3
  max_consecutive_overruns: 50
  mode_blend_cycles: 200
joints:
  - name: joint_10
    kp: 120
    kd: 8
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
dds:
  enabled: true
  domain_id: 0
  # Empty: the built-in loopback-only Cyclone config (tools/config/cyclonedds-loopback.xml): only
  # consoles on the cart itself reach the daemon. Keep it so until DDS Security (authenticated
  # consoles) is configured: the command path is not authenticated yet.
  config: ""
  telemetry_decimation: 1
  status_period_s: 0.1
  on_client_lost: hold
# The ROS 2 / CRTK profile: off on the cart. Its state_command / servo_jp / move_jp are as
# unauthenticated as the native command path; turn it on only where that is acceptable.
ros2:
  enabled: false
