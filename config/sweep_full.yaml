# The robustness report's sweep (docs/robustness.md, `arnnedvsc robustness`): four controllers
# and five ablations of the robot preset on twelve DMR scenarios x 20 seeds, 15 s runs of the
# 6 m circle (3 s ramp). Per seed (the same draw for every controller and scenario: paired
# comparisons) the circle varies, radius 2.5-3.25 m and rate 0.42-0.50 rad/s, and so do the
# event times; the seed also sets the RNN's initial weights and the noise stream. A scenario
# changes the true robot only (the controllers keep the nominal model); its sizes are those
# of issue 8 (docs/parameters.md has every scenario.* parameter).
#   arnnedvsc sweep config/sweep_full.yaml --out out/sweep_full
base: dmr_circle.yaml
set:
  sim.duration: 15.0
controllers:
  robot: {preset: dmr_robot.yaml}           # the robot-ready ARNNEDVSC (the package default)
  paper: {controller.type: arnnedvsc}       # the paper's Fig. 8 gains
  dvsc: {}
  pi: {}
  robot_no_learning:                        # ablation: learning off, the rest as robot
    preset: dmr_robot.yaml
    arnn.gamma: [1.0e-12, 1.0e-12, 1.0e-12, 0.0005]
  robot_no_network:                         # ablation: the whole network off (DVSC inside)
    preset: dmr_robot.yaml
    controller.type: dvsc
  robot_slow_feedback:                      # ablation: a slower internal-model feedback,
    preset: dmr_robot.yaml                  # so that the network must carry more
    robot.filter_time_constant: 0.05
  robot_slow_feedback_no_learning:          # ... and that with learning off
    preset: dmr_robot.yaml
    robot.filter_time_constant: 0.05
    arnn.gamma: [1.0e-12, 1.0e-12, 1.0e-12, 0.0005]
  robot_open_model:                         # ablation: the model runs open loop (no
    preset: dmr_robot.yaml                  # model correction)
    robot.model_correction_time_constant: 0.0
scenarios:
  nominal: {}
  encoders_noise: {plant.scenario: noise, plant.encoder_counts: 4096}
  mass_0.7: {plant.scenario: mismatch, scenario.mass_scale: 0.7, scenario.inertia_scale: 0.7,
             scenario.friction_scale: 1.0, scenario.resistance_scale: 1.0}
  mass_1.5: {plant.scenario: mismatch, scenario.mass_scale: 1.5, scenario.inertia_scale: 1.5,
             scenario.friction_scale: 1.0, scenario.resistance_scale: 1.0}
  friction_0.5: {plant.scenario: mismatch, scenario.mass_scale: 1.0, scenario.inertia_scale: 1.0,
                 scenario.friction_scale: 0.5, scenario.resistance_scale: 1.0}
  friction_1.5: {plant.scenario: mismatch, scenario.mass_scale: 1.0, scenario.inertia_scale: 1.0,
                 scenario.friction_scale: 1.5, scenario.resistance_scale: 1.0}
  resistance_1.2: {plant.scenario: mismatch, scenario.mass_scale: 1.0, scenario.inertia_scale: 1.0,
                   scenario.friction_scale: 1.0, scenario.resistance_scale: 1.2}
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
seeds: 20
random:
  reference.radius: {uniform: [2.5, 3.25]}
  reference.omega: {uniform: [0.42, 0.50]}
