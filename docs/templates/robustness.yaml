# The robustness page's descriptions (docs/robustness.md, `arnnedvsc robustness`): what each
# scenario and controller of its studies is. Fixed text; the page's numbers are computed.
scenarios:
  nominal: >-
    the true robot is the nominal model's robot (Table I values), exact rates.
  encoders_noise: >-
    4096-count wheel encoders (angles quantised to 2 pi / 4096, the rate the driver derives
    from one period's count difference: v in steps of 0.049 m/s, w of 0.2 rad/s) plus Gaussian
    noise of 0.005 m/s and 0.005 rad/s.
  mass_0.7: >-
    mass and yaw inertia x0.7 from the start.
  mass_1.5: >-
    mass and yaw inertia x1.5 from the start.
  friction_0.5: >-
    every friction constant (Coulomb, Stribeck drop, viscous; force and torque) x0.5 from the
    start.
  friction_1.5: >-
    every friction constant x1.5 from the start.
  resistance_1.2: >-
    armature resistance x1.2 from the start.
  floor_change: >-
    nominal, then every friction constant x1.5 from a time drawn in 5-10 s.
  payload: >-
    +10 kg at the body's centre from a time drawn in 0.5-12 s (it matters only while the robot
    accelerates: on the steady circle it needs no extra force).
  disturbance: >-
    an external force of 15 N and torque of 3 N m on the body for 1 s, from a time drawn in
    5-9 s.
  slip: >-
    each wheel transmits at most 30 N to the ground; a wheel pushed harder spins and the
    measured [v, w] is the wheel odometry, not the body's motion.
  timing: >-
    every command acts one sample later than the controller's timing model says, and 5 % of
    them are lost (the driver holds the last one it received).
controllers:
  robot: >-
    the robot-ready ARNNEDVSC, `config/dmr_robot.yaml` (its controller parameters:
    internal-model feedback, input hold, surface decay, friction band, innovation learning,
    velocity estimator, pose loop; docs/design-notes.md).
  paper: >-
    ARNNEDVSC with the paper's Fig. 8 gains (`config/dmr_circle.yaml`), causal mode, exact
    nominal model.
  dvsc: >-
    DVSC with the paper's Fig. 7 gains.
  pi: >-
    one PI per wheel with back-EMF feed-forward and anti-windup (`core/loops/baseline.py`), tuned on
    the nominal linear model.
  robot_no_learning: >-
    ablation: `robot` with gamma1..3 = 1e-12 (learning off; the network's initial output is 0,
    so it contributes nothing).
  robot_no_network: >-
    ablation: `robot` with DVSC as the inner law (the whole network off).
  known_model: >-
    `robot_no_learning` whose nominal model holds the true robot's constants (the
    constant-mismatch scenarios only; sweep/known_model.py): the scenario's model error is
    gone, so it shows how much of the learning-off error those constants make.
  robot_slow_feedback: >-
    ablation: `robot` with the internal-model filter slowed to 0.05 s
    (robot.filter_time_constant), so the feedback carries less and the network more.
  robot_slow_feedback_no_learning: >-
    ablation: `robot_slow_feedback` with learning off.
  robot_open_model: >-
    ablation: `robot` with its model run open loop (robot.model_correction_time_constant = 0,
    as before that parameter).
  tuned: >-
    `robot` with the gains `arnnedvsc tune config/tune_robot.yaml` found (its best.yaml, given
    with --tuned).
# the gallery's study (config/sweep_gallery.yaml): every run with the robot's 4096-count
# encoders; sizes relative to each robot
gallery_robots:
  paper_dmr: the paper's DMR (Table I)
  turtlebot3_burger: a TurtleBot3-Burger-class robot (XL430-class geared motors)
  warehouse_60kg: a warehouse robot with 1 mH motors
  outdoor_24v: an outdoor robot on 24 V
gallery_controllers:
  robot: >-
    the robot's own preset (`config/robots/<robot>.yaml`: the robot preset's loop on that
    robot's constants).
  pi: >-
    one PI per wheel (`core/loops/baseline.py`) behind the same pose loop and velocity estimator:
    the inner laws compared, not "with and without a pose loop".
  robot_no_learning: >-
    the robot's preset with learning off (gamma1..3 = 1e-12).
  known_model: >-
    `robot_no_learning` whose nominal model holds the true robot's constants
    (constant-mismatch scenarios only): what exact knowledge of the constants gives.
gallery_scenarios:
  nominal: >-
    the true robot is the preset's robot.
  mass_0.7: >-
    mass and yaw inertia x0.7.
  mass_1.5: >-
    mass and yaw inertia x1.5.
  friction_0.5: >-
    every friction constant x0.5.
  friction_1.5: >-
    every friction constant x1.5.
  resistance_1.2: >-
    armature resistance x1.2 (copper 50 K warmer).
  inductance_1.3: >-
    armature inductance x1.3.
  back_emf_0.9: >-
    back-EMF constant x0.9 (a datasheet's 10 %).
  torque_constant_0.9: >-
    torque constant x0.9.
  wheel_radius_1.02: >-
    wheel radius x1.02 (an inflated or worn tyre): the odometry the pose loop runs on is 2 %
    off too.
  wheel_separation_1.05: >-
    the wheels' contact points 5 % further apart: the odometry's heading is 5 % off.
  combined: >-
    mass and inertia x1.5, friction x2, resistance x1.3, torque and back-EMF constants x0.9,
    wheel radius x1.02, together.
  floor_change: >-
    every friction constant x1.5 from a time drawn in 5-10 s.
  payload: >-
    half the robot's mass added at its centre from a time drawn in 0.5-12 s.
  disturbance: >-
    a force of 0.75 N per kg of the robot and a torque of 6 N m per kg m^2 of its yaw inertia
    on the body for 1 s, from a time drawn in 5-9 s.
  timing: >-
    every command acts one sample late, and 5 % are lost.
