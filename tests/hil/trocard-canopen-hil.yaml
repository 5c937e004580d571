# trocard on the canopen backend against trocar-sim-drive on vcan0 (the HIL suite, issue 6):
# the paper's end effector, joints 10 and 11, as CiA 402 drives 10 and 11 in CST mode, tracked by
# PD + DRNN with the sim config's adaptive gains. The emulator moves the project's plant
# (trocar::plant, default arm), so the figures compare with the sim backend's.
#
# Period 4 ms: what the qemu TCG guest keeps on a shared CI host (the daemon's RT thread, the
# emulator stepping the plant with 20 RK4 substeps per SYNC, and candump share 2 emulated CPUs;
# at 2 ms a loaded host made the guest miss TPDOs by several cycles). The adaptive gains of the
# 1 kHz sim config stay stable at 4 ms on this plant; the derivative gains are halved (kd = 4):
# the sampled velocity loop's pole is 1 - kd·T/J (J = 0.03 kg·m² reflected), and with kd = 8 a
# TCG stall that stretches one period to 8 ms made kd·T/J > 2 (unstable for that cycle: torque
# saturated and 0.2 rad following errors on a loaded host). kd = 4 keeps kd·T/J < 2 up to 15 ms
# and is about critically damped at 4 ms. Sim backend, same config: RMSE ≈ 0.6 mrad.
#
# Scaling: the plant's encoders have 4096 counts per motor turn behind a 100:1 gear, so
# 409600 / 2π = 65189.86 counts per joint radian (position and velocity, counts/s); torque in per
# mille of 1 N·m (0x6076 = 1000 mN·m), limited to 5000 ‰ = the joints' 5 N·m.
arm_id: hil0
period_s: 0.004
mode: adaptive
learning: true
# The network learns from the torque the drives can deliver and never past its own clamp. With the
# paper's literal law a late TPDO or a stretched cycle drives the PD torque into the 5 N·m limit,
# and the network goes on integrating it: after a loaded run the HIL's output weights stood at
# |ω(3)| ≈ 150 (a raw output of ±1000 N·m behind the ±5 clamp), so the network held the full torque
# against the PD and the joint ran away (tests/runtime/late_master_test.cpp reproduces it).
anti_windup: true
log_level: warn
state_directory: ""
telemetry_decimation: 1
rt:
  fifo: true
  priority: 80
  lock_memory: true
  heap_prefault_bytes: 4194304
hal:
  backend: canopen
  canopen:
    interface: vcan0
    fd: false
    bit_rate: 1000000
    max_bus_load: 0.8
    mode: cst
    master_node_id: 127
    master_heartbeat_ms: 20          # 0x77F every 5 cycles
    drive_consumer_timeout_ms: 100   # 0x1016 on each drive: quick stop (0x6007 = 3) after 100 ms
    drive_heartbeat_ms: 20           # 0x1017 on each drive
    heartbeat_timeout_ms: 100        # the master's limit for a drive's heartbeat (25 cycles)
    quick_stop_option: 2
    abort_connection_option: 3
    stale_fault_cycles: 10
    sdo_timeout_ms: 200
    boot_timeout_ms: 3000
    drives:
      - joint: joint_10
        node_id: 10
        counts_per_unit: 65189.86
        velocity_counts_per_unit: 65189.86
        rated_torque: 1.0
        max_torque_permille: 5000
        position_range: 3.2
        max_velocity: 20.0
        # trocar-sim-drive's 0x1018 (vendor "trsd", product 0x402 for a drive): read after 0x1000
        # at configure and at every re-configuration, so the HIL runs the identity check.
        identity: {vendor_id: 0x74727364, product_code: 0x402}
      - joint: joint_11
        node_id: 11
        counts_per_unit: 65189.86
        velocity_counts_per_unit: 65189.86
        rated_torque: 1.0
        max_torque_permille: 5000
        position_range: 3.2
        max_velocity: 20.0
        identity: {vendor_id: 0x74727364, product_code: 0x402}
trajectory:
  max_points: 4096
  goal_time_tolerance: 0.5
safety:
  following_error_timeout_cycles: 100
  # TCG delivers an occasional TPDO a cycle or more late when the host is loaded: tolerated up
  # to 6 cycles (24 ms); 7 SYNCs without a TPDO is a stale-feedback fault (before the bus's own
  # 0x8250 at stale_fault_cycles).
  max_feedback_age_cycles: 6
  max_consecutive_overruns: 50
  mode_blend_cycles: 100
joints:
  - name: joint_10
    kp: 120
    kd: 4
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
    kd: 4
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
  enabled: false
