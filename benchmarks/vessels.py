"""
Real-vessel cases against their targets: the supply vessel through its thrusters, delays.

Each case is an offline closed loop (the sampled loop the lockstep run equals to 1e-9):
the supply vessel at 10 Hz through its six thrusters (QP allocation, shaft lags T_n of
0.1, 1 and 3 s) holding station and moving, a current beyond the thrusters' capacity,
a tunnel thruster failing, CyberShip II at 20 and 50 Hz, the paper's ellipse at 10 Hz and
behind long delays and actuator lags. Every row states its target and whether this run
met it; ``--out FILE`` writes the table as markdown (``docs/vessels.md`` is one such run).
"""

from dataclasses import replace
import math
import sys
import time

import numpy as np

from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.metrics import performance_index, settling_times
from vessel_control.core.thrusters.actuator import ThrusterActuator
from vessel_control.core.thrusters.layout import ThrusterLayout
from vessel_control.core.thrusters.metrics import saturation_fraction
from vessel_control.core.thrusters.qp import QPAllocator
from vessel_control.core.vessel.current import Current
from vessel_control.params.experiments import load_experiment
from vessel_control.params.thrusters import load_thrusters
from vessel_control.params.tuning_file import tune_vessel
from vessel_control.params.vessels import load_vessel

__all__ = ["CASES", "add_arguments", "run_command"]

#: The paper's actuator limits at half the lag-free peak of its ellipse (N, N, N m).
PAPER_LIMITS = (183.0, 590.0, 18.3)


def _supply_thrusters(time_constant=None, fail=None):
    """Return the supply preset's thrusters, their shaft lag replaced; ``fail=(name, call)``."""
    layout = load_thrusters("supply")
    if time_constant is not None:
        layout = ThrusterLayout([replace(t, time_constant=time_constant)
                                 for t in layout.thrusters], layout.name)
    if fail is None:
        return ThrusterActuator(layout, QPAllocator(layout))
    return _Failing(layout, *fail)


class _Failing(ThrusterActuator):
    """Thrusters one of which fails at the ``at``-th command (the ``at / rate`` s mark)."""

    def __init__(self, layout, name, at):
        super().__init__(layout, QPAllocator(layout))
        self.name, self.at, self.calls = name, at, 0

    def reset(self):
        super().reset()
        self.calls = 0

    def command(self, tau, dt=None):
        self.calls += 1
        if self.calls == self.at:
            self.set_failed([self.name])
        return super().command(tau, dt)


def _tail(run, after):
    keep = run.t >= after
    return (float(np.max(np.hypot(run.e[keep, 0], run.e[keep, 1]))),
            math.degrees(float(np.max(np.abs(run.e[keep, 2])))))


def _saturation(run, after):
    at_limit = np.asarray(run.info["thruster_at_limit"])
    return saturation_fraction(at_limit[run.t >= after])


def _with_gains(arguments, gains):
    """Return the arguments with controller O's gains replaced (the wrapped law, if scaled)."""
    law = arguments["controller"]
    inner = getattr(law, "law", law)
    inner.gains = inner.gains.with_(**gains)
    inner.__init__(inner.gains, inner.dt)
    return arguments


def supply_dp(lag):
    run = simulate_sampled(**load_experiment("supply_dp", 300.0).sampled_arguments(),
                           actuator=_supply_thrusters(lag), achieved_feedback=True)
    position, heading = _tail(run, 60.0)
    saturation = _saturation(run, 60.0)
    return (f"supply DP, 10 Hz, thrusters T_n = {lag:g} s", "after 60 s <= 0.5 m, 1 deg; "
            "saturation after 60 s <= 5 %",
            f"{position:.3g} m, {heading:.2g} deg; saturation {100 * saturation:.0f} %",
            position <= 0.5 and heading <= 1.0 and saturation <= 0.05)


