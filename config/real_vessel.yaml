# Template: the adaptive controller alone, against a real vessel (or another simulator).
#
# The controller section below is what the tuning rule (docs/tuning.md) writes for a stated
# vessel, the offshore supply vessel of config/vessels/supply.yaml (m = 6.0e6 kg, L = 76.2 m)
# commanded at 10 Hz through a link of 0.1 s and thrusters whose shafts lag by 1 s:
#
#   vessel_control tune --vessel supply --rate 10 --delay 0.1 --lag 1
#
# For your vessel, write a description like config/vessels/supply.yaml (mass, length, M,
# D, tau_max in SI) and run the same command with its --vessel, your rate, your measured
# delay (odometry age plus command transport) and your actuators' time constant; keep the
# sections after the gains. The rule's gains do not depend on your vessel's exact M: the
# law needs no model, and it stays stable for any true inertia above half of the
# nominal_inertia it is given (docs/robustness.md). What it does need is a bandwidth the
# loop can carry: nominal_inertia / (control period) caps the law's gain on each axis, and
# the rule sets that cap from the delay and the lag. A longer delay or lag than you told
# the rule eats its phase margin: the header below says how much more it tolerates.
#
# Run it with your vessel's topics remapped onto the controller's relative names:
#
#   ros2 run vessel_control adaptive_controller --ros-args \
#       --params-file my_vessel.yaml \
#       -r odom:=/my_vessel/odometry \
#       -r cmd_wrench:=/my_vessel/thrust_cmd \
#       -r reference:=/my_vessel/reference
#
# then `ros2 lifecycle set /adaptive_controller configure` and `... activate` (or set
# start_state below to active), or use `ros2 launch vessel_control controller.launch.py`;
# `... deactivate` stops it with one zero wrench (README, section "Managed controller").
#
# What the controller needs from the vessel (REP 103/105; docs/nodes.md, "A vessel that
# uses NED", converts from NED):
#   odom        nav_msgs/Odometry: pose of base_link in frame_id (x east, y north, yaw
#               counter-clockwise from east), twist in base_link (surge, sway, yaw rate).
#   cmd_wrench  geometry_msgs/WrenchStamped in base_link: force.x surge (N), force.y sway
#               (N), torque.z yaw (N m), for your thrust allocation. The controller sends
#               nothing while odometry is stale.
#
# Doubles need a decimal point (25.0, not 25): ROS parameter types are strict.

# Controller O tuned for supply by the rule of docs/tuning.md: vessel_control tune --vessel supply --rate 10 --delay 0.1 --lag 1
#   rate 10 Hz, loop delay 0.1 s, actuator lag 1 s (compensated to 0.5 s by the law's lead), capacity [1597440.0, 800000.0, 33579520.0] (N, N, N m)
# Predicted, per axis x, y, psi (docs/tuning.md): near the reference crossover 0.878, 0.878, 0.878 rad/s,
#   phase margin 30.0, 30.0, 30.0 deg, delay margin 0.596, 0.596, 0.596 s beyond the 0.1 s designed for;
#   far from it (large errors) phase margin 10.0, 10.0, 10.0 deg; integral zero 0.225 rad/s; disturbance observer's filter 0.222 s.
# nominal_inertia / (control period) caps the law's gain per axis: it is the bandwidth
# cap the rule sets, not the vessel's inertia (model_inertia is). Lower gains are
# safer; raising the rate, or shortening the delay or the lag, allows higher ones.
adaptive_controller:
  ros__parameters:
    use_sim_time: false
    mode: realtime
    law: adaptive
    rate_hz: 10.0
    tau_max: [1597440.0, 800000.0, 33579520.0]   # N, N, N m: the capacity
    gains:
      scaling: bis              # the law runs in the vessel's bis units
      length: 76.2        # L (m)
      mass: 6000000.0          # m (kg)
      k_p: 2.828430950974122         # replaced per axis by k_p_axes
      k_p_axes: [2.828430950974122, 2.828430950974122, 0.31962223093321207]
      k_i: 0.027139653414882774          # what the integral term carries
      k_i_axes: [0.027139653414882774, 0.013591573224600747, 0.007486852114943329]
      integral_knee: 0.015298581238838684
      integral_knee_axes: [0.015298581238838684, 0.007661549097976103, 0.037346913609237906]
      kappa: 0.01568005450025569
      rho: 1.0
      lam: [0.6272021800102275, 0.6272021800102275, 0.6272021800102275]
      beta: [0.01, 0.01, 0.01]
      k_hat0: [0.0007486852114943329, 0.0007486852114943329, 0.0007486852114943329]
      k_hat_max: 0.007486852114943329
      z_max: 0.015298581238838684
      z_max_axes: [0.015298581238838684, 0.007661549097976103, 0.037346913609237906]
      discretization: implicit
      nominal_inertia: [0.10148517361416089, 0.10148517361416089, 0.011468166683026523]   # bis: the bandwidth cap
      model_inertia: [1.1274, 1.1274, 0.12740000000000004]   # bis: the vessel's
      loop_delay: 0.1        # s (the prediction over the delay)
      actuator_lag: 1.0      # s: T_a, compensated by the lead (0: none)
      compensated_lag: 0.5   # s: T_r, the lag the lead leaves
      braking: [0.0035952738399642227, 0.0035952738399642227, 0.029383250058647274]   # bis: the surface's deceleration
      predict_sample: true    # s and the heading one period on
      observer_time: 0.222180237733     # s: the disturbance observer's filter (0: none)
    state_timeout: 0.5          # CHANGE: zero wrench while odometry/reference is older (s)
    multiple_publishers: refuse # no command while another node publishes this cmd_wrench or odom
    frame_id: odom              # CHANGE: the frame_id of your odometry (Earth-fixed)
    body_frame_id: base_link    # CHANGE: its child_frame_id (the body frame)
    start_state: unconfigured   # waits for ros2 lifecycle set; active: commands at once
    activate_from: initial      # held: each activate resumes from z and K_hat as held

trajectory_generator:
  ros__parameters:
    use_sim_time: false
    trajectory:
      type: station_keeping     # CHANGE: ellipse, rest_to_rest or station_keeping
      station_keeping:
        eta_hold: [0.0, 0.0, 0.0]
    start_mode: first_tick
    start_time: 0.0
    publish_rate_hz: 10.0
    sample_rate_hz: 10.0        # = the controller's rate_hz
    horizon: 1.0
    frame_id: odom              # CHANGE: the same Earth-fixed frame as the odometry
    child_frame_id: base_link
