joint_names: [joint_10]