def supply_move(lag):
    run = simulate_sampled(**load_experiment("supply_move", 150.0).sampled_arguments(),
                           actuator=_supply_thrusters(lag), achieved_feedback=True)
    tracking = float(np.max(np.hypot(run.e[:, 0], run.e[:, 1])))
    position, heading = _tail(run, 90.0)
    return (f"supply 20 m / 45 deg move, thrusters T_n = {lag:g} s",
            "within 2 m of the reference; settled (0.1 m, 0.5 deg) 30 s after it ends",
            f"{tracking:.3g} m; after 90 s {position:.3g} m, {heading:.2g} deg",
            tracking <= 2.0 and position <= 0.1 and heading <= 0.5)


def supply_ideal(rate):
    arguments = load_experiment("supply_dp", 120.0).sampled_arguments()
    arguments["rate_hz"] = rate
    position, heading = _tail(simulate_sampled(**arguments), 60.0)
    return (f"supply DP, ideal actuators, {rate:g} Hz (the 10 Hz file)",
            "after 60 s <= 0.1 m, 0.5 deg", f"{position:.3g} m, {heading:.2g} deg",
            position <= 0.1 and heading <= 0.5)


def supply_delay():
    gains = tune_vessel(load_vessel("supply"), 10.0, 0.5, 0.0).tuning.gains
    gains.pop("tau_max", None)                # the rule's gains: the wrapped law's bis units
    arguments = _with_gains(load_experiment("supply_dp", 120.0).sampled_arguments(), gains)
    position, heading = _tail(simulate_sampled(**arguments, delay=5), 60.0)
    return ("supply DP, ideal actuators, 10 Hz, 5 periods of delay (tuned for 0.5 s)",
            "within 0.25 m after 60 s", f"{position:.3g} m, {heading:.2g} deg",
            position <= 0.25)


def least_return_time(mass, damping, force, current, distance, dt=0.01):
    """
    Return the least time (s) a body takes to come back ``distance`` (m) and stop.

    One axis, from rest, against a ``current`` (m/s): ``mass`` (kg, added mass included),
    linear ``damping`` (N s/m) on the speed through the water, a thrust of at most
    ``force`` (N) either way.
    Time-optimal control is bang-bang here (full thrust, then full reverse); the switch
    instant is bisected so that the body stops at ``distance``. A bound on any
    controller's return, whatever its gains: it ignores the thrusters' own lag.
    """
    def stop(switch):
        x = v = t = 0.0
        while t < switch or v > 0.0:
            thrust = force if t < switch else -force
            v += dt * (thrust - damping * (v + current)) / mass
            x += dt * v
            t += dt
        return x, t

    # The switch comes before full thrust alone would reach the distance.
    low, high, x, v = 0.0, 0.0, 0.0, 0.0
    while x < distance:
        v += dt * (force - damping * (v + current)) / mass
        x += dt * v
        high += dt
    for _ in range(50):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if stop(middle)[0] < distance else (low, middle)
    return stop(high)[1]


def supply_overload():
    arguments = load_experiment("supply_dp", 1800.0).sampled_arguments()
    law = arguments["controller"].law
    arguments["current"] = Current(0.5, math.pi / 2, changes=((300.0, 3.2), (900.0, 0.5)))
    run = simulate_sampled(**arguments, actuator=_supply_thrusters(), achieved_feedback=True)
    gains = law.gains
    z_share = float(np.max(np.abs(run.z) / np.array(gains.axes("z_max"))))
    k_share = float(np.max(run.k_hat / np.array(gains.axes("k_hat_max"))))
    distance = np.hypot(run.e[:, 0], run.e[:, 1])
    back = next((t - 900.0 for t in run.t[run.t >= 900.0]
                 if np.all(distance[(run.t >= t) & (run.t < t + 60.0)] <= 0.5)), math.inf)
    pushed = float(np.max(distance[(run.t >= 300.0) & (run.t < 900.0)]))
    vessel = load_vessel("supply")
    least = least_return_time(vessel.M[1][1], vessel.D[1][1], vessel.tau_max[1], 0.5,
                              pushed - 0.5)
    return ("supply DP, 3.2 m/s beam current (2 % over the sway capacity) from 5 to 15 min "
            "of 30, then 0.5 m/s", "z, K_hat within their bounds; back within 0.5 m <= 60 s "
            "after the drop", f"z {100 * z_share:.0f} %, K_hat {100 * k_share:.0f} % of "
            f"their bounds; pushed {pushed:.3g} m off, back in {back:.3g} s (time-optimal "
            f"bound with the full sway thrust: {least:.3g} s)",
            z_share <= 1.0 and k_share <= 1.0 and back <= 60.0)


