# The state of a set of joints: name[i] has position[i], velocity[i], effort[i] (an array may be
# empty when that quantity is not given).
std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
