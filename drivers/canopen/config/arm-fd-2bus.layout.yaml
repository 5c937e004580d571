# The whole arm's CAN layout on two CAN FD buses at 1 kHz (1 Mbit/s arbitration, 5 Mbit/s data),
# numbered as the η column of the paper's Table 1 (as the plant, sim/plant/config/
# laparoscopic_arm.yaml): the eight actuated joints 1-3, 7-11 as CiA 402 drives (7-9 the orienting
# wrist; link-side encoders on 10 and 11, the end effector) and the passive joints 4-6 (η = 0, the
# braked set-up wrist) as CiA 406 encoder nodes. Node ids are the joint numbers. Only `period_s`
# and `hal.canopen`: check it and print each bus's load with
#   ./build/bin/trocar-can-layout drivers/canopen/config/arm-fd-2bus.layout.yaml
# (trocard serves it as hal.canopen.buses: canopen::CanopenLayoutBus, one SocketCAN channel per
# bus, and prints these loads before it starts).
# Per bus and cycle: SYNC, one master RPDO carrying every drive's controlword + target torque
# (4 bytes each; each drive maps its slice behind dummy entries), one FD TPDO per drive
# (statusword, torque, position, velocity: 12 bytes; + link position: 16 bytes), one 4-byte FD
# TPDO per encoder. Scalings are placeholders: CHECK them against the drives' commissioning data.
# The split is the one with the lowest highest load (49.0 % and 49.3 % worst case): one
# end-effector drive on each bus. With joints 10 and 11 on one bus (drives 1-3, 7, 8 | 9, 10, 11
# and the encoders) the loads are 48.2 % and 50.1 % (docs/BENCHMARKS.md, CAN).
period_s: 0.001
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
      - name: bus_a
        interface: can0
        fd: true
        bit_rate: 1000000
        data_bit_rate: 5000000
        max_bus_load: 0.6
        drives:
          # joint 1 is prismatic: its units are metres (counts per m, N per 1000 per mille).
          # Rated 600 N and 60 N·m on joints 2-3: the plant's and the whole-arm config's
          # max_torque, so the drives' clamp (1000 per mille) is not below the controller's.
          - {joint: joint_1, node_id: 1, counts_per_unit: 819200.0, velocity_counts_per_unit: 819200.0,
             rated_torque: 600.0, position_range: 0.5, max_velocity: 0.5}
          - {joint: joint_2, node_id: 2, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 60.0, position_range: 3.2, max_velocity: 5.0}
          - {joint: joint_3, node_id: 3, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 60.0, position_range: 3.2, max_velocity: 5.0}
          # Joints 7-9, the orienting wrist, sized to the plant's (laparoscopic_arm.yaml j7-j9:
          # 100:1 gearheads, 10 N·m peak) and trocard-sim-arm.yaml's limits (max_torque 10 N·m,
          # max_velocity 3 rad/s, hard limits ±1.7 rad): rated_torque 10 N·m with the default
          # 1000 per mille clamp is that peak; position_range 3.2 rad and max_velocity 10 rad/s
          # cover the limits with room for an overshoot.
          - {joint: joint_7, node_id: 7, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 10.0, position_range: 3.2, max_velocity: 10.0}
          - joint: joint_10
            node_id: 10
            counts_per_unit: 65189.86
            velocity_counts_per_unit: 954.93
            rated_torque: 4.78
            max_torque_permille: 1046
            position_range: 3.2
            max_velocity: 20.0
            link_encoder: {counts_per_unit: 166886.05, subindex: 1}
      - name: bus_b
        interface: can1
        fd: true
        bit_rate: 1000000
        data_bit_rate: 5000000
        max_bus_load: 0.6
        drives:
          # joint_8, joint_9: the rest of the orienting wrist, rated as joint_7.
          - {joint: joint_8, node_id: 8, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 10.0, position_range: 3.2, max_velocity: 10.0}
          - {joint: joint_9, node_id: 9, counts_per_unit: 65189.86, velocity_counts_per_unit: 954.93,
             rated_torque: 10.0, position_range: 3.2, max_velocity: 10.0}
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
