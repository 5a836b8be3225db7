# tier4_vehicle_msgs/msg/BatteryStatus: what Autoware's vehicle interfaces publish on
# /vehicle/status/battery_charge.
builtin_interfaces/Time stamp
float32 energy_level  # state of charge, percent (0..100)
