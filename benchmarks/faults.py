"""
A node that dies: the three nodes as processes in realtime, one killed and started again.

``python -m benchmarks faults [--json FILE]`` runs the paper's ellipse with the
plant simulator, the trajectory generator and the controller as separate processes
(realtime mode, a ROS domain of their own, discovery on this host), waits until the
vessel tracks, then SIGKILLs one node, starts it again and measures what follows:

* the controller killed: the time from the kill, and from the last command, to zero
  thrust on the plant (its ``command_timeout`` watchdog, read off its ``/diagnostics``
  stamp); the odometries no command answered; after the restart, the first command
  against the command a fresh law (z = 0, K_hat(0)) computes from the same odometry and
  reference sample (they are equal when the controller starts from its initial state),
  the position error it started from, the largest command of its first second against
  that of a fresh start of the whole loop (the core's offline run of the same file, whose
  first command the realtime loop reproduces), and the time to track again;
* the plant killed: the time to the controller's first zero wrench (its odometry gone
  stale); after the restart (the vessel back at its initial pose), whether the
  controller saw the restart and reset, and the time to track again;
* the generator killed: the time to the first zero wrench (the reference gone stale),
  the zero wrenches sent, and the time to track again once it is back (with a new time
  base: the trajectory starts over).

``--faults`` runs some of them only (``--faults controller`` for the controller's).
``--detection N`` also kills the plant and the controller N times each, in turn, and
measures how long the other takes to report it gone (:func:`dead_peer_detection`: the
liveliness lease of their topics, :data:`~vessel_control.nodes.qos.LIVELINESS_LEASE`).

"Tracking" is a position error (the controller's own ``e``) under ``TRACK_TOLERANCE``
for ``TRACK_HOLD`` seconds of odometry stamps. Times are wall-clock seconds on this
machine; they are figures, and the tests (``test/system/test_fault_nodes.py``) run the same
functions for their behaviour only.
"""

import json
import math
import os
import time

import numpy as np

from benchmarks.processes import NodeProcesses, NODES, REALTIME
from vessel_control.runner.domains import claim_domain

__all__ = ["FAULTS", "FAULT_DOMAINS", "GATED_REFERENCE", "LoopProcesses", "TRACK_HOLD",
           "TRACK_TOLERANCE",
           "add_arguments", "controller_killed", "dead_peer_detection", "format_detection",
           "format_figures", "fresh_command", "fresh_start", "generator_killed", "load_k_hat0",
           "measure", "plant_killed", "run_command"]

#: The ROS domain ids a faults run claims when given none.
FAULT_DOMAINS = range(215, 233)

#: Tracking: the position error below this (m) ...
TRACK_TOLERANCE = 0.1
#: ... for this long (s of odometry stamps).
TRACK_HOLD = 1.0
_CONFIG = "ellipse"
#: Where a controller started with ``gate=True`` takes its reference from: the probe relays
#: it there once it hears the controller's publishers, so that it hears its first command.
GATED_REFERENCE = "reference_gated"


