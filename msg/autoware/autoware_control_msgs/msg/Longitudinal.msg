# autoware_control_msgs/msg/Longitudinal (base_link x axis; forward positive).
builtin_interfaces/Time stamp
builtin_interfaces/Time control_time
float32 velocity              # m/s
float32 acceleration          # m/s^2
float32 jerk                  # m/s^3
bool is_defined_acceleration  # the acceleration above is filled in
bool is_defined_jerk          # the jerk above is filled in