def supply_failure():
    names = [t.name for t in load_thrusters("supply").thrusters]
    run = simulate_sampled(**load_experiment("supply_dp", 400.0).sampled_arguments(),
                           actuator=_supply_thrusters(fail=(names[0], 1200)),
                           achieved_feedback=True)
    position, heading = _tail(run, 120.0)
    return (f"supply DP, tunnel thruster {names[0]} failed at 120 s", "within 1 m",
            f"{position:.3g} m, {heading:.2g} deg after the failure", position <= 1.0)


def cybership2(rate, kind):
    """Run CyberShip II (Fossen model, tuned for a 0.1 s lag) in a 0.05 m/s current."""
    import os
    import tempfile

    import yaml

    from vessel_control.params.files import resolve_config
    from vessel_control.params.tuning_file import tuning_document

    with open(resolve_config("supply_dp"), encoding="utf-8") as stream:
        document = yaml.safe_load(stream)
    plant = document["plant_simulator"]["ros__parameters"]
    plant.update(vessel="cybership2", rate_hz=rate,
                 current={"speed": 0.05, "direction": math.pi / 4})
    generator = document["trajectory_generator"]["ros__parameters"]
    generator["sample_rate_hz"] = rate
    if kind == "move":
        generator["trajectory"] = {"type": "rest_to_rest", "rest_to_rest": {
            "eta_start": [0.0, 0.0, 0.0], "t_start": 0.0, "t_final": 30.0,
            "eta_final": [math.sqrt(2.0), math.sqrt(2.0), math.pi / 4]}}
    tuned = yaml.safe_load(tuning_document(
        tune_vessel(load_vessel("cybership2"), rate, 0.0, 0.1), "lockstep"))
    document["adaptive_controller"] = tuned["adaptive_controller"]
    document["adaptive_controller"]["ros__parameters"].update(frame_id="odom",
                                                              body_frame_id="base_link")
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "cybership2.yaml")
        with open(path, "w", encoding="utf-8") as stream:
            yaml.safe_dump(document, stream)
        run = simulate_sampled(**load_experiment(path, 60.0).sampled_arguments(),
                               command_filter=0.1)
    distance = np.hypot(run.e[:, 0], run.e[:, 1])
    position, heading = _tail(run, 20.0)
    if kind == "move":
        return (f"CyberShip II, {rate:g} Hz, 2 m / 45 deg move in 30 s, 0.1 s lag",
                "within 0.05 m of the reference", f"{float(np.max(distance)):.3g} m",
                float(np.max(distance)) <= 0.05)
    return (f"CyberShip II, {rate:g} Hz, DP in 0.05 m/s current, 0.1 s lag",
            "after 20 s <= 0.01 m, 0.5 deg", f"{position:.3g} m, {heading:.2g} deg",
            position <= 0.01 and heading <= 0.5)


def _ellipse(gains, rate, duration=40.0, **loop):
    arguments = load_experiment("ellipse", duration).sampled_arguments()
    arguments.update(controller=AdaptiveController(gains), rate_hz=rate)
    return simulate_sampled(**arguments, on_divergence="stop", max_error=1e3, **loop)


def ellipse_10_hz():
    reference = _ellipse(AdaptiveGains(), 100.0)
    index_100 = performance_index(reference.t, reference.e, reference.e_dot)[-1]
    gains = tune_vessel(load_vessel("paper"), 10.0).tuning.gains
    gains.pop("tau_max", None)
    run = _ellipse(AdaptiveGains(**gains), 10.0)
    index = performance_index(run.t, run.e, run.e_dot)[-1]
    settled = settling_times(run.t, run.e)
    ratio = index / index_100
    return ("paper's ellipse at 10 Hz, tuned gains", "settles; I(40) within 15 % of 100 Hz",
            f"settling {', '.join(f'{v:.3g}' for v in settled)} s; I(40) {index:.3g} against "
            f"{index_100:.3g} ({100 * (ratio - 1):+.0f} %)",
            bool(np.all(np.isfinite(settled))) and ratio <= 1.15)


