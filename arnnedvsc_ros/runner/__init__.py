"""Process launcher for a plain venv (no ros2 launch): ``arnnedvsc run`` and the ROS benchmark."""
