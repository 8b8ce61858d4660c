# The paper's vessel in SI: its bis M and D (paper.yaml) scaled back with the supply
# vessel's m = 6.0e6 kg, L = 76.2 m and g = 9.81 m/s^2 (Fossen 2011, Handbook of Marine
# Craft Hydrodynamics and Motion Control, Appendix D; T = diag(1, 1, L)):
#   M = m T M_bis T            (m for the masses, m L off-diagonal, m L^2 yaw inertia)
#   D = m sqrt(g/L) T D_bis T  (m sqrt(g/L) surge/sway, m L sqrt(g/L) mixed,
#                               m L^2 sqrt(g/L) yaw; sqrt(g/L) = 0.358803786881235 1/s)
# as cybergalactic/PythonVehicleSimulator's vehicles/supply.py does (M3 and D3, with
# m = 6000e3 kg, L = 76.2 m). That file's M_bis[2][2] = 0.1278 and D_bis[2][1] = -0.0041
# differ from the paper's 0.1274 and -0.0124 (symmetric); the paper's numbers are kept,
# so that turned back to bis this is the paper's model.
# tau_max: each axis alone from the six thrusters of config/thrusters/supply.yaml
# (PythonVehicleSimulator's six-thruster supply vessel): four tunnel thrusters of
# K = 3.2 N/RPM^2 at n_max = 250 RPM (200 kN each) at x = 30, 22, -22, -30 m, and two
# main propellers of K = 31.2 N/RPM^2 at n_max = 160 RPM (798.72 kN each) at y = -8, 8 m:
# X = 2 * 798720, Y = 4 * 200000, N = 200000 * (30 + 22 + 22 + 30) + 2 * 8 * 798720.
# beam: 18 m. PythonVehicleSimulator's supply.py gives the length only; its six-thruster
# layout (config/thrusters/supply.yaml) puts the main propellers 8 m either side of the
# centre line, so the beam exceeds 16 m: 18 m is our assumption (B/L = 0.236), used only to
# draw the hull in the live view.
name: supply
units: SI
mass: 6.0e+6
length: 76.2
beam: 18.0
model: paper
M: [[6764400.0, 0.0, 0.0],
    [0.0, 11341200.0, -34015680.0],
    [0.0, -34015680.0, 4438442736.000001]]
D: [[77071.05342208935, 0.0, 0.0],
    [0.0, 254678.92792830087, -2034159.1328900498],
    [0.0, -2034159.1328900498, 385007267.6231961]]
tau_max: [1597440.0, 800000.0, 33579520.0]
