# The robot preset (config/dmr_robot.yaml: internal-model feedback, innovation learning, a
# velocity estimator for 4096-count encoders, a pose loop) on a 15 kg, 24 V outdoor robot (a
# four-wheeler class chassis driven as a differential pair). Only the robot's constants
# (dmr.*), its supply and a reference it can follow differ from the preset. Everything else
# follows them: the model form (controller.nominal_form auto: the zero-order hold, since L/R
# = 0.63 ms is a quarter of the sample time and the Euler form's a0 would be -3.0) and the
# gains (robot.gains derived; `arnnedvsc params --check` prints them): top speed r V / (K_b N)
# = 1.71 m/s, top yaw rate 8.6 rad/s, so friction band 3.78 x the stick band = [0.038 m/s,
# 0.15 rad/s], input scale [3.93 m/s, 1.25 rad/s, 240 V], k_x 3.66 /s, k_y 0.57 /m^2,
# k_theta 0.69 /m.
#   arnnedvsc sim --config config/robots/outdoor_24v.yaml --duration 20 --out out/outdoor_24v
/**:
  ros__parameters:
    sample_time: 0.0025
    seed: 0
    dmr:
      # M [kg]: an aluminium chassis, two motors, a 24 V battery and a computer
      mass: 15.0
      # I [kg m^2]: about M (0.2 m)^2
      inertia: 0.6
      # r [m]: 8-inch pneumatic wheels
      wheel_radius: 0.1
      # L [m]
      wheel_separation: 0.4
      # L_a [H]: 0.5 mH, L/R = 0.63 ms (a 24 V, 100 W brushed motor)
      inductance: [0.0005, 0.0005]
      # R [ohm]: stall current 30 A
      resistance: [0.8, 0.8]
      # K_b [V s/rad]: 340 rad/s (3300 rpm) no-load at 24 V
      back_emf: [0.07, 0.07]
      # K_t [N m/A] = K_b (SI)
      torque_constant: [0.07, 0.07]
      # N: no-load wheel rate 24 / (K_b N) = 17 rad/s, 1.7 m/s
      gear_ratio: [20.0, 20.0]
      # J_m [kg m^2]: reflects as N^2 J / r^2 = 0.8 kg per wheel
      rotor_inertia: [2.0e-5, 2.0e-5]
      # breakaway force [N]: 8 % of the weight, rolling on grass and gravel
      force_coulomb: [12.0, -12.0]
      # Stribeck drop [N]
      force_stribeck: [3.0, -3.0]
      # [N s/m]
      force_viscous: 3.0
      # breakaway torque [N m]: tyres scrubbing in a turn
      torque_coulomb: [3.0, -3.0]
      # [N m]
      torque_stribeck: [0.8, -0.8]
      # [N m s/rad]
      torque_viscous: 0.5
      # [m/s, rad/s]: below 1 % of the top speeds
      stick_band: [0.01, 0.04]
      # [m/s, rad/s]
      stribeck_velocity: [0.05, 0.2]
    plant:
      model: dmr
      initial_pose: [0.0, 0.0, 1.5707963267948966]
      supply_voltage: 24.0
      encoder_counts: 4096
    reference:
      shape: circle
      radius: 1.5
      omega: 0.5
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
