"""
A bumpless start of controller O: the z whose first command is the one the vessel gets.

In (22) z enters the command only through the additive term ``-k_I sigma[z]``: with
``tau_n = f(s, K_hat) - k_I sigma[z]`` (``f`` the proportional and switching terms, or
their implicit forms) and ``tau = R^T(psi) tau_n`` (3), the first command equals a
body-frame ``tau`` when ``sigma[z] = (f(s, K_hat(0)) - R(psi) tau) / k_I`` per Earth axis.
:func:`start_law_from` solves that, as far as ``sigma`` reaches; what z cannot carry it
returns, for the caller to blend out (:mod:`vessel_control.core.safety.bumpless`).
"""

from collections import deque
import copy
import math

import numpy as np

from vessel_control.core.validate import as_vector

__all__ = ["TANH_REACH", "start_law_from"]

#: The share of ``k_I`` a bumpless start (:meth:`AdaptiveController.start_from`) may put into
#: ``k_I tanh(z)``: tanh reaches 1 only as z -> inf, and a z that large would take many
#: times 1 / kappa to leak away.
TANH_REACH = 0.99


def start_law_from(law, eta, nu, eta_d, eta_d_dot, tau, stamp=None):
    """
    Start ``law`` (an AdaptiveController) from K_hat(0) and the z whose next step commands ``tau``.

    Each element of ``sigma[z]`` is bounded to the integral term's reach (1 for the
    saturation, :data:`TANH_REACH` for tanh) and z to ``z_max``, per axis; an axis without
    an integral term (k_I = 0) starts from z = 0. The stamps and commands held for the
    period and the delay prediction are left as they are. (The law's own state, set here
    as :meth:`AdaptiveController.reset` sets it.)

    Parameters
    ----------
    law : AdaptiveController
        The law to start.
    eta, nu, eta_d, eta_d_dot : array_like, shape (3,)
        The inputs its next step will take (as for ``law.step``).
    tau : array_like, shape (3,)
        Body-frame command [X (N), Y (N), N (N m)] the next step should give.
    stamp : float, optional
        The instant (s) the next step will be given.

    Returns
    -------
    numpy.ndarray, shape (3,)
        ``tau`` minus the next step's command (body frame): zero (to rounding) when the
        integral term can carry the whole difference and no limit clips the command.

    """
    g = law.gains
    tau = as_vector("tau", tau)
    law._z = (0.0, 0.0, 0.0)
    law._k = tuple(float(k) for k in g.k_hat0)
    # f(s, K_hat(0)): the Earth-frame command with z = 0 and no clipping.
    values, preview = _preview(law, eta, nu, eta_d, eta_d_dot, stamp, clip=False)
    free = np.array(values[1])
    # The Earth frame of the command: the measured heading, or the mid-period one
    # (gains.predict_sample) that the step turns its command at.
    cos, sin = math.cos(preview._heading), math.sin(preview._heading)
    target = np.array([cos * tau[0] - sin * tau[1], sin * tau[0] + cos * tau[1], tau[2]])
    k_i, knee = np.array(law._k_i), np.array(law._knee)
    z_max = np.array(law._z_max) / knee            # the bound of z / z_k
    carried = k_i > 0.0
    if np.any(carried):
        wanted = np.divide(free - target, k_i, out=np.zeros(3), where=carried)  # (22)
        if law._use_tanh:
            reach = np.minimum(TANH_REACH, np.tanh(z_max))
            z = knee * np.arctanh(np.clip(wanted, -reach, reach))
        else:
            reach = np.minimum(1.0, z_max)
            z = knee * np.clip(wanted, -reach, reach)
        law._z = tuple(float(v) if axis else 0.0 for v, axis in zip(z, carried))
    return tau - np.array(_preview(law, eta, nu, eta_d, eta_d_dot, stamp, clip=True)[0][0])


def _preview(law, eta, nu, eta_d, eta_d_dot, stamp, clip):
    """Return the law's next step's values on these inputs and the law that took it."""
    preview = copy.copy(law)
    preview._sent = deque(law._sent)
    # The lead's and the observer's states, which a step advances, are the preview's own.
    preview._lead, preview._observer = copy.deepcopy(law._lead), copy.deepcopy(law._observer)
    if not clip:
        preview.gains = law.gains.with_(tau_max=None)
    return preview.step_values(eta, nu, eta_d, eta_d_dot, stamp=stamp), preview
