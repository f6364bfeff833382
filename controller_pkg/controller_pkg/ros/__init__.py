"""ROS 2 nodes over the controller library (the only place that imports rclpy)."""
