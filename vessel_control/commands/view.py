"""
Draw one frame of the live view from a recorded run: what RViz and Foxglove showed then.

``vessel_control view RUN [--time S] [--vessel PRESET|PATH] [--thrusters PRESET|PATH]
--out FIGURE.png``

The frame is the marker node's (:class:`~vessel_control.core.view.LiveView`, the same
shapes its ``markers`` carry), rebuilt from the run's bag at simulated time ``S``: the
odometry then and the path travelled to it, the last ``reference`` horizon, command
and thruster command, with the whole ``reference/path`` behind them as the ready-made
views draw it. Drawn with matplotlib; no ROS needed.
"""

import math
import os
import sys

from vessel_control.bags.rosbag import read_bag
from vessel_control.commands.analyze import find_bag
from vessel_control.core.errors import VesselControlError
from vessel_control.messages.read import (MessageError, odometry_to_state, stamp_to_ns,
                                          trajectory_msg_to_reference, wrench_to_vector)
from vessel_control.messages.thrusters import thrusters_from_joint_state

__all__ = ["add_arguments", "draw_frame", "frame_at", "main"]

_TOPICS = ("/odom", "/reference", "/reference/path", "/cmd_wrench", "/thruster_cmd")


def _last_before(messages, t_ns):
    """Return the last message stamped at or before ``t_ns``, or None."""
    found = None
    for _, msg in messages:
        if stamp_to_ns(msg.header.stamp) > t_ns:
            break
        found = msg
    return found


def frame_at(bag, t, view):
    """
    Rebuild the live view's frame at ``t`` s of a recorded run.

    Parameters
    ----------
    bag : str
        The run's bag folder.
    t : float
        Simulated time (s), within the run's odometry.
    view : LiveView
        The view drawing it (its hull, capacities and thrusters); its trail is filled.

    Returns
    -------
    (shapes, path) : tuple of Shape, ndarray (k, 2) or None
        The frame, and the whole reference's positions (m) if the bag has them.

    Raises
    ------
    VesselControlError
        If the bag has no odometry, or none as late as ``t``.

    """
    messages = read_bag(bag, _TOPICS)
    odometry = messages.get("/odom", [])
    if not odometry:
        raise VesselControlError(f"{bag}: no /odom messages: is it a vessel_control run's bag?")
    first = stamp_to_ns(odometry[0][1].header.stamp)
    t_ns = first + int(round(t * 1e9))
    last = stamp_to_ns(odometry[-1][1].header.stamp)
    if t_ns > last:
        raise VesselControlError(f"{bag}: t = {t:g} s is after the run's last odometry, "
                                 f"{(last - first) * 1e-9:g} s")
    state = None
    for _, msg in odometry:
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp > t_ns:
            break
        if state is not None and stamp <= state[0]:
            continue                # a lockstep plant's resend of a step's odometry
        state = odometry_to_state(msg)
        view.record(state[1], state[0])
    stamp, eta, _ = state
    reference = _last_before(messages.get("/reference", []), stamp)
    command = _last_before(messages.get("/cmd_wrench", []), stamp)
    thrusters = None
    if view.layout is not None:
        message = _last_before(messages.get("/thruster_cmd", []), stamp)
        if message is not None:
            read = thrusters_from_joint_state(message, view.layout.names, thrusts=True)
            thrusters = (read.angles, read.thrusts)
    shapes = view.frame(eta, stamp,
                        None if reference is None else trajectory_msg_to_reference(reference),
                        None if command is None else wrench_to_vector(command)[0], thrusters)
    path = messages.get("/reference/path")
    points = None if not path else [
        (pose.pose.position.x, pose.pose.position.y) for pose in path[-1][1].poses]
    return shapes, points


