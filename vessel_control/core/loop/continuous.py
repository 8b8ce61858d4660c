"""
The continuous-time reference: plant and law of Section 3 as one stiff ODE (no ROS).

:func:`simulate_continuous` integrates the continuous-time law and the plant together with a
variable-step stiff method (Radau by default); it is the reference against which the sampled
forms of :mod:`vessel_control.core.loop.sampled` are judged.
"""

import time

import numpy as np

from vessel_control.core.disturbances import NoDisturbance
from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.loop.sampled import initial_state, SimulationResult
from vessel_control.core.validate import positive
from vessel_control.core.vessel.model import rotation

__all__ = ["simulate_continuous"]


def simulate_continuous(controller, trajectory, model, disturbance=None, eta0=(0, 0, 0),
                        nu0=(0, 0, 0), duration=40.0, output_rate_hz=1000.0, method="Radau",
                        rtol=1e-8, atol=1e-9, label="", progress=None):
    """
    Integrate plant and continuous-time law as one stiff ODE.

    The state is ``[eta, nu, z, K_0, K_1, K_2]`` (12,) for controller O and
    ``[eta, nu]`` for L. Outputs are read on a grid of ``output_rate_hz``.
    """
    duration = positive("duration", duration)
    disturbance = disturbance if disturbance is not None else NoDisturbance()
    disturbance.reset()
    adaptive = isinstance(controller, AdaptiveController)
    if not adaptive and not isinstance(controller, LinearizingController):
        raise ParameterError(f"unsupported controller {type(controller).__name__}")
    controller.reset()
    x0 = initial_state(eta0, nu0)
    if adaptive:
        x0 = np.concatenate([x0, controller.state.z, controller.state.k_hat])
    next_report = [0.0]

    def law(t, x):
        eta, nu = x[0:3], x[3:6]
        eta_d, eta_d_dot, eta_d_ddot = trajectory.sample(t)
        if adaptive:
            tau_n, z_dot, k_dot, s = controller.continuous_law(eta, nu, eta_d, eta_d_dot,
                                                               x[6:9], x[9:12])
            return rotation(eta[2]).T @ tau_n, z_dot, k_dot
        tau = controller.command(eta, nu, eta_d, eta_d_dot, eta_d_ddot)[0]
        return tau, None, None

    def rhs(t, x):
        tau, z_dot, k_dot = law(t, x)
        plant = model.derivative(t, x[0:6], tau, disturbance.body_force(t, x[0:3], x[3:6]))
        if progress is not None and t >= next_report[0]:
            progress(min(t / duration, 1.0))
            next_report[0] = t + duration / 20.0
        return plant if not adaptive else np.concatenate([plant, z_dot, k_dot])

    from scipy.integrate import solve_ivp
    t_eval = np.linspace(0.0, duration, int(round(duration * output_rate_hz)) + 1)
    started = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, duration), x0, method=method, t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"continuous-time integration failed: {sol.message}")
    wall = time.perf_counter() - started
    n = len(sol.t)
    rows = {key: np.zeros((n, 3)) for key in
            ("eta", "nu", "eta_d", "eta_d_dot", "e", "e_dot", "s", "z", "k_hat", "tau",
             "disturbance")}
    for k in range(n):
        t, x = sol.t[k], sol.y[:, k]
        eta, nu = x[0:3], x[3:6]
        eta_d, eta_d_dot, eta_d_ddot = trajectory.sample(t)
        tau = law(t, x)[0]
        if adaptive:
            e, e_dot, s, _, _ = controller.surface(eta, nu, eta_d, eta_d_dot)
            rows["z"][k], rows["k_hat"][k] = x[6:9], x[9:12]
        else:
            _, _, e, e_dot, s = controller.command(eta, nu, eta_d, eta_d_dot, eta_d_ddot)
        for key, value in (("eta", eta), ("nu", nu), ("eta_d", eta_d), ("eta_d_dot", eta_d_dot),
                           ("e", e), ("e_dot", e_dot), ("s", s), ("tau", tau),
                           ("disturbance", disturbance.body_force(t, eta, nu))):
            rows[key][k] = value
    return SimulationResult(t=sol.t, label=label, wall_time=wall,
                            info={"nfev": int(sol.nfev), "method": method}, **rows)
