"""Files and bags: result files written atomically, rosbag2 bags read back, the
installed config, and the Foxglove live view. No rclpy."""
