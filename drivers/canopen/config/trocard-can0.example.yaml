# Example trocard config for a real cart: the end effector's joints 10 and 11 as two CiA 402 drives
# (Maxon EPOS4- or Elmo Gold-class) on can0 at 1 Mbit/s, classic CAN, cyclic synchronous torque
# (CST, 0x6060 = 10), SYNC at the control rate (1 kHz). Copy it, then check every value marked
# "CHECK" against the drive's commissioning data before a motor is powered.
#
# Bring the interface up first (outside trocard), e.g.
#   ip link set can0 type can bitrate 1000000 restart-ms 100 && ip link set can0 up
#
# Bus budget (trocar::canopen::bus_budget, printed by the HIL suite): per 1 ms cycle SYNC + per
# drive RPDO1 (4 B) + TPDO1 (8 B) + TPDO2 (4 B) = 7 frames, 705 bits with worst-case stuffing
# → 70.5 % of 1 Mbit/s, plus heartbeats ≈ 71.2 %; under max_bus_load (80 %). A third joint on the
# same bus at 1 kHz would not fit (≈ 104 %): the config is then refused at load — use a second
# bus, a lower rate (period_s: 0.002) or CAN FD.
#
# Scaling (the master converts, the drives keep their native units):
# - position 0x6064 / 0x607A: encoder increments. Maxon MILE 1024 CPT, quadrature → 4096 inc per
#   motor turn, behind a 100:1 gearhead → 409600 inc per joint turn = 65189.86 counts/rad.
# - velocity 0x606C: EPOS4 reports motor rpm by default (0x60A9 "SI unit velocity"): 1 rad/s at
#   the joint = 100 × 60 / 2π = 954.93 rpm at the motor. For an Elmo (counts/s), use
#   velocity_counts_per_unit = counts_per_unit.
# - torque 0x6071 / 0x6077: per mille of the motor rated torque 0x6076. rated_torque below is the
#   joint-side torque that 1000 ‰ stands for: 0x6076 × gear ratio × gear efficiency, here
#   0.0637 N·m × 100 × 0.75 = 4.78 N·m (CHECK). max_torque_permille (0x6072) = 5 N·m / 4.78 N·m
#   → 1046 ‰, the joints' 5 N·m.
# The loader refuses scalings whose position_range / max_velocity overflow the 32-bit PDO fields.
arm_id: arm0
period_s: 0.001
mode: adaptive
learning: true
# On hardware the network learns from the torque the drives can deliver, never past its own clamp:
# with the paper's literal law (false) a late TPDO or a late cycle saturates the PD torque and the
# network integrates it without bound (tests/runtime/late_master_test.cpp).
anti_windup: true
log_level: info
state_directory: /var/lib/trocard
telemetry_decimation: 1
rt:
  fifo: true
  priority: 80
  lock_memory: true
  # cpus: [3]   # pin the control thread to an isolated core (isolcpus / nohz_full)
hal:
  backend: canopen
  canopen:
    interface: can0
    fd: false
    bit_rate: 1000000
    max_bus_load: 0.8
    mode: cst                        # csp: the drives close the position loop (0x607A)
    master_node_id: 127              # master heartbeat 0x77F
    master_heartbeat_ms: 10
    drive_consumer_timeout_ms: 50    # 0x1016: a drive quick-stops 50 ms after the master falls silent
    drive_heartbeat_ms: 20           # 0x1017
    heartbeat_timeout_ms: 100        # the master faults a drive whose heartbeat is 100 ms late
    quick_stop_option: 2             # 0x605A: quick-stop ramp, then switch on disabled
    abort_connection_option: 3       # 0x6007: quick stop on master heartbeat loss
    stale_fault_cycles: 10           # 10 cycles without TPDO: fault 0x8250
    sdo_timeout_ms: 100
    boot_timeout_ms: 2000
    drives:
      - joint: joint_10
        node_id: 10                  # CHECK: the drive's DIP switches / 0x2000
        counts_per_unit: 65189.86
        velocity_counts_per_unit: 954.93
        rated_torque: 4.78
        max_torque_permille: 1046
        position_range: 3.2          # |θ| the 32-bit counts must represent [rad]
        max_velocity: 20.0           # |θ̇| 0x606C must represent [rad/s]
        # A link-side (load) encoder behind the transmission, read by the drive as CiA 402
        # 0x60E4 "additional position actual value" (e.g. EPOS4 SSI/auxiliary encoder input,
        # CHECK the drive's sub-index). The master maps it behind the velocity in TPDO2 (8 bytes);
        # TPDO1 is full, so `tpdo: 1` is refused. Only on a joint with a `transmission` (checked
        # at load). Budget: each one adds 40 bits per cycle with worst-case stuffing: with both
        # joints at 1 kHz 78.5 % + heartbeats ≈ 79.8 %, just under max_bus_load.
        # link_encoder:
        #   counts_per_unit: 166886.05   # 2^20 counts per link turn (20-bit absolute) per rad
        #   offset: 0.0                  # link angle at 0 counts [rad]
        #   subindex: 1                  # 0x60E4 sub 1: the first additional position
        #   tpdo: 2
        # The make and model that must answer at this node id (0x1018:01 vendor id, :02 product
        # code), read after the device type at configure and at every re-configuration: another
        # vendor's or model's device here (a spare of another type, another joint's drive) gets
        # nothing written and stays faulted. Revision and serial number are not checked, so a
        # firmware update or a spare of the same product is accepted. CHECK both against the
        # drive itself: `candump can0,58A:7FF &`, then `cansend can0 60A#4018100100000000` (SDO
        # upload of 0x1018:01 from node 10) and `cansend can0 60A#4018100200000000` (:02).
        # identity: {vendor_id: 0x........, product_code: 0x........}
      - joint: joint_11
        node_id: 11
        counts_per_unit: 65189.86
        velocity_counts_per_unit: 954.93
        rated_torque: 4.78
        max_torque_permille: 1046
        position_range: 3.2
        max_velocity: 20.0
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
  config: ""                         # the site's Cyclone DDS XML for the cart's network
  telemetry_decimation: 1
  status_period_s: 0.1
  on_client_lost: hold
