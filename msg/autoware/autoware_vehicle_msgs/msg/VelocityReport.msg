# autoware_vehicle_msgs/msg/VelocityReport.
std_msgs/Header header
float32 longitudinal_velocity  # m/s, forward positive
float32 lateral_velocity       # m/s, left positive
float32 heading_rate           # rad/s, counter-clockwise positive
