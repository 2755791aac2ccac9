"""Physics core (numpy/scipy/numba only; never imports rclpy)."""
