"""
The tuning rule applied to a vessel description, written as a controller parameters file.

:func:`tune_vessel` converts a vessel (:mod:`vessel_control.params.vessels`) and the loop's
timing to the units the law runs in (bis for an SI vessel under ``gains.scaling: bis``,
else the vessel's own) and calls :func:`~vessel_control.core.laws.tuning.tune_adaptive`;
:func:`tuning_document` writes the result as the ``adaptive_controller`` section of a
parameters file, with the inputs and the predicted margins in its comments. No rclpy.
"""

from dataclasses import dataclass
import math

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.scaling import BisScaling
from vessel_control.core.laws.tuning import tune_adaptive, Tuning
from vessel_control.core.validate import NON_NEGATIVE, positive, scalar

__all__ = ["PAPER_INTEGRAL_REACH", "PAPER_LAMBDA", "TUNING_SCALINGS", "VesselTuning",
           "tune_vessel", "tuning_document"]

#: ``--scaling``: auto is bis for an SI vessel and none for one already in bis units.
TUNING_SCALINGS = ("auto", "none", "bis")
#: The paper's Lambda, bis units: the rule keeps it where the loop carries it.
PAPER_LAMBDA = (1.0, 2.0, 2.0)
#: The paper's k_I (bis units): what the integral term carries when no capacity is given.
PAPER_INTEGRAL_REACH = (25.0, 25.0, 25.0)


@dataclass(frozen=True)
class VesselTuning:
    """A :class:`~vessel_control.core.laws.tuning.Tuning` and what it was made from."""

    tuning: Tuning
    vessel: object                  # VesselDescription
    scaling: object                 # BisScaling, or None (the law runs in the vessel's units)
    rate_hz: float
    delay: float                    # s
    lag: float                      # s
    capacity: tuple                 # N, N, N m (the vessel's units)
    time_unit: float                # s per unit of the law's time (1 unscaled)

    def seconds(self, value):
        """Return a time of the law's units in s."""
        return value * self.time_unit


def tune_vessel(vessel, rate_hz, delay=0.0, lag=0.0, capacity=None, scaling="auto",
                **options):
    """
    Tune controller O for ``vessel`` at ``rate_hz``, ``delay`` (s) and actuator ``lag`` (s).

    Parameters
    ----------
    vessel : VesselDescription
        The vessel (:func:`~vessel_control.params.vessels.load_vessel`).
    rate_hz : float
        Control rate (Hz), > 0.
    delay, lag : float
        Loop delay beyond the sample-and-hold and the actuators' time constant (s), >= 0.
    capacity : sequence of 3 float, optional
        Per-axis capacity (N, N, N m); the vessel's ``tau_max`` by default.
    scaling : {"auto", "none", "bis"}
        The law's units: bis (the vessel's length and mass; its time sqrt(L / g)), or the
        vessel's own; auto is bis for an SI vessel.
    **options
        The rule's options (:data:`~vessel_control.core.laws.tuning.TUNING_DEFAULTS`).

    Returns
    -------
    VesselTuning

    """
    rate_hz = positive("rate_hz", rate_hz)
    delay = scalar("delay", delay, NON_NEGATIVE)
    lag = scalar("lag", lag, NON_NEGATIVE)
    if scaling not in TUNING_SCALINGS:
        raise ParameterError(f"scaling must be one of {', '.join(TUNING_SCALINGS)}, got "
                             f"{scaling!r}")
    if scaling == "auto":
        scaling = "bis" if vessel.units == "SI" else "none"
    if scaling == "bis" and vessel.units != "SI":
        raise ParameterError(f"{vessel.name}: scaling bis needs a vessel in SI units, this "
                             f"one is in {vessel.units}")
    capacity = tuple(vessel.tau_max if capacity is None else capacity)
    if len(capacity) != 3 or not all(c > 0.0 for c in capacity):
        raise ParameterError(f"capacity must be three values > 0 (N, N, N m), got "
                             f"{list(capacity)}")
    # An Earth axis x or y meets the surge or the sway inertia as the heading turns: the
    # smaller of the two bounds both (the law's m_i must stay below twice the true one).
    inertia = [min(vessel.M[0][0], vessel.M[1][1])] * 2 + [vessel.M[2][2]]
    bis = None
    time_unit = 1.0
    law_capacity = list(capacity)
    lam_max = (math.inf,) * 3
    reach = None                  # the integral term carries up to the capacity
    if scaling == "bis":
        bis = BisScaling(vessel.length, vessel.mass)
        time_unit = bis.time
        inertia = [j / f for j, f in zip(inertia, (bis.mass, bis.mass, bis.mass * bis.length
                                                   ** 2))]
        law_capacity = [c / f for c, f in zip(capacity, bis.generalized_force)]
        lam_max = PAPER_LAMBDA
    elif vessel.units == "bis":
        lam_max = PAPER_LAMBDA
    if not all(math.isfinite(c) for c in law_capacity):
        if scaling != "bis" and vessel.units != "bis":
            raise ParameterError(f"{vessel.name}: give the vessel's capacity (--capacity X Y "
                                 f"N, or tau_max in its description): the integral term's "
                                 f"reach is sized from it")
        reach = PAPER_INTEGRAL_REACH
    # The least deceleration each Earth axis gets from the capacity: x and y meet surge
    # and sway as the heading turns. In the law's units.
    body = [c / vessel.M[i][i] for i, c in enumerate(capacity)]
    deceleration = [min(body[0], body[1])] * 2 + [body[2]]
    if bis is not None:
        deceleration = [a / unit for a, unit in zip(deceleration, bis.accelerations)]
    tuning = tune_adaptive(inertia, 1.0 / rate_hz / time_unit, delay / time_unit,
                           lag / time_unit, law_capacity, lam_max, reach, deceleration,
                           **options)
    return VesselTuning(tuning=tuning, vessel=vessel, scaling=bis, rate_hz=rate_hz,
                        delay=delay, lag=lag, capacity=capacity, time_unit=time_unit)


