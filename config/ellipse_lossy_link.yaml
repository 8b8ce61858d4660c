# The turning ellipse of config/ellipse.yaml over a radio link that delays each message by
# 20 ms and loses 10 % of them, both ways: what the loop does before it goes to sea. (At
# 30 ms each way the 60 ms loop is six periods at 100 Hz, beyond the five the controller's
# predictor bridges with these, the paper's, gains: it does not track. `vessel_control tune
# --vessel paper --rate 100 --delay 0.06` gives gains with a disturbance observer that do;
# docs/tuning.md.)
#
#   vessel_control run config/ellipse_lossy_link.yaml --out results/lossy
#   vessel_control run config/ellipse_lossy_link.yaml --mode realtime --out results/lossy-rt
#
# The plant simulator impairs its own odometry and the commands it takes (link.*); the
# controller is told the loop delay it has to bridge (gains.loop_delay, its predictor).
# Everything else is Experiment 1 of Aguilar-Ibanez et al. (Mathematics 2024):
#
#   vessel_control run config/ellipse.yaml --duration 40 --out results/ellipse
#   ros2 run vessel_control plant_simulator --ros-args --params-file config/ellipse.yaml
#   (and the same for trajectory_generator and adaptive_controller)
#
# Lockstep: the plant publishes /clock and steps once per command, so the generator and
# the controller use sim time. For wall-clock operation set mode: realtime on the plant and
# the controller and use_sim_time: false on all three (`vessel_control run --mode realtime`
# does both). Doubles are written with a decimal point: ROS parameter types are strict.

plant_simulator:
  ros__parameters:
    mode: lockstep
    rate_hz: 100.0              # must equal adaptive_controller.rate_hz in lockstep
    integrator: rk4
    substeps: 10
    model:                      # Section 4, the supply vessel of the paper's ref. [14]
      M: [1.1274, 0.0, 0.0,
          0.0, 1.8902, -0.0744,
          0.0, -0.0744, 0.1274]
      D: [0.0358, 0.0, 0.0,
          0.0, 0.1183, -0.0124,
          0.0, -0.0124, 0.0308]
    initial:
      eta: [5.0, 7.5, 0.5]      # x (m), y (m), psi (rad)
      nu: [0.0, 0.0, 0.0]       # u (m/s), v (m/s), r (rad/s)
    frame_id: odom
    child_frame_id: base_link
    disturbance:
      models: [paper]           # the Earth-frame delta(t, psi) of Section 4
      paper:
        scale: 1.0
    lockstep:
      on_timeout: wait          # deterministic: never step without the answer (hold: step
      timeout: 1.0              # with the last command held after this many wall s)
    link:                       # what the link does to each message, seeded
      seed: 0
      odom:                     # odometry, vessel -> controller
        delay: 0.02             # s (whole steps in lockstep)
        jitter: 0.0             # s, uniform extra per message
        loss: 0.1
        duplicate: 0.0
        reorder: 0.0
      cmd:                      # commands, controller -> vessel
        delay: 0.02
        jitter: 0.0
        loss: 0.1
        duplicate: 0.0
        reorder: 0.0

trajectory_generator:
  ros__parameters:
    use_sim_time: true
    trajectory:
      type: ellipse             # eta_d = [10 sin(0.2 t), 15 cos(0.2 t), 0.2 t + pi/2]
      ellipse:
        semi_axis_x: 10.0
        semi_axis_y: 15.0
        angular_rate: 0.2
        yaw_rate: 0.2
        initial_yaw: 1.5707963267948966
        center: [0.0, 0.0]
    start_mode: first_tick      # trajectory time 0 = the first /clock message (t = 0)
    start_time: 0.0
    publish_rate_hz: 10.0
    sample_rate_hz: 100.0       # = the plant's rate: points fall on the odometry stamps
    horizon: 0.3
    frame_id: odom
    child_frame_id: base_link

adaptive_controller:
  ros__parameters:
    use_sim_time: true
    mode: lockstep
    law: adaptive               # controller O; linearizing for L (uses model.M, model.D)
    rate_hz: 100.0
    gains:                      # Section 4: k_p = 10, k_I = 25, kappa = 0.1, rho = 1,
      k_p: 10.0                 # Lambda = diag(1, 2, 2), beta_i = 0.01
      k_i: 25.0
      kappa: 0.1
      rho: 1.0
      lam: [1.0, 2.0, 2.0]
      beta: [0.01, 0.01, 0.01]
      k_hat0: [0.1, 0.1, 0.1]   # K_i(0), not given in the paper
      discretization: implicit
      nominal_inertia: [1.0, 1.0, 0.1]
      loop_delay: 0.04          # s: 20 ms each way
    model:                      # used by law: linearizing only
      M: [1.1274, 0.0, 0.0,
          0.0, 1.8902, -0.0744,
          0.0, -0.0744, 0.1274]
      D: [0.0358, 0.0, 0.0,
          0.0, 0.1183, -0.0124,
          0.0, -0.0124, 0.0308]
    frame_id: odom
    body_frame_id: base_link

# Read by `vessel_control run` and `reproduce`, not by a node: the run's default length
# and the instants at which the performance index I(t) is read besides the end.
experiment:
  ros__parameters:
    duration: 40.0
    horizons: [40.0]