class LoopProcesses(NodeProcesses):
    """
    The three nodes as processes, and a probe node in this process that records the loop.

    A :class:`~benchmarks.processes.NodeProcesses` on the ellipse in realtime mode.

    Parameters
    ----------
    domain : int
        The ROS domain of the processes and the probe (discovery on this host only).
    extra : dict, optional
        More ``-p name:=value`` per executable.

    Notes
    -----
    The probe records, with the system clock at receipt (ns): ``odoms`` ``(receipt,
    stamp)`` and ``states`` ``{stamp: (eta, nu)}``, ``commands`` ``(receipt, stamp,
    tau)``, ``errors`` ``(stamp, |e_xy|)`` and ``internals`` ``{stamp: values}`` from the
    controller's internals, and ``status`` ``{node: [(stamp, message, values)]}`` from
    ``/diagnostics``. Figures are taken from the stamps (the clocks of the nodes, all this
    machine's), not from the probe's receipt, which lags when the machine is busy.

    """

    def __init__(self, domain, extra=None):
        import rclpy

        extra = extra or {}
        super().__init__(domain, _CONFIG, {name: (*REALTIME[name], *extra.get(name, ()))
                                           for name in NODES})
        self.odoms, self.commands, self.errors = [], [], []
        self.states, self.internals, self.status = {}, {}, {}
        self.node = self.add(rclpy.create_node("fault_probe", context=self.context,
                                               start_parameter_services=False,
                                               enable_rosout=False))
        self._subscribe()

    def _subscribe(self):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import MultiDOFJointTrajectory

        from vessel_control.messages.read import (joint_state_to_internals, odometry_to_state,
                                                  stamp_to_ns)
        qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        now = time.time_ns

        def on_odom(msg):
            stamp, eta, nu = odometry_to_state(msg)
            self.odoms.append((now(), stamp))
            self.states[stamp] = (eta, nu)

        def on_command(msg):
            f, t = msg.wrench.force, msg.wrench.torque
            self.commands.append((now(), stamp_to_ns(msg.header.stamp),
                                  np.array([f.x, f.y, t.z])))

        def on_internals(msg):
            stamp, values = joint_state_to_internals(msg)
            self.errors.append((stamp, float(np.hypot(*values["e"][0:2]))))
            self.internals[stamp] = values

        def on_diagnostics(msg):
            for status in msg.status:
                self.status.setdefault(status.hardware_id, []).append(
                    (stamp_to_ns(msg.header.stamp), status.message,
                     {kv.key: kv.value for kv in status.values}))

        self.node.create_subscription(Odometry, "odom", on_odom, qos)
        self._commands_sub = self.node.create_subscription(WrenchStamped, "cmd_wrench",
                                                           on_command, qos)
        self._internals_sub = self.node.create_subscription(
            JointState, "adaptive_controller/internals", on_internals, qos)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, qos)
        # The reference gate (see open_gate): the generator's reference, relayed.
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._gate = {"open": False, "latest": None}
        self._gate_pub = self.node.create_publisher(MultiDOFJointTrajectory, GATED_REFERENCE,
                                                    latched)

        def on_reference(data):
            self._gate["latest"] = data
            if self._gate["open"]:
                self._gate_pub.publish(data)
        self.node.create_subscription(MultiDOFJointTrajectory, "reference", on_reference,
                                      latched, raw=True)

    def listeners(self):
        """Return how many publishers the probe hears on ``cmd_wrench`` and the internals."""
        return self._commands_sub.get_publisher_count(), self._internals_sub.get_publisher_count()

    def open_gate(self):
        """Relay the generator's reference to ``GATED_REFERENCE`` from now on."""
        self._gate["open"] = True
        if self._gate["latest"] is not None:
            self._gate_pub.publish(self._gate["latest"])

    # --- watching ---------------------------------------------------------------------
    def first_command(self, after_ns, nonzero=True):
        """
        Return the first command ``(receipt, stamp, tau)`` stamped after ``after_ns``.

        A nonzero one (``nonzero=True``), a zero wrench (False) or either (None).
        """
        return next((c for c in self.commands if c[1] > after_ns
                     and (nonzero is None or bool(np.any(c[2])) == nonzero)), None)

    def tracking_since(self, after_ns):
        """
        Return the stamp from which the error stays under the tolerance, or None.

        Only once it has stayed there for ``TRACK_HOLD`` seconds of stamps after
        ``after_ns``.
        """
        errors = [(s, e) for s, e in self.errors if s > after_ns]
        if not errors:
            return None
        since = None
        for stamp, error in errors:
            if error >= TRACK_TOLERANCE:
                since = None
            elif since is None:
                since = stamp
        if since is not None and errors[-1][0] - since >= TRACK_HOLD * 1e9:
            return since
        return None

    def status_after(self, node, after_ns, message):
        """Return the first ``/diagnostics`` status ``message`` of ``node`` after ``after_ns``."""
        return next((s for s in self.status.get(node, ()) if s[0] > after_ns
                     and s[1] == message), None)

    def status_containing(self, node, after_ns, text):
        """Return the first status of ``node`` with ``text`` after ``after_ns``."""
        return next((s for s in self.status.get(node, ()) if s[0] > after_ns
                     and text in s[1]), None)

    def start_all(self, timeout):
        """Start the three nodes and wait until the vessel tracks."""
        started = min(self.start(name) for name in NODES)
        self.wait_for(lambda: self.first_command(started), timeout, "the loop did not close")
        if self.spin_until(lambda: self.tracking_since(started), timeout) is None:
            errors = [e for stamp, e in self.errors if stamp > started]
            seen = (f"{len(errors)} errors heard, the last {errors[-1]:.3g} m, the least "
                    f"{min(errors):.3g} m" if errors else "no internals heard")
            raise RuntimeError(
                f"the vessel did not track after a fresh start within {timeout:g} s ({seen}; "
                f"{len(self.commands)} commands); the logs' ends: "
                + " | ".join(f"{name}: {self.log(name)[-600:]}" for name in NODES))

    def peak_command(self, from_ns, seconds=1.0):
        """Return the largest ``|tau|`` per axis received in ``seconds`` from ``from_ns``."""
        taus = [np.abs(c[2]) for c in self.commands
                if from_ns <= c[1] <= from_ns + seconds * 1e9]
        return np.max(taus, axis=0) if taus else np.zeros(3)


