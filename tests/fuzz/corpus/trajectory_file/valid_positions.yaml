joint_names: [joint_10, joint_11]
points:
  - {time_from_start: 0.5, positions: [0.1, -0.1]}
  - {time_from_start: 1.0, positions: [0.2, 0.0]}
