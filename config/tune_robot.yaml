# The first tune of the robot preset (config/dmr_robot.yaml): 16 of its gains, scored over
# the robustness page's twelve scenarios of issue 8 (config/sweep_full.yaml, same names and
# sizes) x 2 seeds of 15 s circles: 24 runs a trial.
#   arnnedvsc tune config/tune_robot.yaml --trials 300 --out out/tune_robot
# Trial 0 is the preset itself, so best.yaml never scores worse than it (docs/tuning.md).
base: dmr_robot.yaml
set:
  sim.duration: 15.0
scenarios:
  nominal: {}
  encoders_noise: {plant.scenario: noise, plant.encoder_counts: 4096}
  mass_0.7: &mass {plant.scenario: mismatch, scenario.mass_scale: 0.7,
                   scenario.inertia_scale: 0.7, scenario.friction_scale: 1.0,
                   scenario.resistance_scale: 1.0}
  mass_1.5: {<<: *mass, scenario.mass_scale: 1.5, scenario.inertia_scale: 1.5}
  friction_0.5: {<<: *mass, scenario.mass_scale: 1.0, scenario.inertia_scale: 1.0,
                 scenario.friction_scale: 0.5}
  friction_1.5: {<<: *mass, scenario.mass_scale: 1.0, scenario.inertia_scale: 1.0,
                 scenario.friction_scale: 1.5}
  resistance_1.2: {<<: *mass, scenario.mass_scale: 1.0, scenario.inertia_scale: 1.0,
                   scenario.resistance_scale: 1.2}
  floor_change:
    scenario.floor_friction_scale: 1.5
    scenario.floor_time: {uniform: [5.0, 10.0]}
  payload:
    scenario.payload_mass: 10.0
    scenario.payload_time: {uniform: [0.5, 12.0]}
  disturbance:
    scenario.disturbance_start: {uniform: [5.0, 9.0]}
  slip: {}
  timing: {scenario.extra_delay: 1, scenario.command_loss: 0.05}
seeds: 2
random:
  reference.radius: {uniform: [2.5, 3.25]}
  reference.omega: {uniform: [0.42, 0.50]}
space:
  robot.filter_time_constant: {low: 0.01, high: 0.5, log: true}
  robot.input_hold: {low: 0.0, high: 1.0}
  robot.surface_decay: {low: 0.0, high: 1.0}
  robot.friction_band[*]: {low: 0.02, high: 1.0, log: true}
  robot.estimator_time_constant: {low: 0.001, high: 0.1, log: true}
  robot.learning_filter_time_constant: {low: 0.03, high: 3.0, log: true}
  robot.input_scale[0]: {low: 0.3, high: 10.0, log: true}
  robot.input_scale[1]: {low: 0.1, high: 5.0, log: true}
  arnn.gamma[0]: {low: 0.01, high: 10.0, log: true}
  arnn.gamma[1]: {low: 0.0001, high: 0.1, log: true}
  arnn.gamma[2]: {low: 0.0001, high: 0.1, log: true}
  arnn.eta[0]: {low: 0.00001, high: 0.01, log: true}
  arnn.neurons: {low: 2, high: 12}
  robot.learning_noise_level[*]: {low: 0.00001, high: 0.01, log: true}
  pose_loop.k_x: {low: 0.1, high: 10.0, log: true}
  pose_loop.k_y: {low: 0.1, high: 50.0, log: true}
  pose_loop.k_theta: {low: 0.1, high: 10.0, log: true}
objective:
  # the true [v, w] tracking as wheel ground speeds (w x L/2 = 0.125 m), the path after the
  # ramp (m), smoothness (V/step) and saturation. The constraints are walls well outside
  # issue 8's targets (du_max <= 2 V, <= 1 % saturated), not the targets: a broken one is a
  # failure, all failures score the same, and a landscape of walls teaches the sampler
  # nothing. The preset itself: v 0.003 m/s, w 0.046 rad/s, path 0.001-0.005 m, chattering
  # 0.02-0.05 V/step, du_max 0.2-1.8 V (nominal, noise, timing, friction x 1.5).
  weights:
    rms_v_true: 1.0
    rms_omega_true: 0.125
    pos_rms_after_ramp: 1.0
    chattering: 0.1
    saturation_fraction: 1.0
  constraints:
    du_max: {max: 5.0}
    saturation_fraction: {max: 0.2}
  failure_score: 10.0
  # issue 8: the network, not the feedback, must carry the model error. Each model-error run
  # is run again with learning off (the page's robot_no_learning); a run whose twin scores
  # less than twice as badly pays 0.005 per unit of the shortfall (the preset scores ~0.01).
  ablation:
    set: {arnn.gamma: [1.0e-12, 1.0e-12, 1.0e-12, 0.0005]}
    scenarios: [mass_0.7, mass_1.5, friction_0.5, friction_1.5, resistance_1.2, floor_change,
                payload]
    min_ratio: 2.0
    weight: 0.005
prune: {keep_percentile: 75, startup_trials: 20, warmup_scenarios: 2}
seed: 0
