"""Latency and jitter of the nodes as three processes in realtime mode (section 4)."""

import bisect
import os
import time

from benchmarks.processes import NodeProcesses, NODES
from benchmarks.stats import summary

__all__ = ["latency_figures", "realtime_latency"]


def _probe_subscriptions(node, recording, odoms, commands, errors, samples):
    """Subscribe ``node`` to the loop's topics; note each message's receipt while recording."""
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from vessel_control.messages.read import joint_state_to_internals, stamp_to_ns
    now_ns = time.time_ns
    qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)

    def on_odom(msg):
        if recording[0]:
            p = msg.pose.pose.position
            odoms.append((stamp_to_ns(msg.header.stamp), now_ns(), p.x, p.y))

    def on_command(msg):
        received = now_ns()
        if recording[0]:
            commands.append((stamp_to_ns(msg.header.stamp), received))
        elif not commands:
            commands.append(None)       # the loop runs

    def on_internals(msg):
        if recording[0]:
            stamp, values = joint_state_to_internals(msg)
            errors[stamp] = tuple(values["e"][0:2])
            samples[stamp] = tuple(values["eta_d"][0:2])
    node.create_subscription(Odometry, "odom", on_odom, qos)
    node.create_subscription(WrenchStamped, "cmd_wrench", on_command, qos)
    node.create_subscription(JointState, "adaptive_controller/internals", on_internals, qos)


def realtime_latency(duration=20.0, warmup=2.0, startup_timeout=60.0, say=None, extra=None):
    """
    Measure latency odometry -> command and the control period's jitter, nodes in processes.

    The plant, generator and controller run as separate processes in realtime mode
    (wall-clock timers at the file's ``rate_hz``) in a domain of their own, discovery
    on this host only. A measuring node in this process subscribes to ``odom``,
    ``cmd_wrench`` and the controller's ``~/internals`` (``e`` and ``eta_d``), and notes the system
    clock at each message's receipt.

    Latency of odometry k: receipt of the first command computed from it minus the
    odometry's stamp (the plant's system clock when it published it). Which odometry a
    command was computed from follows from its internals: the position of the odometry
    used is ``eta_d + e`` at the command's stamp. It includes the wait for the
    controller's next timer tick (its timer is not synchronised with the plant's),
    the control step and both transports. Its parts: ``command stamp - odometry
    stamp`` (odometry transport plus the wait for the tick) and ``command receipt -
    command stamp`` (the step, publishing and transport). Period jitter: ``|Δ - h|``
    between consecutive command stamps (the controller's clock at each step).

    ``extra``, if given, is called with the :class:`~benchmarks.processes.NodeProcesses`
    once the nodes are started: what it starts there runs beside them while measuring
    (the live view, :mod:`benchmarks.live`).

    Returns
    -------
    dict
        What :func:`latency_figures` returns, with ``load_before`` and ``load_after``
        (:func:`os.getloadavg`) and ``probe_executor``.

    """
    import rclpy

    load_before = list(os.getloadavg())
    odoms, commands, errors, samples = [], [], {}, {}
    recording = [False]
    # The measuring node spins as the nodes' executables do (the events executor): its
    # receipt of a command is the plant's, not a slower executor's.
    with NodeProcesses(executor="events") as loop:
        node = loop.add(rclpy.create_node("bench_probe", context=loop.context,
                                          start_parameter_services=False, enable_rosout=False))
        _probe_subscriptions(node, recording, odoms, commands, errors, samples)
        for name in NODES:
            loop.start(name)
        if extra is not None:
            extra(loop)
        loop.wait_for(lambda: commands, startup_timeout,
                      "the realtime nodes did not close the loop")
        loop.spin_for(warmup)
        commands.clear()
        recording[0] = True
        if say:
            say(f"      loop closed; measuring for {duration:g} s")
        loop.spin_for(duration)
        recording[0] = False
        loop.spin_pending()     # internals of the last commands
        executor_kind = loop.executor_kind
    # The mark that the loop ran (a None) comes back if nothing was recorded after it.
    commands = [command for command in commands if command is not None]
    figures = latency_figures(odoms, commands, errors, samples)
    figures["load_before"], figures["load_after"] = load_before, list(os.getloadavg())
    figures["probe_executor"] = executor_kind
    return figures


