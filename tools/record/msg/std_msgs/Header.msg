# When and in which frame a stamped message's data is.
builtin_interfaces/Time stamp
string frame_id
