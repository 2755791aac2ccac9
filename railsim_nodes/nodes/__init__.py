"""railsim ROS 2 nodes (thin rclpy wrappers around railsim_nodes.physics)."""
