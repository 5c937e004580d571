joint_names: [joint_10]
points:
  - {time_from_start: "1\0x", positions: [0.1]}
