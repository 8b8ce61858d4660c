# The discrete law's bound m_i < 2 J_i, predicted against measured: the true inertia
# scaled (the nominal_inertia of O fixed) against nominal_inertia scaled, with and
# without one period of loop delay, on the ellipse with the paper's disturbance.
#
#   vessel_control sweep bound --out results/bound
name: bound
description: >
  True M scaled on every axis against controller O's nominal_inertia scaled, delay 0 and
  1 period; the bound predicts instability where max eig(J^-1 diag(m)) >= 2.
base: [ellipse]
laws: [adaptive]
duration: 40.0
seed: 15
design: grid
factors:
  M_scale: [0.2, 0.3, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0]
  nominal_inertia_scale: [0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0]
  delay: [0, 1]
divergence_error: 50.0
figures:
  heatmaps: [[M_scale, nominal_inertia_scale]]
  boundary: [M_scale, nominal_inertia_scale]
