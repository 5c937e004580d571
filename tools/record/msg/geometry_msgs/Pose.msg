# A position and an orientation.
geometry_msgs/Point position
geometry_msgs/Quaternion orientation
