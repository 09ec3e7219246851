"""Analysis of recorded runs: bags -> Trace-like runs -> the ``arnnedvsc sim`` metrics, timing,
comparison tables and plots. No rclpy: a bag is analysable without a ROS runtime."""
