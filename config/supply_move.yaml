# A 20 m move of the offshore supply vessel (m = 6.0e6 kg, L = 76.2 m; the vessel preset
# config/vessels/supply.yaml) towards 45 deg with a 45 deg heading change, rest to rest
# along the paper's Bezier polynomial in 60 s, at 10 Hz, in a 0.5 m/s current flowing
# towards 45 deg.
#
#   vessel_control run config/supply_move.yaml --out results/supply_move
#
# The law runs under Froude (bis) scaling: its gains are the paper's, in bis units, and
# carry to this vessel through its length and mass (docs/equations.md, "Per-axis gains and
# Froude (bis) scaling"). Doubles need a decimal point: ROS parameter types are strict.

plant_simulator:
  ros__parameters:
    mode: lockstep
    vessel: supply              # M, D in SI from config/vessels/supply.yaml
    rate_hz: 10.0               # a navigation rate: must equal the controller's in lockstep
    integrator: rk4
    substeps: 20
    initial:
      eta: [0.0, 0.0, 0.0]      # x (m), y (m), psi (rad)
      nu: [0.0, 0.0, 0.0]       # u (m/s), v (m/s), r (rad/s)
    frame_id: odom
    child_frame_id: base_link
    current:
      speed: 0.5                # m/s
      direction: 0.7853981633974483   # flows towards 45 deg (Earth frame, from x to y)
    lockstep:
      on_timeout: wait
      timeout: 1.0

trajectory_generator:
  ros__parameters:
    use_sim_time: true
    trajectory:
      type: rest_to_rest
      rest_to_rest:
        eta_start: [0.0, 0.0, 0.0]
        eta_final: [14.142135623730951, 14.142135623730951, 0.7853981633974483]
        t_start: 0.0
        t_final: 60.0
    start_mode: first_tick
    start_time: 0.0
    publish_rate_hz: 10.0
    sample_rate_hz: 10.0        # = the plant's rate
    horizon: 1.0
    frame_id: odom
    child_frame_id: base_link

# Controller O tuned for supply by the rule of docs/tuning.md: vessel_control tune --vessel supply --rate 10 --lag 3 --mode lockstep
#   rate 10 Hz, loop delay 0 s, actuator lag 3 s (compensated to 0.5 s by the law's lead), capacity [1597440.0, 800000.0, 33579520.0] (N, N, N m)
# Predicted, per axis x, y, psi (docs/tuning.md): near the reference crossover 1.04, 1.04, 1.04 rad/s,
#   phase margin 30.0, 30.0, 30.0 deg, delay margin 0.503, 0.503, 0.503 s beyond the 0 s designed for;
#   far from it (large errors) phase margin 9.4, 9.4, 9.4 deg; integral zero 0.274 rad/s.
# nominal_inertia / (control period) caps the law's gain per axis: it is the bandwidth
# cap the rule sets, not the vessel's inertia (model_inertia is). Lower gains are
# safer; raising the rate, or shortening the delay or the lag, allows higher ones.
adaptive_controller:
  ros__parameters:
    use_sim_time: true
    mode: lockstep
    law: adaptive
    rate_hz: 10.0
    tau_max: [1597440.0, 800000.0, 33579520.0]   # N, N, N m: the capacity
    gains:
      scaling: bis              # the law runs in the vessel's bis units
      length: 76.2        # L (m)
      mass: 6000000.0          # m (kg)
      k_p: 3.447150277941103         # replaced per axis by k_p_axes
      k_p_axes: [3.447150277941103, 3.447150277941103, 0.38953960032791973]
      k_i: 0.027139653414882774          # what the integral term carries
      k_i_axes: [0.027139653414882774, 0.013591573224600747, 0.007486852114943329]
      integral_knee: 0.010299636210104764
      integral_knee_axes: [0.010299636210104764, 0.005158071018682274, 0.025143483421117597]
      kappa: 0.0191100667350824
      rho: 1.0
      lam: [0.7644026694032959, 0.7644026694032959, 0.7644026694032959]
      beta: [0.01, 0.01, 0.01]
      k_hat0: [0.0007486852114943329, 0.0007486852114943329, 0.0007486852114943329]
      k_hat_max: 0.007486852114943329
      z_max: 0.010299636210104764
      z_max_axes: [0.010299636210104764, 0.005158071018682274, 0.025143483421117597]
      discretization: implicit
      nominal_inertia: [0.1236850573673971, 0.1236850573673971, 0.013976828373786053]   # bis: the bandwidth cap
      model_inertia: [1.1274, 1.1274, 0.12740000000000004]   # bis: the vessel's
      loop_delay: 0.0        # s (the prediction over the delay)
      actuator_lag: 3.0      # s: T_a, compensated by the lead (0: none)
      compensated_lag: 0.5   # s: T_r, the lag the lead leaves
      braking: [0.0035952738399642227, 0.0035952738399642227, 0.029383250058647274]   # bis: the surface's deceleration
      predict_sample: true    # s and the heading one period on
      observer_time: 0.0     # s: the disturbance observer's filter (0: none)
    frame_id: odom
    body_frame_id: base_link

experiment:
  ros__parameters:
    duration: 120.0
    horizons: [60.0, 70.0]
    tail_after: 70.0            # metrics.json's tail: 10 s after the reference stops
