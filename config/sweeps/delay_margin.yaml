# The tuning rule's delay margin, predicted against measured: the supply vessel holding
# station at 10 Hz in a 0.5 m/s current behind the 3 s actuator lag it is tuned for
# (config/supply_dp.yaml, `vessel_control tune --vessel supply --rate 10 --lag 3`: the lead
# leaves 0.5 s), with 0 to 1.2 s of loop delay the law is not told of. The rule predicts
# the margin 0.50 s (its header);
# a trial holds when its position error over the last quarter stays within 5 cm RMS.
#
#   vessel_control sweep delay_margin --out results/delay_margin
name: delay_margin
description: >
  Supply vessel DP at 10 Hz behind a 3 s first-order actuator lag, in current: extra loop
  delay of 0-12 periods (0-1.2 s) against the tuning rule's predicted delay margin.
base: [supply_dp]
laws: [adaptive]
duration: 240.0
seed: 15
design: grid
factors:
  delay: [0, 2, 3, 4, 5, 6, 7, 8, 10, 12]
  actuator_lag: [3.0]
divergence_error: 100.0
success:
  position_rms: 0.05
  yaw_rms: 0.01
  tail: 0.25
figures:
  boundary: [delay, actuator_lag]
