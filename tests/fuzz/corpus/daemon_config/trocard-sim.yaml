# trocard on the simulated arm (HAL backend `sim`): the paper's end effector, joints 10 and 11,
# tracked by PD + DRNN with the paper's adaptive gains (section 4.2). The other joints are held
# by the plant's scenario (sim/plant/config/laparoscopic_arm.yaml).
arm_id: arm0
period_s: 0.001
mode: adaptive
learning: true
log_level: info
state_directory: ""
telemetry_decimation: 1
rt:
  fifo: true
  priority: 80
  lock_memory: true
hal:
  backend: sim
  sim:
    plant_file: ""
trajectory:
  max_points: 4096
  goal_time_tolerance: 0.5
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
      acceleration_scale: 40.0
      delta1: 0.02
      delta2: 0.02
      delta3: 0.15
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
      acceleration_scale: 40.0
      delta1: 0.02
      delta2: 0.02
      delta3: 0.15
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
  # Empty: the project's loopback-only Cyclone config (tools/config/cyclonedds-loopback.xml, built
  # in). On the cart, point this at the site's Cyclone XML for the real network.
  config: ""
  telemetry_decimation: 1
  status_period_s: 0.1
  on_client_lost: hold
