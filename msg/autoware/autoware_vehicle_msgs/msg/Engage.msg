# autoware_vehicle_msgs/msg/Engage.
builtin_interfaces/Time stamp
bool engage
