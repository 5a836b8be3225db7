# tf2_msgs/msg/TFMessage (the message only: tf2_msgs' services and actions are not built here).
geometry_msgs/TransformStamped[] transforms
