# The robot-ready ARNNEDVSC on the DMR (the package's default): the paper's law closed around
# its model (internal-model feedback), a network that learns the model error, a velocity
# estimator for 4096-count encoders and an outer pose loop. Every departure from the paper is
# a parameter that is off in config/dmr_circle.yaml; docs/design-notes.md says why, with the
# measurements. The loop's gains are those `arnnedvsc tune` found in its first round (300
# trials); the learning's (arnn.gamma[0], robot.learning_noise_level, the learning filter and
# learning in the stick band) are trial 89 of `arnnedvsc tune config/tune_learning.yaml
# --trials 120` (design-notes: why 89 and not the best, 96); the network's input U is divided
# by 240 V, not 24 (design-notes: a sample-rate oscillation). The model correction (0.125 s /
# 0.1 s) is the fourth round's (design-notes: the model follows the robot; slip).
# docs/robustness.md compares them over 20 seeds. The robot-specific gains are written
# relative to the robot (robot.gains derived: per stick band, per top speed r V / (K_b N), per
# supply, per wheel track; docs/design-notes.md), and on this robot give the tuned numbers
# exactly, so a robot of its own needs only its dmr.*, supply and reference (config/robots/);
# `arnnedvsc params --check` prints the gains on its constants and what else to measure.
# Overload (docs/ros.md): after a stall the law restarts from the measured state and the path
# waits for a braked robot (controller.hold_recovery), and the pose loop never asks a wheel
# for more than 85 % of its no-load speed (pose_loop.speed_limit).
/**:
  ros__parameters:
    sample_time: 0.0025
    seed: 0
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
