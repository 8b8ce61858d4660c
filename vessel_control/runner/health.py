"""
Whether a run's numbers can be trusted: the ``health`` section of ``metrics.json``.

A run can complete and still be wrong: the plant may have stopped on a non-finite state,
the controller dropped messages or sent zero wrenches, steps may be missing, or the state
left the bounds the controller takes for faults. :func:`run_health` counts these and names
each problem; ``vessel_control run`` exits non-zero when there is one.
"""

import numpy as np

__all__ = ["MIN_STEP_SHARE", "run_health"]

#: A run with fewer control steps than this share of those its duration asks is unhealthy.
MIN_STEP_SHARE = 0.95


def run_health(result, plant_running, plant_finite, dropped, zero_wrenches, expected_steps,
               limits):
    """
    Judge whether a run's numbers can be trusted: counts, and the problems among them.

    Parameters
    ----------
    result : SimulationResult
        The run's rows.
    plant_running, plant_finite : bool
        Whether the plant was still stepping at the end, and its state finite.
    dropped : int
        Messages the nodes dropped for non-finite or out-of-bound values.
    zero_wrenches : int
        Cycles the controller answered with a zero wrench (stale or missing input).
    expected_steps : int
        The control steps the duration asks for.
    limits : InputLimits
        The controller's bounds on positions and velocities.

    Returns
    -------
    dict
        ``steps``, ``expected_steps``, ``step_share``, ``dropped_messages``,
        ``zero_wrench_cycles``, ``plant_running``, ``plant_finite``, ``state_within_limits``
        and ``problems``, a list of sentences (empty for a healthy run).

    """
    steps = max(len(result.t) - 1, 0)
    eta_dot = np.abs(np.asarray(result.e_dot) + np.asarray(result.eta_d_dot))
    within = bool(np.all(np.isfinite(result.eta)) and np.all(np.isfinite(result.nu))
                  and np.all(np.abs(result.eta[:, 0:2]) <= limits.position)
                  and np.all(np.abs(result.nu) <= limits.velocity)
                  and np.all(eta_dot[np.isfinite(eta_dot)] <= limits.velocity))
    share = steps / expected_steps if expected_steps else 1.0
    problems = []
    if not plant_running or not plant_finite:
        problems.append("the plant stopped on a non-finite state")
    if dropped:
        problems.append(f"{dropped} message(s) were dropped for non-finite or out-of-bound "
                        f"values")
    if zero_wrenches:
        problems.append(f"{zero_wrenches} zero wrench(es) were sent for stale or missing input")
    if share < MIN_STEP_SHARE:
        problems.append(f"only {steps} of the {expected_steps} control steps happened "
                        f"({100 * share:.0f} %, fewer than {100 * MIN_STEP_SHARE:.0f} %)")
    if not within:
        problems.append("the state left the input limits (input_limits.position, .velocity)")
    return {"steps": steps, "expected_steps": expected_steps, "step_share": share,
            "dropped_messages": dropped, "zero_wrench_cycles": zero_wrenches,
            "plant_running": plant_running, "plant_finite": plant_finite,
            "state_within_limits": within, "problems": problems}
