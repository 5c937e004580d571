joint_names: [joint_10]
points: []
