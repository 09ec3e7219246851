# A first tune of the DMR controller's gains for a robot: 15 searched dimensions of the
# surface, DVSC and network, scored over 11 scenarios x 2 seeds of 15 s circles (22 runs a
# trial), the scenarios of the robustness page plus the model errors of issue 8.
#   arnnedvsc tune config/tune_robot.yaml --trials 300 --out out/tune_robot
# The base becomes dmr_robot.yaml (and the space that preset's new gains, the objective its
# pos_rms_after_ramp / du_max) once it exists; today it is the paper's preset.
base: dmr_circle.yaml
set:
  sim.duration: 15.0
  reference.ramp_time: 3.0
scenarios:
  nominal: {}
  noise: {}                         # encoder-level noise on [v, w]
  mass_light:
    plant.scenario: mismatch
    scenario.mass_scale: 0.7
    scenario.inertia_scale: 0.7
    scenario.friction_scale: 1.0
    scenario.resistance_scale: 1.0
  mass_heavy:
    plant.scenario: mismatch
    scenario.mass_scale: 1.5
    scenario.inertia_scale: 1.5
    scenario.friction_scale: 1.0
    scenario.resistance_scale: 1.0
  friction_low:
    plant.scenario: mismatch
    scenario.mass_scale: 1.0
    scenario.inertia_scale: 1.0
    scenario.friction_scale: 0.5
    scenario.resistance_scale: 1.0
  friction_high:
    plant.scenario: mismatch
    scenario.mass_scale: 1.0
    scenario.inertia_scale: 1.0
    scenario.friction_scale: 1.5
    scenario.resistance_scale: 1.0
  resistance:
    plant.scenario: mismatch
    scenario.mass_scale: 1.0
    scenario.inertia_scale: 1.0
    scenario.friction_scale: 1.0
    scenario.resistance_scale: 1.2
  floor_change:
    scenario.floor_time: {uniform: [5.0, 10.0]}
    scenario.floor_friction_scale: 1.5
  disturbance:
    scenario.disturbance_start: {uniform: [5.0, 9.0]}
  slip: {}
  delay:                            # the command acts one sample late, as in real time
    plant.scenario: nominal
    timing.compute_delay: 1
seeds: 2
random:
  reference.radius: {uniform: [2.5, 3.25]}
  reference.omega: {uniform: [0.42, 0.50]}
space:
  surface.h1[*]: {low: 0.0, high: 0.9}
  surface.h2[*]: {low: -0.2, high: 0.0}
  surface.t2[*]: {low: -0.99, high: -0.3}
  dvsc.mu: {low: 0.0001, high: 0.2, log: true}
  dvsc.c1: {low: 0.1, high: 1.9}
  dvsc.c2: {low: 0.5, high: 0.999}
  dvsc.c3: {low: 1.0, high: 2000.0, log: true}
  arnn.beta_tilde: {low: 0.0001, high: 0.05, log: true}
  arnn.gamma[0]: {low: 0.00001, high: 0.05, log: true}
  arnn.gamma[1]: {low: 0.00001, high: 0.05, log: true}
  arnn.gamma[2]: {low: 0.00001, high: 0.05, log: true}
  arnn.gamma[3]: {low: 0.00001, high: 0.05, log: true}
  arnn.eta[*]: {low: 0.001, high: 0.5, log: true}
  arnn.ns1: {low: 0.1, high: 10.0, log: true}
  arnn.ns2: {low: 0.02, high: 5.0, log: true}    # >= ns1 breaks a rule: pruned at once
objective:
  # wheel ground-speed tracking on the true motion (omega x L/2 = 0.125 m), the path, then
  # smoothness and saturation. The constraint is a wall, not a target: a broken one is a
  # failure, and failures all score the same, so a tight wall gives the sampler nothing to
  # learn from (the paper gains saturate 60-97 % of the time in some of these scenarios).
  weights:
    rms_v_true: 1.0
    rms_omega_true: 0.125
    rms_pos: 0.1
    chattering: 0.1
    saturation_fraction: 1.0
  constraints:
    saturation_fraction: {max: 0.5}
  failure_score: 10.0
prune: {keep_percentile: 75, startup_trials: 20, warmup_scenarios: 2}
seed: 0
