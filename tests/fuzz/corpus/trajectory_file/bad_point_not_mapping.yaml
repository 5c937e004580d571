joint_names: [joint_10]
points:
  - 1.0