def _seconds(later_ns, earlier_ns):
    return None if later_ns is None or earlier_ns is None else (later_ns - earlier_ns) * 1e-9


def _restart_and_track(loop, name, timeout):
    """Start ``name`` again; the first command after it and the time to track again."""
    restarted = loop.start(name)
    first = loop.spin_until(lambda: loop.first_command(restarted), timeout)
    since = loop.spin_until(lambda: loop.tracking_since(restarted), timeout)
    return restarted, first, since


def fresh_start(seconds=1.0):
    """
    Return the first command and the largest in ``seconds`` of a fresh start, per axis.

    From the core's offline run of the same parameters file at the controller's 100 Hz,
    which the first command of the realtime loop reproduces.
    """
    from vessel_control.params.experiments import load_experiment
    run = load_experiment(_CONFIG, seconds).run("adaptive", rate_hz=100.0)
    tau = np.asarray(run.tau)
    return {"first_command": tau[0], "peak_first_second": np.max(np.abs(tau), axis=0),
            "error": float(np.hypot(*np.asarray(run.e)[0, 0:2]))}


def fresh_command(state, internals):
    """
    Return the command of a fresh law (z = 0, K_hat(0)) on one step's inputs, per axis.

    ``state`` is the odometry's ``(eta, nu)``, ``internals`` the controller's internals of
    the same stamp: its reference sample ``eta_d``, and ``e_dot``, from which the
    reference rate is ``R(psi) nu - e_dot``.
    """
    from vessel_control.params.experiments import load_experiment
    eta, nu = (np.asarray(v, dtype=float) for v in state)
    c, s = math.cos(eta[2]), math.sin(eta[2])
    eta_dot = np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]])   # (2)
    eta_d_dot = eta_dot - np.asarray(internals["e_dot"], dtype=float)
    law = load_experiment(_CONFIG, 1.0).make_law()
    return law.step(eta, nu, np.asarray(internals["eta_d"], dtype=float), eta_d_dot).tau


def _log_instant(line):
    """Return the time (ns) of a ROS log line ``[LEVEL] [sec.nsec] [node]: text``."""
    try:
        return int(round(float(line.split("] [", 2)[1].split("]")[0]) * 1e9))
    except (IndexError, ValueError):
        return None


def _log_interval(loop, node, start, end, after_ns, timeout=60.0):
    """
    Seconds from the kill to the log line ``end`` of ``node``, if ``start`` came before.

    The graph keeps a SIGKILLed node's publishers until the middleware's lease on its
    participant runs out: the plant sees two controllers meanwhile.
    """
    def found():
        lines = [line for line in loop.log(node).splitlines()
                 if (_log_instant(line) or 0) > after_ns]
        began = any(start in line for line in lines)
        ended = next((_log_instant(line) for line in lines if end in line), None)
        return (began, ended) if ended is not None else None
    seen = loop.spin_until(found, timeout)
    return None if seen is None or not seen[0] else (seen[1] - after_ns) * 1e-9


def load_k_hat0():
    """Return the controller's K_hat(0) in the parameters file."""
    from vessel_control.params.experiments import load_experiment
    return list(load_experiment(_CONFIG, 1.0).controller.gains.k_hat0)


