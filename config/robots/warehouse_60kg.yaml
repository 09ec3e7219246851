# The robot preset (config/dmr_robot.yaml: internal-model feedback, innovation learning, a
# velocity estimator for 4096-count encoders, a pose loop) on a 60 kg, 48 V warehouse robot
# with 1 mH motors. Only the robot's constants (dmr.*), its supply and a reference it can
# follow differ from the preset. Everything else follows them: the model form
# (controller.nominal_form auto: the zero-order hold, since L/R = 1 ms is below the 2.5 ms
# sample time and the Euler form's a0 would be -1.5) and the gains (robot.gains derived;
# `arnnedvsc params --check` prints them): top speed r V / (K_b N) = 1.6 m/s, top yaw rate
# 6.4 rad/s, so friction band 3.78 x the stick band = [0.038 m/s, 0.15 rad/s], input scale
# [3.67 m/s, 0.93 rad/s, 480 V], k_x 2.73 /s, k_y 0.36 /m^2, k_theta 0.56 /m (a 0.5 m track).
#   arnnedvsc sim --config config/robots/warehouse_60kg.yaml --duration 20 --out out/warehouse_60kg
/**:
  ros__parameters:
    sample_time: 0.0025
    seed: 0
    dmr:
      # M [kg]: an AMR chassis with batteries, unloaded
      mass: 60.0
      # I [kg m^2]: about M (0.29 m)^2, a 0.6 x 0.8 m box
      inertia: 5.0
      # r [m]: 200 mm polyurethane drive wheels
      wheel_radius: 0.1
      # L [m]
      wheel_separation: 0.5
      # L_a [H]: 1 mH, L/R = 1 ms (a 48 V, 200 W brushed motor)
      inductance: [0.001, 0.001]
      # R [ohm]: stall current 48 A
      resistance: [1.0, 1.0]
      # K_b [V s/rad]: 400 rad/s (3800 rpm) no-load at 48 V
      back_emf: [0.12, 0.12]
      # K_t [N m/A] = K_b (SI)
      torque_constant: [0.12, 0.12]
      # N: no-load wheel rate 48 / (K_b N) = 16 rad/s, 1.6 m/s
      gear_ratio: [25.0, 25.0]
      # J_m [kg m^2]: reflects as N^2 J / r^2 = 3.1 kg per wheel
      rotor_inertia: [5.0e-5, 5.0e-5]
      # breakaway force [N]: 2.5 % of the weight (rolling resistance, casters)
      force_coulomb: [15.0, -15.0]
      # Stribeck drop [N]
      force_stribeck: [3.0, -3.0]
      # [N s/m]
      force_viscous: 5.0
      # breakaway torque [N m]: casters swivelling, about the force at L/2
      torque_coulomb: [4.0, -4.0]
      # [N m]
      torque_stribeck: [1.0, -1.0]
      # [N m s/rad]
      torque_viscous: 1.0
      # [m/s, rad/s]: below 1 % of the top speeds
      stick_band: [0.01, 0.04]
      # [m/s, rad/s]
      stribeck_velocity: [0.05, 0.2]
    plant:
      model: dmr
      initial_pose: [0.0, 0.0, 1.5707963267948966]
      supply_voltage: 48.0
      encoder_counts: 4096
    reference:
      shape: circle
      radius: 2.0
      omega: 0.4
      ramp_time: 3.0
    controller:
      type: arnnedvsc
      mode: causal
      # auto: the printed Euler form (42)-(44) while L/R >= 4 sample times, else the
      # zero-order hold (valid for any motor)
      nominal_form: auto
      voltage_limit: 48.0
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
