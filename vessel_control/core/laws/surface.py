"""
The position term of the sliding surface: ``Lambda e``, or a braking curve far from it.

The paper's surface ``s = e_dot + Lambda e`` asks for the speed ``-lambda_i e_i`` towards
the reference, however far the vessel is; a vessel whose thrusters give it at most the
deceleration ``a_i`` on axis i cannot stop from the speed ``lambda_i |e_i|`` within
``|e_i|`` once ``lambda_i^2 |e_i| > a_i / 2``. Back from being pushed 36 m off, the supply
vessel overshot by 5 m and took 80 s to come within 0.5 m.

Given ``a_i`` (``gains.braking``), the term follows the proximate time-optimal switching
curve of Workman, Kosut and Franklin (PTOS; G. F. Franklin, J. D. Powell and M. Workman,
*Digital Control of Dynamic Systems*, 3rd ed., 1998, § 14.4) past the knee
``|e_i| = a_i / (2 lambda_i^2)``:

    f_i(e) = lambda_i e                                         for |e| <= a_i / (2 lambda_i^2)
    f_i(e) = sign(e) (sqrt(2 a_i |e|) - a_i / (2 lambda_i))     beyond,

equal in value and slope at the knee. On ``s = 0`` the vessel then comes in at the speed
from which the deceleration ``a_i`` stops it at the reference (a time-optimal approach
with ``a_i`` below what the thrusters give: the tuning rule takes half of it), and near
the reference the surface is the paper's. ``a_i`` infinite is the paper's surface.
"""

import math

import numpy as np

__all__ = ["sample_drift", "surface_term", "surface_terms"]


def surface_term(e, lam, braking):
    """Return ``f(e)`` of the module for one axis: ``lam e``, or the braking curve."""
    knee = braking / (2.0 * lam * lam)
    if abs(e) <= knee:
        return lam * e
    return math.copysign(math.sqrt(2.0 * braking * abs(e)) - braking / (2.0 * lam), e)


def sample_drift(e, e_dot, h, lam, braking=None):
    """
    Return how far the position term moves over ``h`` at the rate ``e_dot``, per axis.

    ``s = e_dot + f(e)`` changes over a held command by what the command does to
    ``e_dot`` and by ``f(e + h e_dot) - f(e)``: ``lam h e_dot`` for the paper's surface
    (``braking`` None), the braking curve's change otherwise. (``gains.predict_sample``.)
    """
    if braking is None:
        return tuple(lm * h * v for lm, v in zip(lam, e_dot))
    return tuple(surface_term(x + h * v, lm, b) - surface_term(x, lm, b)
                 for x, v, lm, b in zip(e, e_dot, lam, braking))


def surface_terms(e, lam, braking):
    """Return ``f(e)`` of the module per axis, on arrays (``braking`` may be inf)."""
    e, lam, braking = (np.asarray(v, dtype=float) for v in (e, lam, braking))
    linear = lam * e
    with np.errstate(invalid="ignore"):
        curve = np.sign(e) * (np.sqrt(2.0 * braking * np.abs(e)) - braking / (2.0 * lam))
    return np.where(np.abs(e) <= braking / (2.0 * lam * lam), linear, curve)