def ellipse_delay(periods):
    gains = tune_vessel(load_vessel("paper"), 100.0, periods * 0.01).tuning.gains
    gains.pop("tau_max", None)
    run = _ellipse(AdaptiveGains(**gains), 100.0, delay=periods)
    if "diverged_at" in run.info:
        return (f"paper's ellipse at 100 Hz, {periods} periods of delay (tuned for it)",
                "after 12 s <= 0.05 m, 0.05 rad", run.info["message"], False)
    position, heading = _tail(run, 12.0)
    return (f"paper's ellipse at 100 Hz, {periods} periods of delay (tuned for it)",
            "after 12 s <= 0.05 m, 0.05 rad",
            f"{position:.3g} m, {math.radians(heading):.3g} rad",
            position <= 0.05 and math.radians(heading) <= 0.05)


def ellipse_lag(lag):
    gains = tune_vessel(load_vessel("paper"), 100.0, 0.0, lag,
                        capacity=PAPER_LIMITS).tuning.gains
    run = _ellipse(AdaptiveGains(**gains), 100.0, 60.0, command_filter=lag)
    position, heading = _tail(run, 20.0)
    return (f"paper's ellipse at 100 Hz, wrench lag {lag:g} s, limits 183 N, 590 N, "
            f"18.3 N m (tuned)", "after 20 s <= 0.1 m",
            f"{position:.3g} m, {math.radians(heading):.3g} rad", position <= 0.1)


#: The cases, in the order of the table: (function, arguments).
CASES = ([(supply_dp, (lag,)) for lag in (0.1, 1.0, 3.0)]
         + [(supply_move, (lag,)) for lag in (0.1, 1.0, 3.0)]
         + [(supply_ideal, (rate,)) for rate in (10.0, 100.0)]
         + [(supply_delay, ()), (supply_overload, ()), (supply_failure, ())]
         + [(cybership2, (rate, kind)) for rate in (20.0, 50.0) for kind in ("dp", "move")]
         + [(ellipse_10_hz, ())]
         + [(ellipse_delay, (d,)) for d in (6, 8, 10)]
         + [(ellipse_lag, (lag,)) for lag in (0.2, 0.5, 1.0)])


def add_arguments(parser):
    parser.add_argument("--out", default=None,
                        help="also write the table as markdown to this file (e.g. "
                             "docs/vessels.md)")
    parser.set_defaults(func=run_command)


def run_command(args):
    rows, started = [], time.perf_counter()
    for i, (case, case_args) in enumerate(CASES, 1):
        begun = time.perf_counter()
        name, target, measured, met = case(*case_args)
        rows.append((name, target, measured, met))
        print(f"[{i}/{len(CASES)}, {time.perf_counter() - begun:.0f} s] {name}: {measured} "
              f"({'met' if met else 'missed'})", flush=True)
    table = ["| case | target | measured | met |", "|---|---|---|---|"]
    table += [f"| {name} | {target} | {measured} | {'yes' if met else '**no**'} |"
              for name, target, measured, met in rows]
    text = "\n".join([
        "# Real-vessel cases (generated)", "",
        "Written by `tools/venv-run python -m benchmarks vessels --out docs/vessels.md`: "
        "offline closed loops (the sampled loop the lockstep run equals to 1e-9), each "
        "against its target. The thrusters are `config/thrusters/supply.yaml` with the "
        "shaft lag T_n shown, allocated by the QP (daqp); the controller is told the "
        "wrench each allocation achieves (its anti-windup). docs/tuning.md and "
        "docs/thrusters.md explain the rule and the models.", "", *table, "",
        f"{sum(r[3] for r in rows)} of {len(rows)} targets met; "
        f"{time.perf_counter() - started:.0f} s on this machine.", ""])
    print(text)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as stream:
            stream.write(text)
    return 0


if __name__ == "__main__":
    import argparse
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    sys.exit(run_command(parser.parse_args()))