def _first_answers(odoms, odom_stamps, commands, errors, samples, period_ns):
    """
    Match each command to the odometry it was computed from, by its internals.

    Returns
    -------
    tuple
        ``{odometry index: (command stamp, command receipt)}`` of the first command
        computed from each odometry, the number of commands whose internals matched no
        odometry, and the number of commands that came without internals.

    """
    first_answer = {}
    unmatched = without_internals = 0
    for stamp, received in commands:
        if stamp not in errors or stamp not in samples:
            without_internals += 1      # a command sent without a control step
            continue
        x = samples[stamp][0] + errors[stamp][0]
        y = samples[stamp][1] + errors[stamp][1]
        index = bisect.bisect_right(odom_stamps, stamp) - 1
        found = None
        while index >= 0 and stamp - odom_stamps[index] < 20 * period_ns:
            if abs(odoms[index][2] - x) < 1e-7 and abs(odoms[index][3] - y) < 1e-7:
                found = index
                break
            index -= 1
        if found is None:
            unmatched += 1
        elif found not in first_answer:
            first_answer[found] = (stamp, received)
    return first_answer, unmatched, without_internals


def latency_figures(odoms, commands, errors, samples, period_ns=10**7):
    """
    Compute the realtime figures from what the measuring node received.

    Parameters
    ----------
    odoms : list of tuple
        ``(stamp, receipt, x, y)`` of each odometry, ns and m.
    commands : list of tuple
        ``(stamp, receipt)`` of each command, ns.
    errors, samples : dict
        The controller's ``e`` and ``eta_d`` (x, y) by stamp.
    period_ns : int
        The nominal period of the plant and the controller.

    Returns
    -------
    dict
        Counts (``commands``, ``odometries``, ``odometries_answered`` ...) and, per
        figure, a :func:`~benchmarks.stats.summary` in ms (None figures where
        there were no samples).

    """
    odoms.sort()
    commands.sort()
    odom_stamps = [o[0] for o in odoms]
    first_answer, unmatched, without_internals = _first_answers(
        odoms, odom_stamps, commands, errors, samples, period_ns)
    latency, wait, out = [], [], []
    for index, (stamp, received) in first_answer.items():
        odom_stamp = odoms[index][0]
        latency.append((received - odom_stamp) / 1e6)
        wait.append((stamp - odom_stamp) / 1e6)
        out.append((received - stamp) / 1e6)
    transport = [(received - stamp) / 1e6 for stamp, received, _, _ in odoms]
    stamps = [c[0] for c in commands]
    jitter = [abs(b - a - period_ns) / 1e6 for a, b in zip(stamps, stamps[1:])]
    plant_jitter = [abs(b - a - period_ns) / 1e6 for a, b in zip(odom_stamps, odom_stamps[1:])]
    if odoms:
        first, last = odom_stamps[0], odom_stamps[-1]
        inside = [i for i in range(len(odoms)) if first <= odoms[i][0] <= last]
    else:
        inside = []
    return {
        "commands": len(commands), "odometries": len(odoms),
        "unmatched_commands": unmatched,
        "commands_without_internals": without_internals,
        "odometries_answered": len(first_answer),
        "odometries_not_used": len(inside) - len(first_answer),
        "latency_ms": summary(latency),
        "odom_to_control_step_ms": summary(wait),
        "control_step_to_receipt_ms": summary(out),
        "odom_transport_ms": summary(transport),
        "control_period_jitter_ms": summary(jitter),
        "plant_period_jitter_ms": summary(plant_jitter),
    }
