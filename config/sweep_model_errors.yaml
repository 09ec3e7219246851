# Model errors with the robot preset's own sensing: every dmr.* constant a datasheet or a
# measurement gets wrong, one at a time and combined, each with the preset's 4096-count
# encoders (the controllers keep the nominal model; the scenario changes the true robot).
# Sizes are those of a careful owner's errors: mass and inertia as loaded or not, friction
# on another floor, resistance warm or cold (+20 % at +50 K for copper), the motor constants
# within a datasheet's 10 %, the wheel radius worn or inflated by 2 %, the contact points'
# separation by 5 %.
#   arnnedvsc sweep config/sweep_model_errors.yaml --out out/sweep_model_errors
base: dmr_robot.yaml
set:
  sim.duration: 15.0
  plant.encoder_counts: 4096
controllers:
  robot: {preset: dmr_robot.yaml}
  robot_no_learning: {preset: dmr_robot.yaml, arnn.gamma: [1.0e-12, 1.0e-12, 1.0e-12, 0.0005]}
  pi: {controller.type: pi}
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
seeds: 20
random:
  reference.radius: {uniform: [2.5, 3.25]}
  reference.omega: {uniform: [0.42, 0.50]}
