# The robustness report's sweep (docs/robustness.md, `arnnedvsc robustness`): the three
# controllers on six DMR scenarios x 20 seeds, 15 s runs of the 6 m circle (3 s ramp).
# Per seed (the same draw for every controller and scenario: paired comparisons) the circle
# varies, radius 2.5-3.25 m and rate 0.42-0.50 rad/s (v <= 1.63 m/s, inside 24 V even with
# the mismatch), and so do the event times; the seed also sets the RNN's initial weights and
# the noise stream. Scenario sizes are the parameter defaults (docs/parameters.md).
#   arnnedvsc sweep config/sweep_full.yaml --out out/sweep_full
base: dmr_circle.yaml
set:
  sim.duration: 15.0
controllers: [arnnedvsc, dvsc, pi]
scenarios:
  nominal: {}
  mismatch: {}
  floor_change:
    scenario.floor_time: {uniform: [5.0, 10.0]}
  noise: {}
  disturbance:
    scenario.disturbance_start: {uniform: [5.0, 9.0]}
  slip: {}
seeds: 20
random:
  reference.radius: {uniform: [2.5, 3.25]}
  reference.omega: {uniform: [0.42, 0.50]}
