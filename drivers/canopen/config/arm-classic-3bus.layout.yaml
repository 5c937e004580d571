# The whole arm's CAN layout on three classic CAN buses at 500 Hz (1 Mbit/s), numbered as the
# η column of the paper's Table 1 (as the plant and arm-fd-2bus.layout.yaml, beside which it
# stands): the eight actuated joints 1-3, 7-11 as CiA 402 drives (7-9 the orienting wrist;
# link-side encoders on 10 and 11, the end effector) and the passive joints 4-6 (η = 0, the braked
# set-up wrist) as CiA 406 encoder nodes. Node ids are the joint numbers. Only
# `period_s` and `hal.canopen`: check it and print each bus's load with
#   ./build/bin/trocar-can-layout drivers/canopen/config/arm-classic-3bus.layout.yaml
# (trocard serves it as hal.canopen.buses: canopen::CanopenLayoutBus, one SocketCAN channel per
# bus, and prints these loads before it starts).
# Per bus and cycle: SYNC and per drive RPDO1 (4 B), TPDO1 (8 B), TPDO2 (4 B; 8 B with the link
# position), per encoder its TPDO1 (4 B). Scalings are placeholders: CHECK them.
period_s: 0.002
hal:
  backend: canopen
  canopen:
    mode: cst
    master_node_id: 127
    master_heartbeat_ms: 10
    drive_consumer_timeout_ms: 50
    drive_heartbeat_ms: 20
    heartbeat_timeout_ms: 100
    buses:
      - name: base
        interface: can0
        fd: false
        bit_rate: 1000000
        max_bus_load: 0.6
        drives:
          # Rated 600 N (joint 1, prismatic, in metres) and 60 N·m on joints 2-3: the plant's and
          # the whole-arm config's max_torque, so the drives' clamp is not below the controller's.
          - {joint: joint_1, node_id: 1, counts_per_unit: 819200.0, velocity_counts_per_unit: 819200.0,
             rated_torque: 600.0, position_range: 0.5, max_velocity: 0.5}
          - {joint: joint_2, node_id: 2, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 60.0, position_range: 3.2, max_velocity: 5.0}
          - {joint: joint_3, node_id: 3, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 60.0, position_range: 3.2, max_velocity: 5.0}
      - name: arm
        interface: can1
        fd: false
        bit_rate: 1000000
        max_bus_load: 0.6
        drives:
          # Joints 7-9, the orienting wrist, rated as in arm-fd-2bus.layout.yaml (the plant's
          # 10 N·m gearheads and trocard-sim-arm.yaml's limits).
          - {joint: joint_7, node_id: 7, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 10.0, position_range: 3.2, max_velocity: 10.0}
          - {joint: joint_8, node_id: 8, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 10.0, position_range: 3.2, max_velocity: 10.0}
          - {joint: joint_9, node_id: 9, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 10.0, position_range: 3.2, max_velocity: 10.0}
      - name: tool
        interface: can2
        fd: false
        bit_rate: 1000000
        max_bus_load: 0.6
        drives:
          - joint: joint_10
            node_id: 10
            counts_per_unit: 65189.86
            velocity_counts_per_unit: 954.93
            rated_torque: 4.78
            max_torque_permille: 1046
            position_range: 3.2
            max_velocity: 20.0
            link_encoder: {counts_per_unit: 166886.05, subindex: 1}
          - joint: joint_11
            node_id: 11
            counts_per_unit: 65189.86
            velocity_counts_per_unit: 954.93
            rated_torque: 4.78
            max_torque_permille: 1046
            position_range: 3.2
            max_velocity: 20.0
            link_encoder: {counts_per_unit: 166886.05, subindex: 1}
        encoders:
          # The passive set-up wrist, joints 4-6 (η = 0), read joint-side: CiA 406 0x6004 position
          # value; e.g. a 2^20-count absolute single-turn encoder (the plant's
          # passive_counts_per_rev).
          - {joint: joint_4, node_id: 4, counts_per_unit: 166886.05}
          - {joint: joint_5, node_id: 5, counts_per_unit: 166886.05}
          - {joint: joint_6, node_id: 6, counts_per_unit: 166886.05}
