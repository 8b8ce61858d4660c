"""
Controller O's discrete step written plainly with numpy arrays.

The baseline against which the benchmarks time the package's float step
(:meth:`~vessel_control.core.laws.adaptive.AdaptiveController.step`), and the independent
formulation the tests check that step against: the same arithmetic of (19), (22), (23)
and the implicit form, on 3-vectors, with none of the float step's shortcuts.
"""

import math

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.base import ControlOutput, signed_power, unit_saturation
from vessel_control.core.laws.gains import AdaptiveState
from vessel_control.core.laws.implicit import implicit_surface
from vessel_control.core.vessel.model import rotation

__all__ = ["step_numpy"]


def step_numpy(controller, eta, nu, eta_d, eta_d_dot, eta_d_ddot=None):
    """
    One step of ``controller`` (an AdaptiveController with ``dt`` set), in numpy.

    Same arguments (after the controller) and same :class:`ControlOutput` as its
    ``step``, and the same update of its state.
    """
    if controller.dt is None:
        raise ParameterError("dt must be set to use the discrete-time step")
    g, h = controller.gains, controller.dt
    eta = np.asarray(eta, dtype=float)
    nu = np.asarray(nu, dtype=float)
    e, e_dot, s, theta, _ = controller.surface(eta, nu, np.asarray(eta_d, dtype=float),
                                               np.asarray(eta_d_dot, dtype=float))
    state = controller.state
    z, k_hat = state.z, state.k_hat
    s_norm = math.sqrt(float(np.dot(s, s)))
    gain = k_hat[0] + k_hat[1] * theta + k_hat[2] * theta * theta
    # The per-axis gains as 3-vectors (a scalar gain on every axis).
    k_p, k_i, kappa = (np.array(g.axes(name)) for name in ("k_p", "k_i", "kappa"))
    z_max, k_hat_max = np.array(g.axes("z_max")), np.array(g.axes("k_hat_max"))
    integral = k_i * (unit_saturation(z) if g.sigma == "saturation" else np.tanh(z))

    if g.discretization == "implicit":
        a = h / np.array(g.nominal_inertia)
        s_next = implicit_surface(s, a, k_p, gain, g.rho, g.proportional)
        tau_n = -(s - s_next) / a - integral
    else:
        proportional = k_p * (unit_saturation(s) if g.proportional == "saturated"
                              else signed_power(s, g.rho))
        tau_n = -proportional - (s / (s_norm + g.sign_epsilon)) * gain - integral

    tau = rotation(eta[2]).T @ tau_n
    saturated = False
    tau_max = None if g.tau_max is None else np.array(g.tau_max)
    if tau_max is not None and np.any(np.abs(tau) > tau_max):
        tau = np.clip(tau, -tau_max, tau_max)
        tau_n = rotation(eta[2]) @ tau
        saturated = True

    output = ControlOutput(tau=tau, tau_n=tau_n, e=e, e_dot=e_dot, s=s, z=z.copy(),
                           k_hat=k_hat.copy(), saturated=saturated)

    # (23); while the command is clipped z and the gains only leak (anti-windup), and the
    # gains stop inside the dead zone (15).
    adapting = not saturated and s_norm > g.dead_zone
    growth = s_norm * np.array([1.0, theta, theta * theta]) if adapting else np.zeros(3)
    drive = np.zeros(3) if saturated else s
    beta = np.array(g.beta)
    if g.discretization == "implicit":
        z_next = (z + h * drive) / (1.0 + h * kappa)
        k_next = (k_hat + h * growth) / (1.0 + h * beta)
    else:
        z_next = z + h * (drive - kappa * z)
        k_next = k_hat + h * (growth - beta * k_hat)
    controller.state = AdaptiveState(np.clip(z_next, -z_max, z_max),
                                     np.minimum(k_next, k_hat_max))
    return output