def draw_frame(shapes, path=None, title="", margin=0.3):
    """
    Return a matplotlib Figure of a frame's shapes (and the whole reference ``path``).

    Polylines are drawn as lines of their colour, arrows as arrows, the text above the
    axes; the axes span the shapes but the trail and the path, with ``margin`` of their
    size around them, equal in x and y (m).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    figure, ax = plt.subplots(figsize=(7.5, 6.0))
    if path is not None:
        points = np.asarray(path)
        ax.plot(points[:, 0], points[:, 1], color=(0.1, 0.65, 0.2), lw=0.8, ls="--",
                label="reference/path")
    labels = {"hull": "vessel", "desired": "desired pose", "ahead": "reference ahead",
              "trail": "path travelled", "force": "commanded force (X, Y)",
              "moment": "commanded moment N"}
    labels["thruster"] = "thrusters (grey: at a limit)"
    framed, text, labelled = [], "", set()
    for shape in shapes:
        points = shape.points
        kind = shape.name.split("/")[0]
        label = None if kind in labelled else labels.get(kind)
        labelled.add(kind)
        if shape.kind == "text":
            text = shape.text
            continue
        if shape.name not in ("trail",):
            framed.append(points)
        if shape.kind == "arrow":
            start, end = points
            ax.annotate("", xy=end, xytext=start, arrowprops={
                "arrowstyle": "-|>", "color": shape.colour, "lw": 2.0, "mutation_scale": 14})
            ax.plot([], [], color=shape.colour, lw=2.0, label=label)
            continue
        if shape.kind == "loop":
            points = np.vstack([points, points[:1]])
        ax.plot(points[:, 0], points[:, 1], color=shape.colour,
                lw=2.2 if shape.name in ("hull", "ahead") else 1.4, label=label)
    if framed:
        box = np.vstack(framed)
        low, high = box.min(axis=0), box.max(axis=0)
        centre, half = 0.5 * (low + high), 0.5 * max(high - low) * (1.0 + margin)
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x (east) [m]")
    ax.set_ylabel("y (north) [m]")
    ax.grid(True, lw=0.3)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.85)
    ax.set_title(f"{title}\n{text}" if title else text, fontsize=10)
    return figure


def add_arguments(parser):
    """Arguments of ``vessel_control view``."""
    parser.add_argument("run", help="a run folder of vessel_control run (or its bag folder)")
    parser.add_argument("--time", type=float, default=None, metavar="S",
                        help="simulated time of the frame, from the first odometry (default: "
                             "the middle of the run)")
    parser.add_argument("--vessel", metavar="PRESET|PATH", default=None,
                        help="vessel description for the hull and the arrows, as the plant's "
                             "(default: the marker node's hull.* defaults, the paper's vessel)")
    parser.add_argument("--thrusters", metavar="PRESET|PATH", default=None,
                        help="thruster layout whose thruster_cmd is drawn")
    parser.add_argument("--out", required=True, metavar="FIGURE.png", help="the PNG to write")
    parser.set_defaults(func=main)


def main(args):
    """``vessel_control view``: returns the exit status."""
    from vessel_control.commands.figures import save
    from vessel_control.params.live import marker_settings

    values = {key: value for key, value in (("vessel", args.vessel),
                                            ("thrusters", args.thrusters)) if value}
    try:
        bag = find_bag(args.run)
        view = marker_settings(values).view()
        if args.time is None:
            odometry = read_bag(bag, ("/odom",)).get("/odom", [])
            span = (stamp_to_ns(odometry[-1][1].header.stamp) -
                    stamp_to_ns(odometry[0][1].header.stamp)) * 1e-9 if odometry else 0.0
            args.time = 0.5 * span
        if not (math.isfinite(args.time) and args.time >= 0.0):
            raise VesselControlError(f"--time must be a finite number >= 0 (s), got {args.time}")
        shapes, path = frame_at(bag, args.time, view)
        folder = os.path.dirname(os.path.abspath(args.out))
        os.makedirs(folder, exist_ok=True)
        save(draw_frame(shapes, path, title=f"{os.path.basename(os.path.normpath(args.run))}, "
                                            f"t = {args.time:g} s"), args.out)
    except (FileNotFoundError, VesselControlError, MessageError) as exc:
        print(f"vessel_control view: error: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {args.out}")
    return 0
