"""
Which runs the batch takes, and which share a batch.

:func:`scalar_reason` names what a run has that the batch does not compute (it then takes
the scalar loop); :func:`batch_signature` is what the runs of one batch share.
"""

import math

from vessel_control.core.batch.disturbances import disturbance_signature
from vessel_control.core.batch.laws import law_signature
from vessel_control.core.batch.plant import current_signature
from vessel_control.core.disturbances import NoDisturbance
from vessel_control.core.link import loop_impairments
from vessel_control.core.loop.sampled import _run_options, initial_state
from vessel_control.core.validate import positive
from vessel_control.core.vessel.current import Current
from vessel_control.core.vessel.model import FossenModel, VesselModel

__all__ = ["batch_signature", "scalar_reason"]


def _get(run, name, default):
    return run.get(name, default)


def scalar_reason(run):
    """
    Return why a run takes the scalar loop (a short phrase), or None if the batch takes it.

    ``run`` holds the keyword arguments of ``simulate_sampled``. The batch computes the
    fixed-step RK4 plant on the grid of whole periods with a loop delay in whole periods;
    DOP853's adaptive steps, a delay in seconds or its jitter, jittered sampling instants,
    missed ticks, thrusters and O's prediction over the delay (``gains.loop_delay``) are
    the scalar loop's.
    """
    if _get(run, "integrator", "rk4") != "rk4":
        return f"integrator {run['integrator']!r} (DOP853's adaptive steps)"
    if _get(run, "actuator", None) is not None:
        return "thrusters (core.loop.actuated)"
    if _get(run, "latency", 0.0) or _get(run, "jitter", 0.0):
        return "a loop delay in seconds (latency, jitter)"
    if _get(run, "sample_jitter", 0.0):
        return "jittered sampling instants"
    if _get(run, "hold", 1) != 1:
        return "missed ticks (hold)"
    if type(run["model"]) not in (VesselModel, FossenModel):
        return f"a model of type {type(run['model']).__name__}"
    current = _get(run, "current", None)
    if current is not None and type(current) is not Current:
        return f"a current of type {type(current).__name__}"
    try:
        law_signature(run["controller"])
        disturbance_signature(_get(run, "disturbance", None) or NoDisturbance())
    except TypeError as exc:
        return str(exc)
    try:
        initial_state(run.get("eta0", (0, 0, 0)), run.get("nu0", (0, 0, 0)))
        positive("rate_hz", run.get("rate_hz", 100.0))
        positive("duration", run.get("duration", 40.0))
        loop_impairments(_get(run, "delay", 0), _get(run, "loss", 0.0), _get(run, "noise", None),
                         _get(run, "seed", 0))
        _run_options(_get(run, "on_divergence", "raise"), _get(run, "max_error", math.inf))
        if int(_get(run, "substeps", 10)) < 1:
            raise ValueError("substeps")
        if _get(run, "command_filter", None) is not None:
            positive("command_filter", run["command_filter"])
    except (ValueError, TypeError) as exc:       # ParameterError is a ValueError
        return f"its arguments ({exc})"
    return None


def batch_signature(run):
    """Return what the runs of one batch share: rate, substeps, model kind, current."""
    return (float(run.get("rate_hz", 100.0)), int(run.get("substeps", 10)),
            type(run["model"]).__name__, current_signature(run.get("current")))
