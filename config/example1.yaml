# Example 1 (Fig. 2): the NARMA plant (28)-(31), ARNNEDVSC in the paper's mode, zero initial
# conditions. The paper gives no reference or horizon: 1000 steps of the reference stated in
# arnnedvsc_ros/core/references/reference.py (NarmaReference). One step is one sample (sample_time 1).
/**:
  ros__parameters:
    sample_time: 1.0
    seed: 0
    plant:
      model: example1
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
