"""
:func:`simulate_batch`: many runs of the sampled loop advanced together, as arrays.

Each run is given as the keyword arguments of
:func:`~vessel_control.core.loop.sampled.simulate_sampled`. The runs that share a time grid
(rate and RK4 substeps), a model kind and a current form a batch: their states are one
(6, n) array, the laws of each form one group (:mod:`~vessel_control.core.batch.laws`),
the disturbances and references are evaluated for all at once, and a loop of whole periods
(delay), lost commands, odometry noise and the command's first-order lag each act on the
runs that have them. A run that diverges or ends leaves the arrays at once; the others go
on. Every run gets the result its scalar run gets, row for row (test_batch.py checks it to
1e-9 over a mixed set); what the batch does not compute is sent to the scalar loop, and
:func:`~vessel_control.core.batch.route.scalar_reason` says why.
"""

import math
import time

import numpy as np

from vessel_control.core.batch.disturbances import BatchDisturbance
from vessel_control.core.batch.laws import BatchLaws, wrap_angles
from vessel_control.core.batch.plant import BatchPlant
from vessel_control.core.batch.route import batch_signature, scalar_reason
from vessel_control.core.disturbances import NoDisturbance
from vessel_control.core.filters import LowPassFilter
from vessel_control.core.link import impairment_draws, loop_impairments
from vessel_control.core.loop.sampled import (_run_options, initial_state, simulate_sampled,
                                              SimulationResult)

__all__ = ["ALL_RECORDS", "simulate_batch"]

#: The time histories of a :class:`SimulationResult`, all recorded by default.
ALL_RECORDS = ("eta", "nu", "eta_d", "eta_d_dot", "e", "e_dot", "s", "z", "k_hat", "tau",
               "disturbance")
#: Position errors this close to ``max_error`` (relative) are measured again with
#: ``math.hypot``, the scalar loop's, whose last bit may differ from numpy's.
_HYPOT_MARGIN = 1e-12


def simulate_batch(runs, record=ALL_RECORDS, progress=None):
    """
    Run many sampled loops together; return each one's result, in order.

    Parameters
    ----------
    runs : sequence of dict
        Each the keyword arguments of
        :func:`~vessel_control.core.loop.sampled.simulate_sampled`.
    record : sequence of str
        The histories to keep (:data:`ALL_RECORDS`); the others are None in the results.
        The sweep keeps ``e``, ``e_dot`` and ``tau``, what its metrics read.
    progress : callable, optional
        Called as ``progress(done)`` now and then, ``done`` the share of the runs' steps
        taken, in [0, 1].

    Returns
    -------
    list
        Per run, its :class:`SimulationResult` (``info["path"]`` "batch", or "scalar: "
        and the reason), or the exception the scalar loop raises for it (a divergence at
        the first sample, a bad argument).

    """
    out = [None] * len(runs)
    batches = {}
    for i, run in enumerate(runs):
        reason = scalar_reason(run)
        if reason is None:
            batches.setdefault(batch_signature(run), []).append(i)
        else:
            out[i] = _scalar(run, f"scalar: {reason}")
    total = sum(len(v) for v in batches.values()) or 1
    done = 0
    for members in batches.values():
        def share(fraction, base=done, size=len(members)):
            if progress is not None:
                progress((base + fraction * size) / total)
        try:
            results = _Batch([runs[i] for i in members], record).run(share)
        except Exception as exc:  # noqa: BLE001 - what the batch cannot take, the scalar loop
            results = [_Failed(f"scalar: the batch failed ({type(exc).__name__}: {exc})")
                       ] * len(members)
        for i, result in zip(members, results):
            if result is None:
                result = _Failed("scalar: replayed, its state became non-finite")
            out[i] = _scalar(runs[i], result.path) if isinstance(result, _Failed) else result
        done += len(members)
    return out


class _Failed:
    """A run the batch hands back to the scalar loop, and why."""

    def __init__(self, path):
        self.path = path


def _scalar(run, path):
    try:
        result = simulate_sampled(**run)
    except Exception as exc:  # noqa: BLE001 - the caller gets what the scalar loop raises
        return exc
    result.info["path"] = path
    return result


class _Subset:
    """Arrays of the runs that have a feature: their positions and per-run columns."""

    def __init__(self, mask, **arrays):
        self.index = np.flatnonzero(mask)
        self.arrays = arrays

    def __getattr__(self, name):
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None

    def put(self, name, value):
        self.arrays[name] = value

    def take(self, keep, position):
        local = keep[self.index]
        self.index = position[self.index[local]]
        self.arrays = {k: v[..., local] for k, v in self.arrays.items()}


