# How slow may the loop be? Control rate 10-200 Hz, loop delay 0-5 periods, command loss
# 0-20 %, on the ellipse with the paper's disturbance, O and L: a full grid of 200 trials.
#
#   vessel_control sweep timing --out results/timing
name: timing
description: >
  Control rate, loop delay (whole periods: the command computed from the odometry of
  sample k acts from sample k + d) and command loss (the plant holds the last command),
  on the paper's ellipse; losses drawn from each scenario's own seed.
base: [ellipse]
laws: [adaptive, linearizing]
duration: 40.0
seed: 15
design: grid
factors:
  rate_hz: [10.0, 20.0, 50.0, 100.0, 200.0]
  delay: [0, 1, 2, 3, 5]
  loss: [0.0, 0.05, 0.1, 0.2]
  nominal_inertia_scale: [1.0]
divergence_error: 50.0
figures:
  heatmaps: [[rate_hz, delay], [delay, loss]]
  boundary: [rate_hz, delay]
