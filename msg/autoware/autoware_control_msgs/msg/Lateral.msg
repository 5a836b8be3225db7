# autoware_control_msgs/msg/Lateral (Ackermann platforms: one virtual steered tire; left positive).
builtin_interfaces/Time stamp
builtin_interfaces/Time control_time
float32 steering_tire_angle                  # rad
float32 steering_tire_rotation_rate          # rad/s
bool is_defined_steering_tire_rotation_rate  # the rate above is filled in
