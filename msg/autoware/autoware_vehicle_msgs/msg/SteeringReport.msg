# autoware_vehicle_msgs/msg/SteeringReport.
builtin_interfaces/Time stamp
float32 steering_tire_angle  # rad, left positive
