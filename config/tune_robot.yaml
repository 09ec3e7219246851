# The tune of the robot preset (config/dmr_robot.yaml): 19 of its gains, scored over the
# robustness page's twelve scenarios of issue 8 (config/sweep_full.yaml: same names, sizes and
# sensing, exact rates but in encoders_noise) plus two with the preset's own 4096-count
# encoders (the sensing a robot has), x 2 seeds of 15 s circles: 28 runs a trial, and 14
# learning-off twins (objective.ablation).
#   arnnedvsc tune config/tune_robot.yaml --trials 300 --out out/tune_robot
# Trial 0 is the preset itself, so best.yaml never scores worse than it (docs/tuning.md).
# Sizes follow the robot ({of|per: NAME, times: x}, docs/tuning.md): the circle is drawn
# around the base preset's own, the payload, pushes and traction are per kg (kg m^2) of the
# robot, omega's weight is its half track, the voltage walls a share of its supply. On the
# paper's DMR (20 kg, 24 V, L = 0.25 m, a 3 m circle at 0.496 rad/s) they are the sizes of
# issue 8; for another robot change `base:` only. The gains are tuned through their relative
# parameters (robot.gains derived: per stick band, top speed, supply and track; the rms_v
# weight per top speed), so the ranges below are dimensionless and hold on any gallery robot.
base: dmr_robot.yaml
set:
  sim.duration: 15.0
scenarios:
  nominal: &exact {plant.encoder_counts: 0}
  encoders_noise: {plant.scenario: noise, plant.encoder_counts: 4096}
  mass_0.7: &mass {plant.scenario: mismatch, scenario.mass_scale: 0.7,
                   scenario.inertia_scale: 0.7, scenario.friction_scale: 1.0,
                   scenario.resistance_scale: 1.0, plant.encoder_counts: 0}
  mass_1.5: {<<: *mass, scenario.mass_scale: 1.5, scenario.inertia_scale: 1.5}
  friction_0.5: {<<: *mass, scenario.mass_scale: 1.0, scenario.inertia_scale: 1.0,
                 scenario.friction_scale: 0.5}
  friction_1.5: &friction {<<: *mass, scenario.mass_scale: 1.0, scenario.inertia_scale: 1.0,
                           scenario.friction_scale: 1.5}
  resistance_1.2: {<<: *mass, scenario.mass_scale: 1.0, scenario.inertia_scale: 1.0,
                   scenario.resistance_scale: 1.2}
  floor_change:
    <<: *exact
    scenario.floor_friction_scale: 1.5
    scenario.floor_time: {uniform: [5.0, 10.0]}
  payload:
    <<: *exact
    scenario.payload_mass: {of: dmr.mass, times: 0.5}          # 10 kg on 20 kg
    scenario.payload_time: {uniform: [0.5, 12.0]}
  disturbance:
    <<: *exact
    scenario.disturbance_start: {uniform: [5.0, 9.0]}
    scenario.disturbance_force: {of: dmr.mass, times: 0.75}    # 15 N: 0.75 m/s^2
    scenario.disturbance_torque: {of: dmr.inertia, times: 6.0} # 3 N m: 6 rad/s^2
  slip: {<<: *exact, scenario.traction_force: {of: dmr.mass, times: 1.5}}  # 30 N
  timing: {<<: *exact, scenario.extra_delay: 1, scenario.command_loss: 0.05}
  nominal_encoders: {plant.scenario: nominal, plant.encoder_counts: 4096}
  friction_1.5_encoders: {<<: *friction, plant.encoder_counts: 4096}
seeds: 2
random:
  reference.radius: {uniform: [0.833333, 1.083333], of: reference.radius}  # 2.5-3.25 m
  reference.omega: {uniform: [0.846774, 1.008065], of: reference.omega}    # 0.42-0.50
