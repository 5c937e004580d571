# A pose with a reference frame and a timestamp.
std_msgs/Header header
geometry_msgs/Pose pose
