# The robot's side of the hardware mode (launch/robot.launch.py; docs/real-robot.md): cmd_vel
# in, a forward_command_controller's commands out, wheel odometry and the watchdog. Load it
# after the law's preset (config/dmr_robot.yaml, or your tuned one); set the joint names,
# the command topic and scaling, the rate and the limits to your robot's.
/**:
  ros__parameters:
    sample_time: 0.01             # the hardware's period (joint_state_broadcaster at 100 Hz)
    left_wheel_names: [left_wheel_joint]
    right_wheel_names: [right_wheel_joint]
    reference:
      source: cmd_vel
    cmd_vel:
      stamped: true               # TwistStamped (diff_drive_controller's); Nav2's default: false
    cmd_vel_timeout: 0.5
    linear:
      x:
        max_velocity: 1.0
        max_acceleration: 0.5
        max_deceleration: 1.0
        max_jerk: 5.0             # an acceleration step would be a voltage step
    angular:
      z:
        max_velocity: 1.5
        max_acceleration: 0.5
        max_deceleration: 1.0
        max_jerk: 5.0
    controller:
      input_timeout: 0.1          # no joint state for this long: 0, held
    hardware:
      state_topic: /joint_states
      feedback: velocity          # or position (differenced over the states' stamps)
      command_topic: /wheel_controller/commands
      command_joints: [left_wheel_joint, right_wheel_joint]
      command_scale: 1.0          # volts; a duty cycle in [-1, 1]: 1/supply, with
      command_limit: 0.0          #   command_limit 1.0
      max_voltage_step: 1.92      # V per step: 8 % of a 24 V supply (set yours)
      friction_feedforward: 0.5   # the breakaway through the stick band (design-notes)
    odometry:
      odom_frame_id: odom
      base_frame_id: base_link
      publish_rate: 50.0
      enable_odom_tf: true
    watchdog:
      timeout: 0.05
      joints: 2
