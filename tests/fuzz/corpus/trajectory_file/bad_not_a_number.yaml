joint_names: [joint_10]
points:
  - {time_from_start: soon, positions: [0.1]}
