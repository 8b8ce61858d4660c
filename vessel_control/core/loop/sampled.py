"""
Closed-loop simulation of the vessel with a controller, offline (no ROS).

Two modes:

* :func:`simulate_sampled`: the controller runs at ``rate_hz`` and its command is
  held between samples (zero-order hold), as in a ROS node. The plant between
  samples is integrated with fixed-step RK4 (``integrator="rk4"``, ``substeps``
  steps per period) or with scipy's ``solve_ivp`` (``integrator="accurate"``).
* :func:`vessel_control.core.loop.continuous.simulate_continuous`: the continuous-time law and
  the plant as one ODE, integrated with a stiff variable-step method (Radau by default);
  the reference against which the sampled forms are judged.
"""

import collections
from dataclasses import dataclass, field
import heapq
import itertools
import math
import time

import numpy as np

from vessel_control.core.disturbances import NoDisturbance
from vessel_control.core.errors import ParameterError
from vessel_control.core.filters import LowPassFilter
from vessel_control.core.link import impairment_draws, loop_impairments, loop_stream
from vessel_control.core.loop.actuated import ActuatedPlant
from vessel_control.core.loop.collector import collector_paused
from vessel_control.core.validate import as_vector, NON_NEGATIVE, positive, scalar
from vessel_control.core.vessel.integration import integrate_plant, INTEGRATORS, plant_stepper
from vessel_control.core.vessel.model import wrap_angle

__all__ = ["DIVERGENCE", "SimulationResult", "initial_state", "simulate_sampled"]

#: What :func:`simulate_sampled` does when the run diverges.
DIVERGENCE = ("raise", "stop")


@dataclass
class SimulationResult:
    """
    Time histories of a closed-loop run, each row one instant of ``t``.

    For sampled runs the rows are the control samples and ``tau`` is the command
    held from that sample to the next; for continuous runs the rows are the
    output grid. Arrays are (N, 3) unless noted.
    """

    t: np.ndarray                  # (N,) s
    eta: np.ndarray                # Earth-frame pose
    nu: np.ndarray                 # body-frame velocity
    eta_d: np.ndarray
    eta_d_dot: np.ndarray
    e: np.ndarray                  # tracking error, yaw wrapped
    e_dot: np.ndarray
    s: np.ndarray
    z: np.ndarray
    k_hat: np.ndarray
    tau: np.ndarray                # body-frame command
    disturbance: np.ndarray        # body-frame d_E at the sample
    label: str = ""
    rate_hz: float = math.nan      # nan for continuous runs
    wall_time: float = math.nan    # s spent computing
    info: dict = field(default_factory=dict)

    def as_dict(self):
        """Plain lists, for JSON."""
        out = {key: getattr(self, key).tolist() for key in
               ("t", "eta", "nu", "eta_d", "eta_d_dot", "e", "e_dot", "s", "z", "k_hat", "tau",
                "disturbance")}
        out.update(label=self.label, rate_hz=self.rate_hz)
        return out


def initial_state(eta0, nu0):
    """Return ``[eta0, nu0]`` as one checked state vector (6,)."""
    return np.concatenate([as_vector("eta0", eta0), as_vector("nu0", nu0)])


def _run_options(on_divergence, max_error):
    """Check what a run does on divergence; return ``(on_divergence, max_error)``."""
    if on_divergence not in DIVERGENCE:
        raise ParameterError(f"on_divergence must be one of {DIVERGENCE}, got {on_divergence!r}")
    max_error = float(max_error)
    if not max_error > 0.0:
        raise ParameterError(f"max_error must be > 0, got {max_error}")
    return on_divergence, max_error


#: Arrival instants this close to a sample (s) count as at the sample: a latency of whole
#: periods then splits no integration interval.
_SAMPLE_SNAP = 1e-9


