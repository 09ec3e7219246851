# The robot preset (config/dmr_robot.yaml: internal-model feedback, innovation learning, a
# velocity estimator for 4096-count encoders, a pose loop) on the paper's DMR (Hwang & Hung
# 2019, Table I). Only the robot's constants (dmr.*), its supply and a reference it can follow
# differ from the preset. Everything else follows them: the model form (controller.nominal_form
# auto: the printed Euler form (42)-(44), since L/R = 82 ms is 33 sample times) and the gains
# (robot.gains derived; `arnnedvsc params --check` prints them): top speed r V / (K_b N) = 2.13
# m/s, top yaw rate 17.1 rad/s, so friction band 3.78 x the 0.25 stick band = 0.94 m/s, input
# scale [4.89 m/s, 2.49 rad/s, 240 V], k_x 7.29 /s, k_y 1.45 /m^2, k_theta 1.11 /m: the tuned
# preset's own numbers, since the preset was tuned on this robot.
#   arnnedvsc sim --config config/robots/paper_dmr.yaml --duration 20 --out out/paper_dmr
/**:
  ros__parameters:
    sample_time: 0.0025
    seed: 0
    dmr:
      # M [kg]: Table I's body
      mass: 20.0
      # I [kg m^2]: Table I (about M (L/2)^2 x 1.6, mass off the axle)
      inertia: 0.5
      # r [m]
      wheel_radius: 0.08
      # L [m]: the contact points
      wheel_separation: 0.25
      # L_a [H]: 82 mH, L/R = 82 ms, far slower than a small motor's
      inductance: [0.082, 0.082]
      # R [ohm]
      resistance: [1.0, 1.0]
      # K_b [V s/rad] = K_t in SI units (one motor constant)
      back_emf: [0.03, 0.03]
      # K_t [N m/A]
      torque_constant: [0.03, 0.03]
      # N: no-load wheel rate 24 V / (K_b N) = 26.7 rad/s, 2.1 m/s
      gear_ratio: [30.0, 30.0]
      # J_m [kg m^2]: not in the paper
      rotor_inertia: [0.0, 0.0]
      # breakaway force [N]: 2.2 % of the weight
      force_coulomb: [4.53, -4.26]
      # Stribeck drop [N]
      force_stribeck: [2.07, -1.76]
      # [N s/m]
      force_viscous: 0.47
      # breakaway torque [N m]
      torque_coulomb: [4.66, -4.38]
      # [N m]
      torque_stribeck: [1.96, -1.78]
      # [N m s/rad]
      torque_viscous: 0.5
      # [m/s, rad/s]: Table I
      stick_band: [0.25, 0.25]
      # [m/s, rad/s]
      stribeck_velocity: [0.1, 0.1]
    plant:
      model: dmr
      initial_pose: [0.0, 0.0, 1.5707963267948966]
      supply_voltage: 24.0
      encoder_counts: 4096
    reference:
      shape: circle
      radius: 3.0
      omega: 0.496
      ramp_time: 3.0
    controller:
      type: arnnedvsc
      mode: causal
      # auto: the printed Euler form (42)-(44) while L/R >= 4 sample times, else the
      # zero-order hold (valid for any motor)
      nominal_form: auto
      voltage_limit: 24.0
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
