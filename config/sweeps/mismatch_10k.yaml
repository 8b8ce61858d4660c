# The mismatch study at ten times its size: the true M and D scaled per axis from 0.3 to 3
# (the laws keep the paper's nominal model), 2,500 scenarios of a seeded Latin hypercube,
# both experiments of the paper, controllers O and L: 10,000 trials of 40 s at 100 Hz.
# Its time on this project's 2-core machine is in docs/sweeps.md.
#
#   vessel_control sweep mismatch_10k --out results/mismatch_10k
name: mismatch_10k
description: >
  True inertia M and damping D scaled per axis from 0.3 to 3 (log-uniform), the laws
  keeping the paper's nominal model; the paper's disturbance; both experiments; O and L;
  2,500 scenarios.
base: [ellipse, rest_to_rest]
laws: [adaptive, linearizing]
duration: 40.0
seed: 15
design: {samples: 2500, method: lhs}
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