def controller_killed(loop, timeout=60.0, gate=False):
    """
    SIGKILL the controller while tracking, then start it again; the figures.

    With ``gate`` the restarted controller takes its reference from the probe
    (:data:`GATED_REFERENCE`), which relays it only once it hears the controller's
    publishers: the probe then hears its very first command (DDS discovery may otherwise
    match the probe after the plant), at the cost of that wait in the restart's figures.
    """
    fresh = fresh_start()
    killed = loop.kill("adaptive_controller")
    # Zero thrust: the command timeout's, or the commander's liveliness lost, first.
    zero = loop.spin_until(lambda: loop.status_containing("plant_simulator", killed,
                                                          ": zero thrust"), timeout)
    # Every command stamped before the kill has arrived by then (0.5 s later).
    last = max((c[1] for c in loop.commands), default=None)
    if gate:
        heard = loop.listeners()       # the killed controller's, until its lease runs out
        restarted = loop.start("adaptive_controller",
                               remaps=[f"reference:={GATED_REFERENCE}"])
        loop.spin_until(lambda: all(now > before for now, before in
                                    zip(loop.listeners(), heard)), timeout)
        loop.open_gate()
        first = loop.spin_until(lambda: loop.first_command(restarted, nonzero=None), timeout)
        since = loop.spin_until(lambda: loop.tracking_since(restarted), timeout)
    else:
        restarted = loop.start("adaptive_controller")
        # The new controller's first command may be zero (a bumpless start continuing
        # from the zero thrust the plant's command timeout holds): any command counts.
        first = loop.spin_until(lambda: loop.first_command(restarted, nonzero=None), timeout)
        since = loop.spin_until(lambda: loop.tracking_since(restarted), timeout)
    # The plant says when commands come again (its diagnostics, stamped by its clock):
    # unlike the probe, it cannot have joined the new controller late.
    resumed = loop.spin_until(lambda: loop.status_after("plant_simulator", restarted,
                                                        "stepping"), timeout)
    resumed_ns = None if resumed is None else resumed[0]
    peak = None if first is None else loop.peak_command(first[1]).tolist()
    unanswered = sum(1 for _, stamp in loop.odoms
                     if last is not None and resumed_ns is not None and last < stamp < resumed_ns)
    loop.spin_until(lambda: first is None or first[1] in loop.internals, 5.0)
    same = error = k_hat = None
    if first is not None and first[1] in loop.states and first[1] in loop.internals:
        k_hat = [float(k) for k in loop.internals[first[1]]["k_hat"]]
        # Only where the probe heard the first step (K_hat still K_hat(0)).
        if np.allclose(k_hat, load_k_hat0(), rtol=0, atol=0):
            same = fresh_command(loop.states[first[1]], loop.internals[first[1]]).tolist()
            error = float(np.hypot(*loop.internals[first[1]]["e"][0:2]))
    return {
        "zero_thrust": zero is not None,
        "kill_to_zero_thrust_s": _seconds(zero and zero[0], killed),
        "last_command_to_zero_thrust_s": _seconds(zero and zero[0], last),
        "odometry_unanswered": unanswered,
        "restart_to_first_command_s": _seconds(resumed_ns, restarted),
        "first_command_heard": first is not None and same is not None,
        "first_command_after_restart": None if same is None else first[2].tolist(),
        # A bumpless start says what it continued from (restart.initial_command).
        "joined_running_vessel": "joined a running vessel" in loop.log("adaptive_controller"),
        "fresh_law_on_the_same_input": same,
        "error_at_restart_m": error,
        "k_hat_at_first_command_heard": k_hat,
        "dead_controller_on_the_graph_s": _log_interval(
            loop, "plant_simulator", "cmd_wrench has 2 publishers",
            "cmd_wrench has 1 publisher again", killed),
        "first_command_of_a_fresh_start": fresh["first_command"].tolist(),
        "error_at_fresh_start_m": fresh["error"],
        "peak_first_second_after_restart": peak if same is not None else None,
        "peak_first_second_of_a_fresh_start": fresh["peak_first_second"].tolist(),
        "restart_to_tracking_s": _seconds(since, restarted),
    }


