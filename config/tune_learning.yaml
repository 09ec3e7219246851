# The second stage of tuning the robot preset: the network's learning only (its rate, the
# noise level that slows it on encoder noise, its filter, and whether it learns in the stick
# band), the loop's gains staying as config/dmr_robot.yaml has them. Scenarios and objective
# are config/tune_robot.yaml's: the robustness page's twelve (exact rates but in
# encoders_noise) plus two with the preset's 4096-count encoders, x 2 seeds, and the ablation
# term that asks the network to halve the error of the seven model-error scenarios.
#   arnnedvsc tune config/tune_learning.yaml --trials 120 --out out/tune_learning
# (3 min on 2 cores). config/dmr_robot.yaml carries trial 89 of the run that started from the
# preset before this stage (gamma1 5, s 2e-4, learning filter 0.02 s; docs/design-notes.md).
# Its sizes, weights and walls follow the robot as config/tune_robot.yaml's do (on the paper's
# DMR the numbers of the run above), and it tunes the relative learning gains (robot.gains
# derived), so for another robot change `base:` only.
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
  arnn.gamma_relative[0]: {low: 0.3, high: 10.0, log: true}
  # x [r / h, 2 r / (L h)]: 3e-5-3e-3 m/s, rad/s on the paper's DMR
  robot.learning_noise_level_relative[0]: {low: 9.375e-7, high: 9.375e-5, log: true}
  robot.learning_noise_level_relative[1]: {low: 1.171875e-7, high: 1.171875e-5, log: true}
  robot.learning_filter_time_constant: {low: 0.005, high: 0.1, log: true}
  robot.learn_in_stick_band: {choices: [true, false]}
objective:
  # the true [v, w] tracking as wheel ground speeds (w x L/2 = 0.125 m), the path after the
  # ramp (m), smoothness (V/step) and saturation. A broken constraint is a failure and all
  # failures score the same, so they are walls, not targets; du_max is issue 8's own bound
  # here (the learning must not step the command by more than 2 V), chattering a wall above
  # its 0.05 (the start point, the preset before this stage, scored 0.0143 with no failure).
  weights:
    rms_v_true: {per: scale.top_speed, times: 2.1333333}      # 1 per m/s at 2.13 m/s
    rms_omega_true: {of: dmr.wheel_separation, times: 0.5}     # L/2 = 0.125 m
    pos_rms_after_ramp: {per: reference.radius, times: 3.0}    # 1 per m on 3 m
    chattering: {per: plant.supply_voltage, times: 2.4}        # 0.1 per V/step at 24 V
    saturation_fraction: 1.0
  constraints:
    chattering: {max: {of: plant.supply_voltage, times: 0.0033333333}}  # 0.08 V/step
    du_max: {max: {of: plant.supply_voltage, times: 0.0833333333}}      # 2 V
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