space:
  # the robot-specific gains through their relative parameters (robot.gains derived,
  # docs/design-notes.md): dimensionless, so the ranges hold on any robot. On the paper's DMR
  # they are the first round's absolute ranges (e.g. friction band 0.02-1 m/s = 0.08-4 x
  # the stick band, k_y 0.1-50 1/m^2 = 0.00625-3.125 / L^2)
  robot.filter_time_constant: {low: 0.01, high: 0.5, log: true}
  robot.input_hold: {low: 0.0, high: 1.0}
  robot.surface_decay: {low: 0.0, high: 1.0}
  robot.friction_band_per_stick_band[*]: {low: 0.08, high: 4.0, log: true}
  robot.estimator_time_constant: {low: 0.001, high: 0.1, log: true}
  # holds the preset's 0.0133
  robot.learning_filter_time_constant: {low: 0.005, high: 3.0, log: true}
  robot.input_scale_relative[0]: {low: 0.140625, high: 4.6875, log: true}     # x v_max
  robot.input_scale_relative[1]: {low: 0.005859375, high: 0.29296875, log: true}  # x w_max
  arnn.gamma_relative[0]: {low: 0.01, high: 10.0, log: true}
  arnn.gamma_relative[1]: {low: 0.00045511, high: 0.45511, log: true}  # / v_max^2
  arnn.gamma_relative[2]: {low: 0.00045511, high: 0.45511, log: true}
  arnn.eta[0]: {low: 0.00001, high: 0.01, log: true}
  arnn.neurons: {low: 2, high: 12}
  robot.learning_noise_level_relative[0]: {low: 3.125e-7, high: 3.125e-4, log: true}  # x r/h
  robot.learning_noise_level_relative[1]: {low: 3.90625e-8, high: 3.90625e-5, log: true}
  robot.learn_in_stick_band: {choices: [true, false]}
  pose_loop.k_x_relative: {low: 0.01171875, high: 1.171875, log: true}  # x v_max / L
  pose_loop.k_y_relative: {low: 0.00625, high: 3.125, log: true}        # / L^2
  pose_loop.k_theta_relative: {low: 0.025, high: 2.5, log: true}        # / L
objective:
  # the true [v, w] tracking as wheel ground speeds (w x L/2 = 0.125 m), the path after the
  # ramp (m), smoothness (V/step) and saturation. A broken constraint is a failure and all
  # failures score the same, so they are walls, not targets: chattering at issue 8's 0.05
  # V/step, du_max and saturation well outside theirs (2 V, 1 %).
  weights:
    rms_v_true: {per: scale.top_speed, times: 2.1333333}      # 1 per m/s at 2.13 m/s
    rms_omega_true: {of: dmr.wheel_separation, times: 0.5}     # L/2 = 0.125 m
    pos_rms_after_ramp: {per: reference.radius, times: 3.0}    # 1 per m on 3 m
    chattering: {per: plant.supply_voltage, times: 2.4}        # 0.1 per V/step at 24 V
    saturation_fraction: 1.0
  constraints:
    chattering: {max: {of: plant.supply_voltage, times: 0.0020833333}}  # 0.05 V/step
    du_max: {max: {of: plant.supply_voltage, times: 0.2083333333}}      # 5 V
    saturation_fraction: {max: 0.2}
  failure_score: 10.0
  # issue 8: the network, not the feedback, must carry the model error. Each model-error run
  # is run again with learning off (the page's robot_no_learning); a run whose twin scores
  # less than twice as badly pays 0.01 per unit of the shortfall (the preset scores ~0.01).
  ablation:
    set: {arnn.gamma: [1.0e-12, 1.0e-12, 1.0e-12, 0.0005]}
    scenarios: [mass_0.7, mass_1.5, friction_0.5, friction_1.5, resistance_1.2, floor_change,
                payload]
    min_ratio: 2.0
    weight: 0.01
prune: {keep_percentile: 75, startup_trials: 20, warmup_scenarios: 2}
seed: 0
