"""The robot loop around the law: estimate, model feedback, pose loop, hold recovery, speed limits,
cmd_vel, wheel odometry."""
