"""
The live view's nodes: the marker node's and the live bridge's parameters and settings.

``vessel_markers`` draws the vessel (:class:`~vessel_control.core.view.LiveView`) from a
vessel description's length, beam and capacity (``vessel``, as the plant's parameter of
that name) or from ``hull.*`` and ``tau_max``; ``live_bridge`` serves topics over the
Foxglove WebSocket protocol. Both run on wall-clock timers of their own, whatever the
run's clock. No rclpy.
"""

from dataclasses import dataclass
import math

from vessel_control.core.errors import ParameterError
from vessel_control.core.validate import NON_NEGATIVE, POSITIVE, POSITIVE_OR_INF, Range
from vessel_control.core.view import LiveView
from vessel_control.params.schema import checked_values, named, spec
from vessel_control.params.thrusters import load_thrusters
from vessel_control.params.vessels import load_vessel

__all__ = ["BRIDGE_NODE", "BRIDGE_PARAMETERS", "BridgeSettings", "DEFAULT_PORT",
           "MARKERS_NODE", "MARKER_PARAMETERS", "MarkerSettings", "bridge_settings",
           "marker_settings"]

MARKERS_NODE = "vessel_markers"
BRIDGE_NODE = "live_bridge"
#: The Foxglove app's default WebSocket port.
DEFAULT_PORT = 8765

MARKER_PARAMETERS = (
    spec("rate_hz", 10.0,
         "markers published per second of wall-clock time (a steady timer, whatever the "
         "run's clock)", POSITIVE, read_only=True),
    spec("vessel", "",
         "vessel description, a preset of config/vessels (paper, supply, cybership2) or a "
         "file's path, as the plant's: its length, beam and tau_max ('' = hull.* and "
         "tau_max)", read_only=True),
    spec("hull.length", 1.0,
         "hull length L drawn (m); the default is the paper's vessel in bis (L = 1)",
         POSITIVE, read_only=True),
    spec("hull.beam", 0.2362,
         "hull beam B drawn (m); also used for a vessel description without a beam",
         POSITIVE, read_only=True),
    spec("tau_max", [math.inf, math.inf, math.inf],
         "capacity [X (N), Y (N), N (N m)] drawn one hull length (force) or 270 deg (moment) "
         "long; .inf: the largest magnitude seen so far", POSITIVE_OR_INF, length=3,
         read_only=True),
    spec("thrusters", "",
         "thruster layout (a preset of config/thrusters or a file's path) whose thruster_cmd "
         "is drawn, one arrow per thruster ('' = none)", read_only=True),
    spec("trail.points", 500, "most positions kept in the path travelled", Range(2),
         read_only=True),
    spec("trail.spacing", 0.0, "least distance between kept positions of that path (m)",
         NON_NEGATIVE, read_only=True),
    spec("band", 0.05,
         "half-width of the error band published with the errors on ~/errors (the "
         "settling tolerance; m and rad)", POSITIVE, read_only=True),
)

BRIDGE_PARAMETERS = (
    spec("port", DEFAULT_PORT, "TCP port of the WebSocket server (0: any free port)",
         Range(0, 65535), read_only=True),
    spec("address", "127.0.0.1",
         "address the server listens on (0.0.0.0: every interface)", read_only=True),
    spec("topics", ["all"],
         "topics served, each name or name:pkg/msg/Type; ['all']: every topic of the graph "
         "whose type is known", read_only=True),
    spec("poll_rate_hz", 30.0,
         "how often (wall-clock Hz) the bridge takes what its subscriptions hold: between "
         "two polls at most queue_depth messages a topic are kept, older ones dropped",
         POSITIVE, read_only=True),
    spec("queue_depth", 5, "messages a topic's subscription holds between two polls",
         Range(1), read_only=True),
    spec("discovery_period", 1.0, "seconds between looks at the graph for new topics",
         POSITIVE, read_only=True),
)


@dataclass(frozen=True)
class MarkerSettings:
    """Everything the marker node needs, validated."""

    rate_hz: float
    length: float
    beam: float
    tau_max: tuple
    layout: object          # ThrusterLayout or None
    trail_points: int
    trail_spacing: float
    band: float

    def view(self):
        """Return a new :class:`~vessel_control.core.view.LiveView` of these settings."""
        return LiveView(self.length, self.beam, self.tau_max, layout=self.layout,
                        trail_points=self.trail_points, trail_spacing=self.trail_spacing)


def marker_settings(values):
    """:class:`MarkerSettings` from a mapping of marker node parameter values."""
    v = checked_values(MARKER_PARAMETERS, values)
    length, beam, tau_max = v["hull.length"], v["hull.beam"], tuple(v["tau_max"])
    if v["vessel"].strip():
        with named("vessel: "):
            vessel = load_vessel(v["vessel"])
        length, beam, tau_max = vessel.length, vessel.beam or beam, vessel.tau_max
    layout = None
    if v["thrusters"].strip():
        with named("thrusters: "):
            layout = load_thrusters(v["thrusters"])
    settings = MarkerSettings(rate_hz=v["rate_hz"], length=length, beam=beam, tau_max=tau_max,
                              layout=layout, trail_points=v["trail.points"],
                              trail_spacing=v["trail.spacing"], band=v["band"])
    settings.view()             # what the core refuses
    return settings


@dataclass(frozen=True)
class BridgeSettings:
    """Everything the live bridge needs, validated."""

    port: int
    address: str
    topics: tuple           # ((name, type or None), ...); empty: every topic
    poll_rate_hz: float
    queue_depth: int
    discovery_period: float


def bridge_settings(values):
    """:class:`BridgeSettings` from a mapping of live bridge parameter values."""
    v = checked_values(BRIDGE_PARAMETERS, values)
    if not v["address"].strip():
        raise ParameterError("address must not be empty (127.0.0.1: this machine only)")
    entries = list(v["topics"])
    if "all" in entries and len(entries) > 1:
        raise ParameterError(f"topics: 'all' cannot be combined with other entries, got "
                             f"{entries}")
    topics = []
    for entry in entries:
        if entry == "all":
            continue
        name, _, msgtype = entry.partition(":")
        if not name.strip():
            raise ParameterError(f"topics: empty topic name in {entry!r}")
        msgtype = msgtype.strip() or None
        if msgtype is not None and msgtype.count("/") != 2:
            raise ParameterError(f"topics: the type of {name.strip()!r} must read "
                                 f"pkg/msg/Type, got {msgtype!r}")
        topics.append((name.strip(), msgtype))
    return BridgeSettings(port=v["port"], address=v["address"].strip(), topics=tuple(topics),
                          poll_rate_hz=v["poll_rate_hz"], queue_depth=v["queue_depth"],
                          discovery_period=v["discovery_period"])