def plant_killed(loop, timeout=60.0):
    """SIGKILL the plant while tracking, then start it again; the figures."""
    killed = loop.kill("plant_simulator")
    zero = loop.spin_until(lambda: loop.first_command(killed, nonzero=False), timeout)
    restarted, first, since = _restart_and_track(loop, "plant_simulator", timeout)
    reset = loop.spin_until(lambda: loop.status_after(
        "adaptive_controller", restarted, "vessel restarted: state reset"), timeout)
    return {
        "kill_to_zero_wrench_s": _seconds(zero and zero[1], killed),
        "controller_reset": reset is not None,
        "restart_to_reset_s": _seconds(reset and reset[0], restarted),
        "restart_to_first_command_s": _seconds(first and first[1], restarted),
        "restart_to_tracking_s": _seconds(since, restarted),
    }


def generator_killed(loop, timeout=60.0):
    """SIGKILL the generator while tracking, then start it again; the figures."""
    killed = loop.kill("trajectory_generator")
    zero = loop.spin_until(lambda: loop.first_command(killed, nonzero=False), timeout)
    restarted, first, since = _restart_and_track(loop, "trajectory_generator", timeout)
    zeros = sum(1 for _, stamp, tau in loop.commands
                if killed < stamp and (first is None or stamp < first[1]) and not np.any(tau))
    return {
        "kill_to_zero_wrench_s": _seconds(zero and zero[1], killed),
        "zero_wrenches": zeros,
        "restart_to_first_command_s": _seconds(first and first[1], restarted),
        "restart_to_tracking_s": _seconds(since, restarted),
    }


#: The faults :func:`measure` runs, by name.
FAULTS = {"controller": controller_killed, "plant": plant_killed,
          "generator": generator_killed}
#: What each node says on ``/diagnostics`` once its peer is gone (LivelinessWatch).
_GONE = {"plant_simulator": ("adaptive_controller", "odometry publisher gone"),
         "adaptive_controller": ("plant_simulator", "commander gone")}
#: What each is to its watcher, as the watcher's log names it.
_ROLES = {"plant_simulator": "odometry publisher", "adaptive_controller": "commander"}


def _commanding(loop, after_ns, timeout):
    """Spin until a nonzero command stamped after ``after_ns`` arrives; it, or None."""
    return loop.spin_until(lambda: loop.first_command(after_ns), timeout)


def _watching(loop, watcher, role, since_ns):
    """Return whether ``watcher`` logged that it watches a live ``role`` after ``since_ns``."""
    return any(("watching the " + role) in line or (f"has a live {role} again") in line
               for line in loop.log(watcher).splitlines()
               if (_log_instant(line) or 0) > since_ns)


def _heard_since(loop, node, since_ns):
    """Return whether a ``/diagnostics`` status of ``node`` stamped after ``since_ns`` came."""
    return any(status[0] > since_ns for status in loop.status.get(node, ()))


def dead_peer_detection(loop, kills=5, timeout=60.0):
    """
    SIGKILL the plant and the controller in turn, ``kills`` times each; the detection times.

    The loop must be commanding. After each kill the other node's ``/diagnostics`` status
    saying its peer is gone (``odometry publisher gone``, ``commander gone``) is awaited,
    and its stamp (the node's clock) taken from the kill; the node is then started again
    and the loop commands again before the next kill, which waits for the watcher to say
    it watches the new peer (a watcher that has not matched it yet could not tell) and for
    this probe to hear the watcher's status (one it missed would be timed late).

    Returns
    -------
    dict
        Per killed node (``plant_simulator``, ``adaptive_controller``): ``seconds``, the
        detection time of each kill (None where it never came within ``timeout``), and
        ``median``.

    """
    figures = {name: {"seconds": []} for name in _GONE}
    starts = dict.fromkeys(_GONE, 0)
    for _ in range(kills):
        for name, (watcher, text) in _GONE.items():
            # A watcher that has not yet matched a restarted peer could not tell its death:
            # it says when it watches it (its log), since either of them last started.
            role, since = _ROLES[name], max(starts[name], starts[watcher])
            if loop.spin_until(lambda: _watching(loop, watcher, role, since), timeout) is None:
                raise RuntimeError(f"{watcher} never watched the {role}; the nodes' output:\n"
                                   + loop.logs())
            # The probe hears the watcher's status only once it has matched the watcher's
            # /diagnostics publisher (volatile: a status sent before is lost, and the next
            # comes a DIAGNOSTICS_PERIOD later). A kill before that times the diagnostics'
            # discovery, not the detection: 1.2-1.8 s where the watcher's log said 0.45 s.
            if loop.spin_until(lambda: _heard_since(loop, watcher, starts[watcher]),
                               timeout) is None:
                raise RuntimeError(f"no status of {watcher} heard since it started; the "
                                   "nodes' output:\n" + loop.logs())
            killed = loop.kill(name)
            seen = loop.spin_until(lambda: loop.status_containing(watcher, killed, text),
                                   timeout)
            figures[name]["seconds"].append(_seconds(seen and seen[0], killed))
            restarted = starts[name] = loop.start(name)
            if _commanding(loop, restarted, timeout) is None:
                raise RuntimeError(f"the loop did not command again after {name} restarted; "
                                   f"the nodes' output:\n" + loop.logs())
    for entry in figures.values():
        measured = [t for t in entry["seconds"] if t is not None]
        entry["median"] = float(np.median(measured)) if measured else None
    return figures