def _number(value):
    """Write a YAML double: a decimal point always (ROS types are strict), .inf."""
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    text = repr(float(value))
    return text if ("." in text or "e" in text or "n" in text) else text + ".0"


def _seconds(result, value):
    """Return a time of the law's units in s, to 12 digits (0.5, not 0.5000000000000001)."""
    return float(f"{result.seconds(value):.12g}")


def _rates(values, result):
    return ", ".join(f"{v / result.time_unit:.3g}" for v in values)


def _times(values, result):
    return ", ".join(f"{result.seconds(v):.3g}" for v in values)


def _degrees(values):
    return ", ".join(f"{math.degrees(v):.1f}" for v in values)


def _numbers(values):
    return "[" + ", ".join(_number(v) for v in values) + "]"


def tuning_document(result, mode="realtime", command=None):
    """
    Write the ``adaptive_controller`` section of a parameters file for ``result``.

    Parameters
    ----------
    result : VesselTuning
        What :func:`tune_vessel` gave.
    mode : {"realtime", "lockstep"}
        The controller's mode (``use_sim_time`` follows it).
    command : str, optional
        The command line that made the file, written into its first comment.

    """
    t, g = result.tuning, result.tuning.gains
    unit = "bis" if result.scaling is not None else result.vessel.units
    lead = (f" (compensated to {_seconds(result, g['compensated_lag']):g} s by the law's lead)"
            if g["actuator_lag"] > 0.0 else "")
    lines = [
        f"# Controller O tuned for {result.vessel.name} by the rule of docs/tuning.md"
        + (f": {command}" if command else ""),
        f"#   rate {result.rate_hz:g} Hz, loop delay {result.delay:g} s, actuator lag "
        f"{result.lag:g} s{lead}, capacity {_numbers(result.capacity)} (N, N, N m)",
        f"# Predicted, per axis x, y, psi (docs/tuning.md): near the reference crossover "
        f"{_rates(t.margins.crossover, result)} rad/s,",
        f"#   phase margin {_degrees(t.margins.phase_margin)} deg, delay margin "
        f"{_times(t.margins.delay_margin, result)} s beyond the {result.delay:g} s designed for;",
        f"#   far from it (large errors) phase margin {_degrees(t.margins.far_phase_margin)} "
        f"deg; integral zero {t.integral_zero / result.time_unit:.3g} rad/s"
        + (f"; disturbance observer's filter {_seconds(result, g['observer_time']):.3g} s."
           if g["observer_time"] > 0.0 else "."),
        "# nominal_inertia / (control period) caps the law's gain per axis: it is the bandwidth",
        "# cap the rule sets, not the vessel's inertia (model_inertia is). Lower gains are",
        "# safer; raising the rate, or shortening the delay or the lag, allows higher ones.",
        "adaptive_controller:",
        "  ros__parameters:",
        f"    use_sim_time: {'true' if mode == 'lockstep' else 'false'}",
        f"    mode: {mode}",
        "    law: adaptive",
        f"    rate_hz: {_number(result.rate_hz)}",
        f"    tau_max: {_numbers(result.capacity)}   # N, N, N m: the capacity",
        "    gains:",
    ]
    if result.scaling is not None:
        lines += [
            "      scaling: bis              # the law runs in the vessel's bis units",
            f"      length: {_number(result.vessel.length)}        # L (m)",
            f"      mass: {_number(result.vessel.mass)}          # m (kg)",
        ]
    lines += [
        f"      k_p: {_number(g['k_p'][0])}         # replaced per axis by k_p_axes",
        f"      k_p_axes: {_numbers(g['k_p'])}",
        f"      k_i: {_number(g['k_i'][0])}          # what the integral term carries",
        f"      k_i_axes: {_numbers(g['k_i'])}",
        f"      integral_knee: {_number(g['integral_knee'][0])}",
        f"      integral_knee_axes: {_numbers(g['integral_knee'])}",
        f"      kappa: {_number(g['kappa'])}",
        "      rho: 1.0",
        f"      lam: {_numbers(g['lam'])}",
        "      beta: [0.01, 0.01, 0.01]",
        f"      k_hat0: {_numbers(g['k_hat0'])}",
        f"      k_hat_max: {_number(g['k_hat_max'])}",
        f"      z_max: {_number(g['z_max'][0])}",
        f"      z_max_axes: {_numbers(g['z_max'])}",
        "      discretization: implicit",
        f"      nominal_inertia: {_numbers(g['nominal_inertia'])}   # {unit}: the bandwidth cap",
        f"      model_inertia: {_numbers(g['model_inertia'])}   # {unit}: the vessel's",
        f"      loop_delay: {_number(result.delay)}        # s (the prediction over the delay)",
        f"      actuator_lag: {_number(_seconds(result, g['actuator_lag']))}      # s: T_a, "
        "compensated by the lead (0: none)",
        f"      compensated_lag: {_number(_seconds(result, g['compensated_lag']))}   # s: T_r, "
        "the lag the lead leaves",
        f"      braking: {_numbers(g['braking'])}   # {unit}: the surface's deceleration",
        f"      predict_sample: {'true' if g['predict_sample'] else 'false'}    # s and the "
        "heading one period on",
        f"      observer_time: {_number(_seconds(result, g['observer_time']))}     # s: the "
        "disturbance observer's filter (0: none)",
    ]
    return "\n".join(lines) + "\n"
