"""rclpy helpers shared by the nodes: start-up, readiness, parameter declaration."""
