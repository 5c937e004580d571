joint_names: []
points:
  - {time_from_start: 1.0, positions: []}
