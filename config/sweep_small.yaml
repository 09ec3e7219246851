# A small sweep: all three controllers, four scenarios, three seeds, 4 s runs with a 1 s
# ramp (36 runs; about a minute on 2 cores).
#   arnnedvsc sweep config/sweep_small.yaml --out out/sweep_small
base: dmr_circle.yaml
set:
  sim.duration: 4.0
  reference.ramp_time: 1.0
controllers: [arnnedvsc, dvsc, pi]
scenarios:
  nominal: {}
  mismatch: {scenario.mass_scale: 1.5, scenario.inertia_scale: 1.5, scenario.friction_scale: 2.0,
             scenario.resistance_scale: 1.3}
  disturbance:
    scenario.disturbance_start: {uniform: [1.5, 3.0]}
    scenario.disturbance_length: 0.5
  noise: {}
seeds: 3
random:
  reference.radius: {uniform: [2.5, 3.25]}
