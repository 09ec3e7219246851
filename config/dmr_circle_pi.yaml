# The PI baseline (core/loops/baseline.py) on the DMR tracking the 6 m circle at 0.496 rad/s:
# wheel-velocity PI loops behind a [v, w] mapping, no pose loop, the measured rates fed back
# (config/dmr_robot.yaml with --controller pi gives the PI the robot preset's pose loop and
# velocity estimator). One file for every node (and for `arnnedvsc sim`): each takes the
# names it declares; the surface/dvsc/arnn values are the paper's, for --controller arnnedvsc.
/**:
  ros__parameters:
    sample_time: 0.0025
    seed: 0
    plant:
      model: dmr
      initial_pose: [0.0, 0.0, 1.5707963267948966]
      supply_voltage: 24.0
    reference:
      shape: circle
      radius: 3.0
      omega: 0.496
      ramp_time: 3.0          # the paper steps (0.0); a real robot ramps up from rest
    controller:
      type: pi
      mode: causal
      nominal_form: exact
      voltage_limit: 24.0
    surface:
      h1: [0.2, 0.2]
      h2: [-0.01, -0.01]
      t1: [1.0, 1.0]
      t2: [-0.9, -0.9]
    dvsc:
      alpha: 0.001
      mu: 0.003
      beta: 0.005
      c1: 1.1
      c2: 0.98
      c3: 400.0
    arnn:
      beta_tilde: 0.005
      kappa: 0.5
      gamma: [0.001, 0.002, 0.004, 0.0005]
      eta: [0.15, 0.15, 0.15, 0.15]
      ns1: 1.0
      ns2: 0.9
    pi:                       # wheel PI gains (V per rad/s, V per rad, 1/s); see baseline.py
      kp: 0.1
      ki: 3.0
      kaw: 30.0
      anti_windup: back_calculation
      feedforward: back_emf
    sim:
      duration: 15.0
