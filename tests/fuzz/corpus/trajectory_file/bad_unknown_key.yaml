joint_names: [joint_10]
points: []
speed: 3
