# Example 2 (Fig. 5): the true plant adds 0.25 y2(k-3) u1(k-3) and 0.25 y1(k-2) u2(k-2),
# unknown to the controller, whose nominal model stays Example 1's.
/**:
  ros__parameters:
    sample_time: 1.0
    seed: 0
    plant:
      model: example2
      initial_output: [0.0, 0.0]
    reference:
      shape: narma
    controller:
      type: arnnedvsc
      mode: paper
      voltage_limit: 1000.0
    surface:
      h1: [1.23, 1.23]
      h2: [-0.235, -0.235]
      t1: [1.0, 1.0]
      t2: [-0.825, -0.825]
    dvsc:
      alpha: 0.001
      mu: 0.003
      beta: 0.005
      c1: 0.75
      c2: 0.98
      c3: 400.0
    arnn:
      beta_tilde: 0.005
      kappa: 0.5
      gamma: [0.002, 0.004, 0.01, 0.0008]
      eta: [0.008, 0.008, 0.008, 0.008]
      ns1: 2.0
      ns2: 1.85
    sim:
      duration: 1000.0