def measure(domain=None, timeout=90.0, faults=tuple(FAULTS), detection=0, gate=False,
            controller=()):
    """
    Run the faults, each on a fresh loop; return their figures.

    Parameters
    ----------
    domain : int, optional
        The ROS domain (by default one of :data:`FAULT_DOMAINS`, claimed for the run).
    timeout : float
        Seconds (wall clock) to wait for each event.
    faults : sequence of str
        Names in :data:`FAULTS`.
    detection : int
        Kills of each of the plant and the controller for :func:`dead_peer_detection`
        (0: none).
    gate : bool
        The restarted controller's reference gated (:func:`controller_killed`).
    controller : sequence of str
        More ``name:=value`` parameters of the controller (each start of it).

    Returns
    -------
    dict
        One entry per fault run (what :func:`controller_killed`, :func:`plant_killed` and
        :func:`generator_killed` return), ``detection`` if run, and ``load_average``
        before and after.

    """
    # 215..232: above the ephemeral ports, and clear of the tests' (10..101) and of the
    # realtime benchmark's (1..9) domains; claimed, so that two runs never share one.
    if domain is None:
        with claim_domain(FAULT_DOMAINS) as claim:
            return _measure(claim.domain, timeout, faults, detection, gate, controller)
    return _measure(domain, timeout, faults, detection, gate, controller)


def _measure(domain, timeout, faults, detection, gate, controller):
    figures = {"load_before": list(os.getloadavg())}
    extra = {"adaptive_controller": tuple(controller)}
    for key in faults:
        with LoopProcesses(domain, extra) as loop:
            loop.start_all(timeout)
            figures[key] = controller_killed(loop, timeout, gate) if key == "controller" \
                else FAULTS[key](loop, timeout)
    if detection:
        with LoopProcesses(domain, extra) as loop:
            started = min(loop.start(name) for name in NODES)
            loop.wait_for(lambda: loop.first_command(started), timeout, "the loop did not close")
            figures["detection"] = dead_peer_detection(loop, detection, timeout)
    figures["load_after"] = list(os.getloadavg())
    return figures


def _fmt(value, unit=" s"):
    if value is None:
        return "never"
    if isinstance(value, float):
        return f"{value:.3f}{unit}"
    return str(value)


def _triple(values):
    return "-" if values is None else f"({values[0]:.0f}, {values[1]:.0f}, {values[2]:.1f})"


def format_detection(detection):
    """Return :func:`dead_peer_detection`'s figures as Markdown lines."""
    rows = ["| killed | reported by | detection (s), each kill | median |", "|---|---|---|---|"]
    for name, (watcher, text) in _GONE.items():
        entry = detection[name]
        each = ", ".join(_fmt(t, "") for t in entry["seconds"])
        rows.append(f"| {name} | {watcher} (`{text}`) | {each} | {_fmt(entry['median'])} |")
    return "\n".join(rows)


def format_figures(figures):
    """Return the figures as Markdown lines (the faults run, then the detection)."""
    lines = [_format_faults(figures)] if all(k in figures for k in FAULTS) else [
        _format_some(figures, key) for key in FAULTS if key in figures]
    if "detection" in figures:
        lines.append("\n" + format_detection(figures["detection"]))
    lines.append(f"\nload average {figures['load_before'][0]:.2f} before, "
                 f"{figures['load_after'][0]:.2f} after")
    return "\n".join(lines)


