# The robot preset (config/dmr_robot.yaml: internal-model feedback, innovation learning, a
# velocity estimator for 4096-count encoders, a pose loop) on a TurtleBot3-Burger-class robot
# (1 kg, 12 V, XL430-class geared motors). Only the robot's constants (dmr.*), its supply and a
# reference it can follow differ from the preset. Everything else follows them: the model form
# (controller.nominal_form auto: the zero-order hold, since L/R = 0.12 ms is a twentieth of
# the sample time and the Euler form's a0 would be -20.5) and the gains (robot.gains derived;
# `arnnedvsc params --check` prints them): top speed r V / (K_b N) = 0.25 m/s, top yaw rate
# 3.1 rad/s, so friction band 3.78 x the stick band = [0.019 m/s, 0.11 rad/s] (the paper's
# 0.94 m/s would be four times the top speed), input scale [0.58 m/s, 0.46 rad/s, 120 V],
# k_x 1.34 /s, k_y 3.55 /m^2, k_theta 1.74 /m (a smaller, slower robot).
#   arnnedvsc sim --config config/robots/turtlebot3_burger.yaml --duration 20 --out out/turtlebot3_burger
/**:
  ros__parameters:
    sample_time: 0.0025
    seed: 0
    dmr:
      # M [kg]: the Burger with its battery and SBC
      mass: 1.0
      # I [kg m^2]: about M (0.1 m)^2, the mass within the 0.14 m footprint
      inertia: 0.01
      # r [m]: the 66 mm wheel
      wheel_radius: 0.033
      # L [m]: the Burger's track
      wheel_separation: 0.16
      # L_a [H]: 1 mH, L/R = 0.12 ms (a small coreless motor)
      inductance: [0.001, 0.001]
      # R [ohm]: stall current 12 V / 8.6 = 1.4 A
      resistance: [8.6, 8.6]
      # K_b [V s/rad] at the motor shaft
      back_emf: [0.0061, 0.0061]
      # K_t [N m/A] = K_b (SI)
      torque_constant: [0.0061, 0.0061]
      # N: the XL430's reduction; no-load 12 / (K_b N) = 7.6 rad/s, 0.25 m/s; stall 2.2 N m at the wheel
      gear_ratio: [258.5, 258.5]
      # J_m [kg m^2]: a 1e-7 rotor reflects as N^2 J / r^2 = 6.1 kg per wheel, 12 kg against the 1 kg body
      rotor_inertia: [1.0e-7, 1.0e-7]
      # breakaway force [N]: 2 % of the weight (wheels, ball caster)
      force_coulomb: [0.2, -0.2]
      # Stribeck drop [N]
      force_stribeck: [0.05, -0.05]
      # [N s/m]: gear losses growing with speed
      force_viscous: 0.05
      # breakaway torque [N m]: the force at L/2
      torque_coulomb: [0.016, -0.016]
      # [N m]
      torque_stribeck: [0.004, -0.004]
      # [N m s/rad]
      torque_viscous: 0.002
      # [m/s, rad/s]: 2 % of the top speeds (the Table I band, 0.25 m/s, is the whole range)
      stick_band: [0.005, 0.03]
      # [m/s, rad/s]: a tenth of the top speeds
      stribeck_velocity: [0.02, 0.1]
    plant:
      model: dmr
      initial_pose: [0.0, 0.0, 1.5707963267948966]
      supply_voltage: 12.0
      encoder_counts: 4096
    reference:
      shape: circle
      radius: 0.5
      omega: 0.3
      ramp_time: 3.0
    controller:
      type: arnnedvsc
      mode: causal
      # auto: the printed Euler form (42)-(44) while L/R >= 4 sample times, else the
      # zero-order hold (valid for any motor)
      nominal_form: auto
      voltage_limit: 12.0
      hold_recovery: true
    surface:
      h1: [0.2, 0.2]
      h2: [-0.01, -0.01]
      t1: [1.0, 1.0]
      t2: [-0.9, -0.9]
    dvsc:
      alpha: 0.001
      mu: 0.003
      beta: 0.005
      c1: 1.1
      c2: 0.98
      c3: 400.0
    arnn:
      beta_tilde: 0.005
      kappa: 0.5
      # arnn.gamma = [g1, g2 / v_max^2, g3 / v_max^2, g4]: [9.5802, 0.000239862, 0.0858761,
      # 0.0005] here
      gamma_relative: [9.5802, 0.0010916386133333334, 0.39083167288888887, 0.0005]
      eta: [1.47852e-05, 0.0001, 0.0001, 0.15]
      ns1: 1.0
      ns2: 0.9
    robot:
      feedback: model
      input_hold: 0.696608
      surface_decay: 0.0744797
      switching_scale: 0.0
      # every robot-specific gain follows the robot's constants (docs/design-notes.md)
      gains: derived
      # robot.friction_band = this x dmr.stick_band: 0.944521 m/s, rad/s here
      friction_band_per_stick_band: [3.778084, 3.778084]
      filter_time_constant: 0.0179092
      estimator_time_constant: 0.0148585
      learning_law: innovation
      # the law's preview carries the learned correction with the zoh form (issue 17:
      # without it a constant learned correction left a steady error); off with Euler
      learned_preview: auto
      # robot.input_scale = this x [v_max, w_max, V, V]: [4.88663, 2.4899, 240, 240] here
      input_scale_relative: [2.2906078125000002, 0.145892578125, 10.0, 10.0]
      learn_when_saturated: false
      learn_in_stick_band: true
      learning_filter_time_constant: 0.0132607
      # robot.learning_noise_level = this x [r / h, 2 r / (L h)]: 0.000355667 here
      learning_noise_level_relative: [1.111459375e-05, 1.38932421875e-06]
      model_correction_time_constant: 0.125
      model_correction_slow_time_constant: 0.1
    pose_loop:
      enabled: true
      # k_x = this x v_max / L, k_y = this / L^2, k_theta = this / L: 7.28711, 1.45445, 1.11165 here
      k_x_relative: 0.853958203125
      k_y_relative: 0.090903125
      k_theta_relative: 0.2779125
      speed_limit: 0.85
    sim:
      duration: 15.0
