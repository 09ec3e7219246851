# The tests' tune: two scenarios x two seeds of 0.2 s runs, three searched dimensions.
base: dmr_circle.yaml
set:
  sim.duration: 0.2
  reference.ramp_time: 0.1
scenarios:
  nominal: {}
  mismatch: {}
seeds: 2
random:
  reference.radius: {uniform: [2.5, 3.25]}
space:
  dvsc.c1: {low: 0.5, high: 1.9}
  arnn.eta[*]: {low: 0.01, high: 0.5, log: true}
  arnn.ns2: {low: 0.05, high: 1.5}     # above arnn.ns1 = 1 breaks n_s1 > n_s2: pruned
objective:
  weights: {rms_v_true: 1.0, rms_omega_true: 0.125, chattering: 0.01}
  constraints: {saturation_fraction: {max: 1.0}}
prune: {keep_percentile: 75, startup_trials: 3, warmup_scenarios: 1}
seed: 1
