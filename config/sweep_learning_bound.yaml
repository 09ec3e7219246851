# Issue 17's bound on learning with the encoders (docs/design-notes.md "Learning with the
# encoders"): each gallery robot x the 13 constant model-error scenarios of sweep_gallery.yaml
# x the controllers below, 5 seeds, 15 s, the robot's own 4096-count encoders. `oracle` learns
# from the simulated robot's true rates while its control stays on the encoders: the most any
# velocity estimate could give the learning. The known-model twins of robot_no_learning are
# added by the study (arnnedvsc_ros/sweep/learning_bound.py).
#   python -m arnnedvsc_ros.sweep.learning_bound --out /tmp/learning_bound --workers 2
base: robots/paper_dmr.yaml
set:
  sim.duration: 15.0
controllers:
  robot: {controller.type: arnnedvsc}              # the preset: lowpass, learning on the counts
  robot_no_learning:
    controller.type: arnnedvsc
    arnn.gamma: [1.0e-12, 1.0e-12, 1.0e-12, 0.0005]
  oracle: {controller.type: arnnedvsc, robot.learning_source: truth}
  observer_learning:                               # control on the low-pass, learning on the observer
    controller.type: arnnedvsc
    robot.learning_source: observer
  observer_learning_slow:                          # the same, the observer's poles at 0.04 s
    controller.type: arnnedvsc
    robot.learning_source: observer
    robot.observer_time_constant: 0.04
  observer:                                        # control and learning on the observer
    controller.type: arnnedvsc
    robot.velocity_estimator: observer
    robot.learning_source: observer
  observer_no_learning:
    controller.type: arnnedvsc
    robot.velocity_estimator: observer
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
seeds: 5
random:
  reference.radius: {uniform: [0.85, 1.1], of: reference.radius}
  reference.omega: {uniform: [0.85, 1.0], of: reference.omega}
