# autoware_control_msgs/msg/Control, field for field as autowarefoundation/autoware_msgs publishes it
# (comments are ev_plant's). Steering and longitudinal targets for one control cycle.
builtin_interfaces/Time stamp          # when the command was made
builtin_interfaces/Time control_time   # when it should be achieved (optional)
Lateral lateral
Longitudinal longitudinal