class _Batch:
    """One batch of runs on one time grid."""

    def __init__(self, runs, record):
        first = runs[0]
        self.runs, self.record = runs, tuple(record)
        self.h = h = 1.0 / float(first.get("rate_hz", 100.0))
        self.substeps = int(first.get("substeps", 10))
        rate = float(first.get("rate_hz", 100.0))
        self.steps = np.array([int(round(float(r.get("duration", 40.0)) * rate)) for r in runs])
        self.K = K = int(self.steps.max()) + 1
        n = len(runs)
        self.x = np.array([initial_state(r.get("eta0", (0, 0, 0)), r.get("nu0", (0, 0, 0)))
                           for r in runs]).T.copy()
        for r in runs:
            r["controller"].dt = h
            r["controller"].reset()
        self.laws = BatchLaws([r["controller"] for r in runs])
        self.plant = BatchPlant([r["model"] for r in runs], first.get("current"))
        self.disturbance = BatchDisturbance([r.get("disturbance") or NoDisturbance()
                                             for r in runs], K * h)
        trajectories = {}
        self.traj = np.array([trajectories.setdefault(id(r["trajectory"]), len(trajectories))
                              for r in runs])
        objects = {id(r["trajectory"]): r["trajectory"] for r in runs}
        tables = []
        for key in trajectories:
            samples = [objects[key].sample(k * h) for k in range(K)]
            tables.append(np.array([np.concatenate(s) for s in samples]))    # (K, 9)
        self.reference = np.array(tables).transpose(1, 2, 0).copy()          # (K, 9, G)
        links = [loop_impairments(r.get("delay", 0), r.get("loss", 0.0), r.get("noise"),
                                  r.get("seed", 0)) for r in runs]
        options = [_run_options(r.get("on_divergence", "raise"), r.get("max_error", math.inf))
                   for r in runs]
        self.raises = np.array([o[0] == "raise" for o in options])
        self.max_error = np.array([o[1] for o in options])
        draws = [impairment_draws(link[3], s + 1, link[1], link[2])
                 for link, s in zip(links, self.steps)]
        noisy = np.array([d[1] is not None for d in draws])
        errors = np.zeros((K, 6, int(noisy.sum())))
        for j, i in enumerate(np.flatnonzero(noisy)):
            errors[:len(draws[i][1]), :, j] = draws[i][1]
        self.noise = _Subset(noisy, errors=errors)
        impaired = np.array([link[0] > 0 or d[0] is not None for link, d in zip(links, draws)])
        delays = np.array([links[i][0] for i in np.flatnonzero(impaired)], dtype=int)
        lost = np.zeros((K, len(delays)), dtype=bool)
        for j, i in enumerate(np.flatnonzero(impaired)):
            if draws[i][0] is not None:
                lost[:len(draws[i][0]), j] = draws[i][0]
        self.ring = int(delays.max()) + 1 if len(delays) else 1
        self.link = _Subset(impaired, delay=delays, lost=lost,
                            history=np.zeros((self.ring, 3, len(delays))),
                            applied=np.zeros((3, len(delays))))
        lags = [r.get("command_filter") for r in runs]
        lagged = np.array([lag is not None for lag in lags])
        self.lag = _Subset(lagged, a=np.array([LowPassFilter(lag, h)._a for lag in lags
                                               if lag is not None]),
                           value=np.zeros((3, int(lagged.sum()))))
        self.ids = np.arange(n)
        # The link's and the noise's own histories only with every history (the tests').
        self.extras = set(ALL_RECORDS) <= set(self.record)
        keys = set(self.record) | ({"tau_computed", "e_measured", "e_dot_measured"}
                                   if self.extras else set())
        self.rows = {key: np.zeros((K, 3, n)) for key in keys}
        self.impaired, self.noisy = impaired, noisy
        self.results = [None] * n
        self.replay = np.zeros(n, dtype=bool)

    # --- the end of a run --------------------------------------------------------------
    def _finish(self, which, count, message=None):
        """Close the runs at positions ``which`` with ``count`` rows each."""
        for position in which:
            i = int(self.ids[position])
            if message is not None and (count == 0 or self.raises[position]):
                self.results[i] = FloatingPointError(message(position))
                continue
            run = self.runs[i]
            rows = {key: (self.rows[key][:count, :, i].copy() if key in self.record else None)
                    for key in ALL_RECORDS}
            info = {"path": "batch"}
            if self.impaired[i] and self.extras:
                info["tau_computed"] = self.rows["tau_computed"][:count, :, i].copy()
            if self.noisy[i] and self.extras:
                info["e_measured"] = self.rows["e_measured"][:count, :, i].copy()
                info["e_dot_measured"] = self.rows["e_dot_measured"][:count, :, i].copy()
            if message is not None:
                info.update(diverged_at=count * self.h, message=message(position))
            self.results[i] = SimulationResult(
                t=np.arange(count) * self.h, label=run.get("label", ""),
                rate_hz=float(run.get("rate_hz", 100.0)), info=info, **rows)

    def _take(self, keep):
        """Keep the runs at the positions where ``keep`` is true."""
        position = np.cumsum(keep) - 1
        self.x, self.ids, self.traj = self.x[:, keep], self.ids[keep], self.traj[keep]
        self.steps, self.max_error = self.steps[keep], self.max_error[keep]
        self.raises = self.raises[keep]
        self.laws.take(keep)
        self.plant.take(keep)
        self.disturbance.take(keep)
        for subset in (self.noise, self.link, self.lag):
            subset.take(keep, position)

    def _write(self, key, k, value):
        if key in self.rows:
            self.rows[key][k][:, self.ids] = value

    # --- the loop ------------------------------------------------------------------------
    def run(self, progress=None):
        started = time.perf_counter()
        with np.errstate(all="ignore"):
            self._loop(progress)
        wall = (time.perf_counter() - started) / len(self.runs)
        for i, result in enumerate(self.results):
            if isinstance(result, SimulationResult):
                result.wall_time = wall
            elif self.replay[i]:
                self.results[i] = None
        return self.results

    def _loop(self, progress):
        h, every = self.h, max(1, self.K // 50)
        for k in range(self.K):
            if not len(self.ids):
                break
            t = k * h
            self._check(k, t)
            if not len(self.ids):
                break
            ref = self.reference[k][:, self.traj]
            eta_d, eta_d_dot, eta_d_ddot = ref[0:3], ref[3:6], ref[6:9]
            x = self.x
            seen = x
            if len(self.noise.index):
                seen = x.copy()
                seen[:, self.noise.index] += self.noise.errors[k]
            tau, e, e_dot, s, z, k_hat = self.laws.step(seen[0:3], seen[3:6], eta_d,
                                                        eta_d_dot, eta_d_ddot)
            if len(self.lag.index):
                lag = self.lag
                value = lag.a * lag.value + (1.0 - lag.a) * tau[:, lag.index]
                lag.put("value", value)
                tau[:, lag.index] = value
            if len(self.noise.index):
                self._write("e_measured", k, e)
                self._write("e_dot_measured", k, e_dot)
                idx = self.noise.index
                e[:, idx], e_dot[:, idx] = _true_errors(x[:, idx], eta_d[:, idx],
                                                        eta_d_dot[:, idx])
            if len(self.link.index):
                tau = self._link(k, tau)
            for key, value in (("eta", x[0:3]), ("nu", x[3:6]), ("eta_d", eta_d),
                               ("eta_d_dot", eta_d_dot), ("e", e), ("e_dot", e_dot), ("s", s),
                               ("z", z), ("k_hat", k_hat), ("tau", tau)):
                self._write(key, k, value)
            if "disturbance" in self.rows:
                d = self.disturbance.body(t, np.cos(x[2]), np.sin(x[2]))
                self._write("disturbance", k, d)
            ended = self.steps == k
            if ended.any():
                self._finish(np.flatnonzero(ended), k + 1)
                self._take(~ended)
                tau = tau[:, ~ended]
                if not len(self.ids):
                    break
            self.x = self.plant.advance(self.x, tau, t, t + h, self.substeps, self.disturbance)
            if progress is not None and k % every == 0:
                progress(k / (self.K - 1 or 1))
        if progress is not None:
            progress(1.0)

    def _check(self, k, t):
        """Close the runs whose state is non-finite or whose position error passed the bound."""
        x = self.x
        finite = np.isfinite(x).all(axis=0)
        ref = self.reference[k][:, self.traj]
        dx, dy = x[0] - ref[0], x[1] - ref[1]
        error = np.hypot(dx, dy)
        near = np.flatnonzero(np.abs(error - self.max_error) <= _HYPOT_MARGIN * self.max_error)
        for j in near:
            error[j] = math.hypot(float(dx[j]), float(dy[j]))
        far = finite & (error > self.max_error)
        if not (far.any() or not finite.all()):
            return
        for j in np.flatnonzero(~finite):
            self.replay[self.ids[j]] = True        # the scalar loop may raise inside RK4
        if far.any():
            self._finish(np.flatnonzero(far), k, lambda j: (
                f"position error exceeded {self.max_error[j]:g} m at t = {t:.3f} s"))
        self._take(finite & ~far)

    def _link(self, k, tau):
        """Return what the plant applies after the whole periods of delay and the losses."""
        link = self.link
        computed = tau[:, link.index]
        self._write_subset("tau_computed", k, link.index, computed)
        history = link.history
        history[k % self.ring] = computed
        back = k - link.delay
        due = history[back % self.ring, :, np.arange(len(back))].T
        arrive = (back >= 0) & ~link.lost[k]
        applied = np.where(arrive, due, link.applied)
        link.put("applied", applied)
        tau = tau.copy()
        tau[:, link.index] = applied
        return tau

    def _write_subset(self, key, k, index, value):
        if key in self.rows:
            self.rows[key][k][:, self.ids[index]] = value


def _true_errors(x, eta_d, eta_d_dot):
    """Return the sampled loop's ``_true_errors`` of (6, m) states: (3, m) each."""
    psi, u, v, r = x[2], x[3], x[4], x[5]
    c, s = np.cos(psi), np.sin(psi)
    e = np.array([x[0] - eta_d[0], x[1] - eta_d[1], wrap_angles(psi - eta_d[2])])
    e_dot = np.array([c * u - s * v - eta_d_dot[0], s * u + c * v - eta_d_dot[1],
                      r - eta_d_dot[2]])
    return e, e_dot
