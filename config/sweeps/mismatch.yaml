# How far off may the model be? The true M and D scaled from 0.3 to 3 per axis (the laws
# keep the nominal model of the base config), 250 scenarios of a seeded Latin hypercube,
# both experiments of the paper, controllers O and L: 1,000 trials of 40 s at 100 Hz.
#
#   vessel_control sweep mismatch --out results/mismatch
name: mismatch
description: >
  True inertia M and damping D scaled per axis from 0.3 to 3 (log-uniform), the laws
  keeping the paper's nominal model; the paper's disturbance; both experiments; O and L.
base: [ellipse, rest_to_rest]
laws: [adaptive, linearizing]
duration: 40.0
seed: 15
design: {samples: 250, method: lhs}
factors:
  M_scale_x: {loguniform: [0.3, 3.0]}
  M_scale_y: {loguniform: [0.3, 3.0]}
  M_scale_psi: {loguniform: [0.3, 3.0]}
  D_scale_x: {loguniform: [0.3, 3.0]}
  D_scale_y: {loguniform: [0.3, 3.0]}
  D_scale_psi: {loguniform: [0.3, 3.0]}
divergence_error: 50.0
figures:
  heatmaps: [[M_scale_x, M_scale_psi], [M_scale_y, D_scale_y]]
  boundary: [M_scale_x, M_scale_psi]
