# The robustness page's gallery study (docs/robustness.md, `arnnedvsc robustness`): each robot
# of config/robots/ (its own complete preset as `base`; the command puts each gallery robot in
# turn in place of the one named here) x the scenarios below x three controllers, 20 seeds,
# 15 s runs. Every run has the robot preset's own sensing, the 4096-count encoders of the
# base. Sizes follow the robot: mass, friction and motor errors are scales of its constants,
# a payload is half its mass, a disturbance pulse a share of its weight, the circle a
# multiple of its own reference.
#   arnnedvsc robustness --out docs/robustness
base: robots/paper_dmr.yaml
set:
  sim.duration: 15.0
controllers:
  robot: {controller.type: arnnedvsc}      # the robot's own preset
  pi:                                       # one PI per wheel behind the same pose loop and
    controller.type: pi                     # velocity estimator, its gains 0.75 x the
    pose_loop.k_x_relative: 0.64046865234375   # preset's: at 1 x the PI saturates on the paper
    pose_loop.k_y_relative: 0.06817734375      # DMR (11.6 % of steps, 0.39 m off the path;
    pose_loop.k_theta_relative: 0.208434375    # 0.75 x: 0 %, 15 mm; design-notes)
  robot_no_learning:                        # the preset with learning off
    controller.type: arnnedvsc
    arnn.gamma: [1.0e-12, 1.0e-12, 1.0e-12, 0.0005]
scenarios:
  nominal: {}
  mass_0.7: {plant.scenario: mismatch, scenario.mass_scale: 0.7, scenario.inertia_scale: 0.7}
  mass_1.5: {plant.scenario: mismatch, scenario.mass_scale: 1.5, scenario.inertia_scale: 1.5}
  friction_0.5: {plant.scenario: mismatch, scenario.friction_scale: 0.5}
  friction_1.5: {plant.scenario: mismatch, scenario.friction_scale: 1.5}
  resistance_1.2: {plant.scenario: mismatch, scenario.resistance_scale: 1.2}
  inductance_1.3: {plant.scenario: mismatch, scenario.inductance_scale: 1.3}
  back_emf_0.9: {plant.scenario: mismatch, scenario.back_emf_scale: 0.9}
  torque_constant_0.9: {plant.scenario: mismatch, scenario.torque_constant_scale: 0.9}
  wheel_radius_1.02: {plant.scenario: mismatch, scenario.wheel_radius_scale: 1.02}
  wheel_separation_1.05: {plant.scenario: mismatch, scenario.wheel_separation_scale: 1.05}
  combined: {plant.scenario: mismatch, scenario.mass_scale: 1.5, scenario.inertia_scale: 1.5,
             scenario.friction_scale: 2.0, scenario.resistance_scale: 1.3,
             scenario.torque_constant_scale: 0.9, scenario.back_emf_scale: 0.9,
             scenario.wheel_radius_scale: 1.02}
  floor_change:
    scenario.floor_friction_scale: 1.5
    scenario.floor_time: {uniform: [5.0, 10.0]}
  payload:
    scenario.payload_mass: {of: dmr.mass, times: 0.5}
    scenario.payload_time: {uniform: [0.5, 12.0]}
  disturbance:
    scenario.disturbance_force: {of: dmr.mass, times: 0.75}
    scenario.disturbance_torque: {of: dmr.inertia, times: 6.0}
    scenario.disturbance_start: {uniform: [5.0, 9.0]}
  timing: {scenario.extra_delay: 1, scenario.command_loss: 0.05}
seeds: 20
random:
  reference.radius: {uniform: [0.85, 1.1], of: reference.radius}
  reference.omega: {uniform: [0.85, 1.0], of: reference.omega}