def _format_some(figures, key):
    """Return one fault's figures as ``name: value`` lines."""
    return "\n".join([f"{key} SIGKILLed:"] + [f"  {name}: {value}"
                                              for name, value in figures[key].items()])


def _format_faults(figures):
    c, p, g = figures["controller"], figures["plant"], figures["generator"]
    return "\n".join([
        "| fault | figure | measured |", "|---|---|---|",
        f"| controller SIGKILLed | kill to zero thrust on the plant | "
        f"{_fmt(c['kill_to_zero_thrust_s'])} |",
        f"| | last command to zero thrust | {_fmt(c['last_command_to_zero_thrust_s'])} |",
        f"| | odometries no command answered | {c['odometry_unanswered']} |",
        f"| | restart to the first command at the plant | "
        f"{_fmt(c['restart_to_first_command_s'])} |",
        "| | first command after restart / of a fresh law on the same input | "
        + (f"{_triple(c['first_command_after_restart'])} / "
           f"{_triple(c['fresh_law_on_the_same_input'])} |" if c["first_command_heard"] else
           "not heard: the probe joined the new controller late |"),
        f"| | position error at restart / at a fresh start | "
        f"{_fmt(c['error_at_restart_m'], ' m')} / {_fmt(c['error_at_fresh_start_m'], ' m')} |",
        f"| | first command of a fresh start | "
        f"{_triple(c['first_command_of_a_fresh_start'])} |",
        f"| | largest abs(X, Y, N) in the first second after restart / of a fresh start | "
        f"{_triple(c['peak_first_second_after_restart'])} / "
        f"{_triple(c['peak_first_second_of_a_fresh_start'])} |",
        f"| | restart to tracking again | {_fmt(c['restart_to_tracking_s'])} |",
        f"| | kill to the dead controller leaving the graph (two publishers meanwhile) | "
        f"{_fmt(c['dead_controller_on_the_graph_s'])} |",
        f"| plant SIGKILLed | kill to the controller's first zero wrench | "
        f"{_fmt(p['kill_to_zero_wrench_s'])} |",
        f"| | controller reset on the restarted plant | {p['controller_reset']} "
        f"({_fmt(p['restart_to_reset_s'])} after the restart) |",
        f"| | restart to tracking again | {_fmt(p['restart_to_tracking_s'])} |",
        f"| generator SIGKILLed | kill to the first zero wrench | "
        f"{_fmt(g['kill_to_zero_wrench_s'])} |",
        f"| | zero wrenches until it is back | {g['zero_wrenches']} |",
        f"| | restart to tracking again | {_fmt(g['restart_to_tracking_s'])} |"])


def add_arguments(parser):
    """Add the options of ``python -m benchmarks faults`` to ``parser``."""
    parser.add_argument("--json", help="also write the figures as JSON here")
    parser.add_argument("--domain", type=int, default=None,
                        help="ROS domain id (default: one of 215..232 no other run holds)")
    parser.add_argument("--faults", nargs="*", choices=list(FAULTS), default=list(FAULTS),
                        help="the faults to run, each on a fresh loop (default: all three; "
                             "--faults with no name: none)")
    parser.add_argument("--detection", type=int, default=0, metavar="N",
                        help="also SIGKILL the plant and the controller N times each and "
                             "measure how long the other takes to report it gone")
    parser.add_argument("--gate", action="store_true",
                        help="the restarted controller's reference relayed by the probe once "
                             "it hears the controller, so that its first command and first "
                             "second are heard (the restart's times then include that wait)")
    parser.add_argument("--controller-parameter", action="append", default=[],
                        metavar="NAME:=VALUE",
                        help="a parameter of the controller, e.g. "
                             "restart.initial_command:=law (repeatable)")
    parser.set_defaults(func=run_command)


def run_command(args):
    """Measure the faults (and the detection) and print the tables; 0."""
    figures = measure(args.domain, faults=args.faults, detection=args.detection,
                      gate=args.gate, controller=args.controller_parameter)
    print(format_figures(figures))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as stream:
            json.dump(figures, stream, indent=2, default=float)
    return 0
