# Template: the adaptive controller alone, against a real vessel (or another simulator).
#
# Copy this file, adapt the values marked CHANGE, and run the controller with your
# vessel's topics remapped onto the controller's relative names:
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
# and a reference: `ros2 run vessel_control trajectory_generator` with its section below,
# or any publisher of trajectory_msgs/MultiDOFJointTrajectory in the same layout
# (transient-local, reliable; see the README of vessel_control, section "The nodes").
#
# What the controller needs from the vessel (REP 103/105; the README section "A vessel
# that uses NED" converts from NED):
#   odom        nav_msgs/Odometry: pose of base_link in frame_id (x east, y north, yaw
#               counter-clockwise from east), twist in base_link (surge, sway, yaw rate).
#               Best-effort (sensor data) and reliable publishers both work.
#   cmd_wrench  geometry_msgs/WrenchStamped in base_link: force.x surge (N), force.y sway
#               (N), torque.z yaw (N m). Your thrust allocation turns it into actuator
#               commands; the controller sends nothing while odometry is stale.
#
# To rehearse first against a simulated vessel with the dynamics the paper's model leaves
# out, run plant_simulator with `-p model.kind:=fossen` (Coriolis and quadratic damping,
# scaled by its model.coriolis and model.quadratic_damping).
#
# Doubles need a decimal point (25.0, not 25): ROS parameter types are strict.

adaptive_controller:
  ros__parameters:
    use_sim_time: false
    mode: realtime              # steps on its own timer with the latest odometry
    law: adaptive               # controller O: needs no model of the vessel
    rate_hz: 20.0               # CHANGE: the control rate your odometry supports (Hz)
    state_timeout: 0.5          # CHANGE: zero wrench while odometry/reference is older (s)
    multiple_publishers: refuse # no command while another node publishes this cmd_wrench or odom
    frame_id: odom              # CHANGE: the frame_id of your odometry (Earth-fixed)
    body_frame_id: base_link    # CHANGE: its child_frame_id (the body frame)
    start_state: unconfigured   # waits for ros2 lifecycle set; active: commands at once
    activate_from: initial      # held: each activate resumes from z and K_hat as held

    # Actuator limits in the body frame [X (N), Y (N), N (N m)]. The command is clipped
    # and the integrator and adaptive gains are frozen while it is (anti-windup).
    tau_max: [.inf, .inf, .inf] # CHANGE: your vessel's limits; .inf on every axis = none

    gains:
      # The paper's gains, tuned for its 1.1 kg / 1.9 kg / 0.13 kg m^2 model vessel:
      # CHANGE them for a vessel of another size, starting from lower gains.
      k_p: 10.0
      k_i: 25.0
      kappa: 0.1
      rho: 1.0
      lam: [1.0, 2.0, 2.0]      # 1/s; larger tracks harder, needs more thrust
      beta: [0.01, 0.01, 0.01]
      k_hat0: [0.1, 0.1, 0.1]
      k_hat_max: .inf           # bound the adaptive gains (e.g. if the vessel is noisy)
      z_max: .inf
      dead_zone: 0.0            # stops adaptation while ||s|| is below it (sensor noise)
      discretization: implicit
      # Lower estimates of the inertia per Earth-frame axis (kg, kg, kg m^2), added mass
      # included. The implicit discretisation is stable for a true inertia up to twice
      # these. CHANGE: about the mass and yaw inertia of your vessel.
      nominal_inertia: [1.0, 1.0, 0.1]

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
    sample_rate_hz: 20.0        # = the controller's rate_hz
    horizon: 0.5
    frame_id: odom              # CHANGE: the same Earth-fixed frame as the odometry
    child_frame_id: base_link
