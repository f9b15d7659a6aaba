"""The ROS glue: the topic contract (types and QoS), message converters and diagnostics, and the
rclpy helpers the nodes share (start-up, readiness, parameters, senders, sim time, TF, scene)."""
