# CyberShip II, NTNU's 1:70 model of a supply vessel (m = 23.8 kg, L = 1.255 m), in SI, in
# Fossen's 3-DOF form with Coriolis and quadratic damping (Skjetne, Smogeli & Fossen 2004,
# "A nonlinear ship manoeuvering model: identification and adaptive control with
# experiments for a model ship", Modeling, Identification and Control 25(1):3-27; the
# parameter set of Skjetne, Fossen & Kokotovic 2005, Automatica 41(2):289-298):
#   m = 23.8 kg, I_z = 1.76 kg m^2, x_g = 0.046 m,
#   X_udot = -2.0, Y_vdot = -10.0, Y_rdot = 0, N_vdot = 0, N_rdot = -1.0,
#   X_u = -0.7225, Y_v = -0.8612, Y_r = 0.1079, N_v = 0.1052, N_r = -0.5,
#   X_|u|u = -1.3274, Y_|v|v = -36.2823, N_|v|v = 5.0437,
# and the cross terms Y_|r|v = -0.805, Y_|v|r = -0.845, Y_|r|r = -3.45, N_|r|v = 0.130,
# N_|v|r = 0.080, N_|r|r = -0.75 of the 2004 table: the core's CYBERSHIP2_QUADRATIC
# (vessel_control/core/vessel/model.py), which model.kind fossen bis-scales for the
# paper's vessel. So
#   M = [[m - X_udot, 0, 0], [0, m - Y_vdot, m x_g - Y_rdot], [0, m x_g - N_vdot, I_z - N_rdot]]
#   D = -[[X_u, 0, 0], [0, Y_v, Y_r], [0, N_v, N_r]]   (not symmetric; x^T D x > 0)
# The 2004 table's own linear set (Y_v = -0.88965, Y_r = -7.250, N_v = 0.03130,
# N_r = -1.900) gives a D whose symmetric part is indefinite, which a description
# refuses. The cubic surge term X_uuu = -5.8664 is left out (the model has none).
# tau_max: the capacity simulations of the vessel commonly take, 2 N, 2 N, 1.5 N m.
# beam: B = 0.29 m, the model's breadth as Skjetne, Smogeli & Fossen (2004) give it.
name: cybership2
units: SI
mass: 23.8
length: 1.255
beam: 0.29
model: fossen
coriolis: true
M: [[25.8, 0.0, 0.0],
    [0.0, 33.8, 1.0948],
    [0.0, 1.0948, 2.76]]
D: [[0.7225, 0.0, 0.0],
    [0.0, 0.8612, -0.1079],
    [0.0, -0.1052, 0.5]]
quadratic_damping:
  X_|u|u: -1.3274
  Y_|v|v: -36.2823
  Y_|r|v: -0.805
  Y_|v|r: -0.845
  Y_|r|r: -3.45
  N_|v|v: 5.0437
  N_|r|v: 0.130
  N_|v|r: 0.080
  N_|r|r: -0.75
tau_max: [2.0, 2.0, 1.5]
