joint_names:
  - joint_11
points:
  - time_from_start: 0.5
    positions: [0.1]
    velocities: [0.2]
    accelerations: [0.0]
  - time_from_start: 1.5
    positions: [-0.2]
    velocities: [0.0]
    accelerations: [0.0]