@collector_paused
def simulate_sampled(controller, trajectory, model, disturbance=None, eta0=(0, 0, 0),
                     nu0=(0, 0, 0), duration=40.0, rate_hz=100.0, integrator="rk4",
                     substeps=10, command_filter=None, label="", progress=None, delay=0,
                     loss=0.0, noise=None, seed=0, on_divergence="raise", max_error=math.inf,
                     hold=1, latency=0.0, jitter=0.0, sample_jitter=0.0, current=None,
                     actuator=None, achieved_feedback=False):
    """
    Run the loop with the controller sampled at ``rate_hz`` and its command held.

    Parameters
    ----------
    controller : AdaptiveController or LinearizingController
        Its ``dt`` is set to ``1 / rate_hz`` and its state reset.
    trajectory : Trajectory
        The reference, sampled at each control instant.
    model : VesselModel or FossenModel
        The true plant.
    disturbance : Disturbance, optional
        Acting on the plant (none by default); reset before the run.
    eta0, nu0 : array_like, shape (3,)
        Initial pose (Earth) and velocity (body).
    duration : float
        Simulated time (s).
    rate_hz : float
        Control rate (Hz).
    integrator : {"rk4", "accurate"}
        Plant integration between samples.
    substeps : int
        RK4 steps per control period.
    command_filter : float, optional
        Time constant T of G(s) = 1/(T s + 1) put on the command in the loop.
    label : str
        Label of the result.
    progress : callable, optional
        Called as ``progress(fraction)`` now and then.
    delay : int
        Loop delay d in whole control periods, >= 0: the command computed from the
        odometry of sample k acts on the plant from sample k + d to k + d + 1. Before the
        first command arrives (k < d) the plant gets zero.
    loss : float
        Probability in [0, 1) that the command due at a sample is lost; the plant then
        holds the one it applied before. The controller does not know.
    noise : array_like, shape (6,), optional
        Standard deviations of white Gaussian odometry noise on
        ``[x, y, psi, u, v, r]`` (m, m, rad, m/s, m/s, rad/s): the controller sees the
        true state plus the noise.
    seed : int
        Seed of the loss, noise and jitter draws
        (:func:`~vessel_control.core.link.impairment_draws`).
    on_divergence : {"raise", "stop"}
        When the plant state becomes non-finite, or the position error exceeds
        ``max_error``: raise ``FloatingPointError`` (as before), or stop and return the
        run up to the last good sample, with ``info["diverged_at"]`` (s) and
        ``info["message"]``.
    max_error : float
        Position error ``||(e_x, e_y)||`` (m) taken for divergence; inf for none.
    hold : int
        The controller steps at every ``hold``-th sample only (missed ticks), >= 1; its
        command is held in between. Each step is given the sample's time, so the law
        sees how long it has been since its last step.
    latency, jitter : float
        The loop delay in seconds instead of whole periods (not with ``delay``): the
        command computed at sample k arrives at ``t_k + latency + u_k jitter``, ``u_k``
        uniform on [0, 1) and seeded, and acts from that instant (the plant's integration
        is split there) until the next one arrives. With jitter a command can overtake
        the one before it; the plant applies each as it arrives. ``loss`` loses commands
        before they arrive.
    sample_jitter : float
        The instants at which the odometry is sampled and the controller steps deviate
        from the grid ``k h`` by a seeded draw uniform on ``[-sample_jitter,
        sample_jitter]`` (s, below ``h / 2``; none for the first), as a realtime plant's
        timer does; the plant is integrated between the actual instants and the
        controller is given them as stamps.
    current : Current, optional
        The water's velocity (:class:`~vessel_control.core.vessel.current.Current`),
        entering the plant through the relative velocity nu_r = nu - nu_c, as the plant
        node applies it; None for still water. Reset before the run.
    actuator : ThrusterActuator, optional
        Thrusters between the command and the plant
        (:mod:`vessel_control.core.loop.actuated`): each sample's command is allocated
        (``dt = h``) and the period integrated over ``substeps`` sub-intervals, each with
        the wrench the thrusters deliver once advanced over it. Not with ``latency`` or
        ``jitter``. Reset before the run.
    achieved_feedback : bool
        With an actuator: after each allocation the controller is told the wrench it
        achieves and the command it answers (``controller.achieved``, controller O's
        anti-windup), as the controller node is by the allocator's ``achieved_wrench``.

    Returns
    -------
    SimulationResult
        ``tau`` is the command the plant applied from each sample to the next. With a
        delay or losses, ``info["tau_computed"]`` (N, 3) holds what the controller
        computed at each sample; with noise, ``e`` and ``e_dot`` are the true errors
        and ``info["e_measured"]``, ``info["e_dot_measured"]`` those the controller saw.
        With an actuator, ``tau`` is the wrench the vessel got (its mean over the period
        from the sample; at the last sample, the wrench then) and ``info`` holds
        ``tau_commanded`` (N, 3), the command the thrusters were given, and per thruster
        at the end of each period ``thruster_speeds`` (RPM), ``thruster_thrusts`` (N),
        ``thruster_angles`` (rad) and ``thruster_at_limit`` (bool, at a limit during the
        period or in its allocation), each (N, n).

    """
    rate_hz = positive("rate_hz", rate_hz)
    duration = positive("duration", duration)
    if int(substeps) < 1:
        raise ParameterError(f"substeps must be >= 1, got {substeps}")
    if integrator not in INTEGRATORS:
        raise ParameterError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    # The link's impairments, checked by the link (core.link).
    delay, loss, noise, seed, latency, jitter = loop_impairments(delay, loss, noise, seed,
                                                                 latency, jitter)
    on_divergence, max_error = _run_options(on_divergence, max_error)
    if isinstance(hold, bool) or int(hold) != hold or int(hold) < 1:
        raise ParameterError(f"hold must be a whole number of samples >= 1, got {hold}")
    hold = int(hold)
    disturbance = disturbance if disturbance is not None else NoDisturbance()
    disturbance.reset()
    if current is not None:
        current.reset()
    if actuator is not None and (latency > 0.0 or jitter > 0.0):
        raise ParameterError("actuator: a loop with thrusters takes its delay in whole periods "
                             f"(delay), not latency = {latency:g} s or jitter = {jitter:g} s")
    h = 1.0 / rate_hz
    thrusters = None if actuator is None else ActuatedPlant(actuator, h, substeps)
    controller.dt = h
    controller.reset()
    lowpass = None if command_filter is None else LowPassFilter(command_filter, h)
    steps = int(round(duration * rate_hz))
    state = tuple(initial_state(eta0, nu0).tolist())
    sample_jitter = scalar("sample_jitter", sample_jitter, NON_NEGATIVE)
    if sample_jitter >= 0.5 * h:
        raise ParameterError(f"sample_jitter must be below half a period ({0.5 * h:g} s), got "
                             f"{sample_jitter:g}")
    timed = latency > 0.0 or jitter > 0.0
    draws = impairment_draws(seed, steps + 1, loss, noise, jitter)
    lost, errors = draws[0], draws[1]
    extra = draws[2] if jitter > 0.0 else None
    impaired = delay > 0 or lost is not None or timed
    arrivals = []                       # timed: heap of (arrival instant, sample, command)
    # The sampling instants: the grid (k h, integrated to k h + h as always), or jittered.
    instants = None
    if sample_jitter > 0.0:
        offsets_seq = loop_stream(seed, "sample_jitter")
        instants = (np.arange(steps + 2) * h)
        instants[1:] += np.random.default_rng(offsets_seq).uniform(
            -sample_jitter, sample_jitter, steps + 1)
        instants = instants.tolist()
    pending = collections.deque()
    applied = (0.0, 0.0, 0.0)
    computed, measured = [], []
    keys = ("eta", "nu", "eta_d", "eta_d_dot", "e", "e_dot", "s", "z", "k_hat", "tau",
            "disturbance")
    records = []
    report_every = max(1, steps // 20)
    diverged = None
    check_error = math.isfinite(max_error)
    # The plant's RK4 with its constants bound once for the run (the same floats).
    stepper = plant_stepper(model, disturbance, current) if integrator == "rk4" else None
    started = time.perf_counter()
    # Plain tuples in the loop; numpy's per-call cost would dominate on 3-vectors.
    for k in range(steps + 1):
        if instants is None:
            t = k * h
            t_next = t + h
        else:
            t, t_next = instants[k], instants[k + 1]
        if not all(map(math.isfinite, state)):
            diverged = f"plant state became non-finite at t = {t:.3f} s"
        eta, nu = state[0:3], state[3:6]
        eta_d, eta_d_dot, eta_d_ddot = trajectory.sample_values(t)
        if diverged is None and check_error and math.hypot(
                eta[0] - eta_d[0], eta[1] - eta_d[1]) > max_error:
            diverged = f"position error exceeded {max_error:g} m at t = {t:.3f} s"
        if diverged is not None:
            if on_divergence == "raise" or k == 0:
                raise FloatingPointError(diverged)
            break
        if errors is None:
            seen_eta, seen_nu = eta, nu
        else:
            n = errors[k].tolist()
            seen_eta = (eta[0] + n[0], eta[1] + n[1], eta[2] + n[2])
            seen_nu = (nu[0] + n[3], nu[1] + n[4], nu[2] + n[5])
        if k % hold == 0:
            tau, _, e, e_dot, s, z, k_hat, _ = controller.step_values(
                seen_eta, seen_nu, eta_d, eta_d_dot, eta_d_ddot, stamp=t)
            last_step = tau, s, z, k_hat
        else:
            # A missed tick: the command, surface and states of the last step stand.
            tau, s, z, k_hat = last_step
            e, e_dot = _true_errors(seen_eta, seen_nu, eta_d, eta_d_dot)
        if lowpass is not None:
            tau = tuple(lowpass(tau).tolist())
        if errors is not None:
            measured.append((e, e_dot))
            e, e_dot = _true_errors(eta, nu, eta_d, eta_d_dot)
        if timed:
            computed.append(tau)
            if lost is None or not lost[k]:
                arrival = t + latency + (0.0 if extra is None else float(extra[k]))
                heapq.heappush(arrivals, (arrival, k, tau))
            while arrivals and arrivals[0][0] <= t + _SAMPLE_SNAP:
                applied = heapq.heappop(arrivals)[2]
            tau = applied
        elif impaired:
            computed.append(tau)
            pending.append(tau)
            due = pending.popleft() if len(pending) > delay else None
            if due is not None and (lost is None or not lost[k]):
                applied = due
            tau = applied
        if thrusters is not None:
            allocation = thrusters.command(tau)
            if achieved_feedback and hasattr(controller, "achieved"):
                controller.achieved(tuple(allocation.wrench.tolist()), tau)
        records.append((eta, nu, eta_d, eta_d_dot, e, e_dot, s, z, k_hat, tau,
                        disturbance.body_force_values(t, eta, nu)))
        if thrusters is not None:
            # The thrusters' wrench, sub-interval by sub-interval; the row gets what it was.
            if k < steps:
                state, applied_wrench = thrusters.integrate(
                    lambda x, w, a, b: _integrate_values(model, disturbance, x, w, a, b,
                                                         integrator, 1, b - a, current,
                                                         stepper),
                    state, t, t_next)
            else:
                applied_wrench = thrusters.instant()
            records[-1] = records[-1][:9] + (applied_wrench,) + records[-1][10:]
        elif k < steps:
            start = t
            # timed: the commands arriving inside the period split its integration
            while timed and arrivals and arrivals[0][0] < t_next - _SAMPLE_SNAP:
                arrival, _, command = heapq.heappop(arrivals)
                state = _integrate_values(model, disturbance, state, applied, start, arrival,
                                          integrator, substeps, h, current, stepper)
                start, applied = arrival, command
            if timed:
                tau = applied
            state = _integrate_values(model, disturbance, state, tau, start, t_next,
                                      integrator, substeps, h, current, stepper)
        if progress is not None and k % report_every == 0:
            progress(k / steps)
    wall = time.perf_counter() - started
    table = _table(records)                         # (N, 11, 3)
    rows = {key: table[:, i, :] for i, key in enumerate(keys)}
    info = {}
    if impaired:
        info["tau_computed"] = np.array(computed)
    if errors is not None:
        info["e_measured"] = np.array([m[0] for m in measured])
        info["e_dot_measured"] = np.array([m[1] for m in measured])
    if thrusters is not None:
        info.update(thrusters.info())
    if diverged is not None:
        info.update(diverged_at=len(records) * h if instants is None else
                    instants[len(records)], message=diverged)
    times = np.arange(len(records)) * h if instants is None else np.array(
        instants[:len(records)])
    return SimulationResult(t=times, label=label, rate_hz=rate_hz,
                            wall_time=wall, info=info, **rows)


def _table(records):
    """
    Return ``records`` (rows of 11 triples of floats) as ``np.array(records)`` would.

    Built from one flat iterator: half the time for nested tuples (5 of a 60 s run's 65 ms).
    """
    flat = np.fromiter(itertools.chain.from_iterable(itertools.chain.from_iterable(records)),
                       dtype=float)
    if flat.size != 33 * len(records):
        return np.array(records)            # not 11 triples each: numpy says what is wrong
    return flat.reshape(len(records), 11, 3)


def _integrate_values(model, disturbance, state, tau, t0, t1, integrator, substeps, h,
                      current=None, stepper=None):
    """
    Advance the state tuple from ``t0`` to ``t1`` with ``tau`` held (RK4: substeps per h).

    ``stepper``: the run's :func:`plant_stepper` of the same model, disturbance and
    current (built once), else one is made for this call.
    """
    if t1 <= t0:
        return state
    if integrator == "rk4":
        count = int(substeps) if t1 - t0 > h - _SAMPLE_SNAP else \
            max(1, math.ceil(int(substeps) * (t1 - t0) / h - 1e-9))
        advance = stepper or plant_stepper(model, disturbance, current)
        return advance(state, tau, t0, t1, count)
    return tuple(integrate_plant(model, disturbance, np.array(state), tau, t0, t1,
                                 integrator, current=current).tolist())


def _true_errors(eta, nu, eta_d, eta_d_dot):
    """``(e, e_dot)`` of (19) from the true state, as tuples (the law's own arithmetic)."""
    x, y, psi = eta
    u, v, r = nu
    c, s = math.cos(psi), math.sin(psi)
    xd, yd, psid = (float(a) for a in eta_d)
    dxd, dyd, dpsid = (float(a) for a in eta_d_dot)
    return ((x - xd, y - yd, wrap_angle(psi - psid)),
            (c * u - s * v - dxd, s * u + c * v - dyd, r - dpsid))
