# The paper's vessel (Aguilar-Ibanez et al., Mathematics 2024, 12(14), 2239, Section 4):
# the supply vessel of its reference [14] in Fossen's bis system (mass 1, length 1,
# time sqrt(L/g)), the plant's default model.M and model.D. The extracted text lost the
# off-diagonal signs; the standard negative ones are our reading
# (/docs/equations.md). No capacity is given: tau_max unbounded, as the controller's
# default tau_max.
# beam: the supply vessel's assumed 18 m (supply.yaml) over L = 76.2 m, in bis.
name: paper
units: bis
mass: 1.0
length: 1.0
beam: 0.2362
model: paper
M: [[1.1274, 0.0, 0.0],
    [0.0, 1.8902, -0.0744],
    [0.0, -0.0744, 0.1274]]
D: [[0.0358, 0.0, 0.0],
    [0.0, 0.1183, -0.0124],
    [0.0, -0.0124, 0.0308]]
tau_max: [.inf, .inf, .inf]
