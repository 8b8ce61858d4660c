"""vessel_markers in-process: the markers of a known pose, reference, command and thrusters."""

import math

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from vessel_control.core.reference.grid import ReferenceGrid
from vessel_control.core.reference.trajectories import EllipseTrajectory
from vessel_control.core.view import COLOURS
from vessel_control.messages.cdr import planar_wrench_to_cdr, state_to_odometry_cdr
from vessel_control.messages.horizon_cdr import reference_to_trajectory_cdr
from vessel_control.messages.thrusters import thrusters_to_joint_state
from vessel_control.nodes.qos import LATCHED
from vessel_control.nodes.vessel_markers import ERROR_NAMES, VesselMarkers
from vessel_control.params.thrusters import load_thrusters
from vessel_control.params.vessels import load_vessel

#: The supply vessel (L = 76.2 m, B = 18 m, tau_max of its six thrusters).
SUPPLY = load_vessel("supply")
LAYOUT = load_thrusters("supply")
T_NS = 2_000_000_000
ETA = np.array([12.0, -4.0, 0.4])
TRAJECTORY = EllipseTrajectory()
#: Half the force capacity along X, a quarter of the moment capacity.
TAU = np.array([0.5 * SUPPLY.tau_max[0], 0.0, 0.25 * SUPPLY.tau_max[2]])
#: tunnel_1 at half its thrust, main_port at its limit, the others at rest.
THRUSTS = np.zeros(len(LAYOUT))
THRUSTS[LAYOUT.names.index("tunnel_1")] = 0.5 * LAYOUT.thrust_max[0]
THRUSTS[LAYOUT.names.index("main_port")] = LAYOUT.thrust_max[LAYOUT.names.index("main_port")]


def body(points, eta=ETA):
    """Earth-frame points (k, 2) seen from the body frame at ``eta``."""
    c, s = math.cos(eta[2]), math.sin(eta[2])
    d = np.asarray(points) - eta[0:2]
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def xy(marker):
    return np.array([[p.x, p.y] for p in marker.points])


@pytest.fixture
def drawn(ros):
    """Return the markers and errors of the known inputs: ``(markers by name, errors)``."""
    arrays = ros.collect(MarkerArray, "markers", 10)
    errors = ros.collect(JointState, "vessel_markers/errors", 10)
    node = ros.start(VesselMarkers, {"vessel": "supply", "thrusters": "supply",
                                     "rate_hz": 50.0})
    reference = ros.publisher(MultiDOFJointTrajectory, "reference", LATCHED)
    odom = ros.publisher(Odometry, "odom")
    command = ros.publisher(WrenchStamped, "cmd_wrench")
    thrusters = ros.publisher(JointState, "thruster_cmd")
    window = ReferenceGrid(TRAJECTORY, 0, 100.0).window(T_NS - 50_000_000, T_NS + 300_000_000)
    reference.publish(reference_to_trajectory_cdr(window, "odom", "base_link"))
    odom.publish(state_to_odometry_cdr(ETA, np.zeros(3), T_NS, "odom", "base_link"))
    command.publish(planar_wrench_to_cdr(TAU, T_NS, "base_link"))
    thrusters.publish(thrusters_to_joint_state(LAYOUT.names, T_NS, "base_link",
                                               np.zeros(len(LAYOUT)), LAYOUT.angles0, THRUSTS))

    def complete():
        return arrays and errors and {"desired", "force"} <= {
            m.ns for m in arrays[-1].markers} and any(
            m.ns.startswith("thruster/") for m in arrays[-1].markers)
    assert ros.spin_until(complete, timeout=10.0), f"{len(arrays)} arrays, {node.frames} frames"
    markers = arrays[-1].markers
    assert markers[0].action == Marker.DELETEALL
    return {m.ns: m for m in markers[1:]}, errors[-1]


def test_the_hull_is_drawn_to_scale_at_the_odometry_s_pose(drawn):
    markers, _ = drawn
    hull = markers["hull"]
    assert (hull.type, hull.header.frame_id) == (Marker.LINE_STRIP, "odom")
    assert hull.header.stamp.sec == 2 and hull.header.stamp.nanosec == 0
    outline = body(xy(hull))
    np.testing.assert_allclose(outline.min(axis=0), [-76.2 / 2, -18.0 / 2], atol=1e-9)
    np.testing.assert_allclose(outline.max(axis=0), [76.2 / 2, 18.0 / 2], atol=1e-9)
    np.testing.assert_allclose(outline[0], outline[-1])          # closed


def test_the_desired_pose_and_the_reference_ahead_come_from_the_horizon(drawn):
    markers, errors = drawn
    eta_d = TRAJECTORY.sample(T_NS * 1e-9)[0]
    desired = body(xy(markers["desired"]), eta_d)
    np.testing.assert_allclose(desired.max(axis=0), [76.2 / 2, 18.0 / 2], atol=1e-9)
    ahead = xy(markers["ahead"])
    # From eta_d(t) to the horizon's end, t + 0.3 s, every 10 ms.
    expected = [TRAJECTORY.sample(T_NS * 1e-9 + j / 100.0)[0][0:2] for j in range(31)]
    np.testing.assert_allclose(ahead, [eta_d[0:2]] + expected, atol=1e-9)
    e = ETA - eta_d
    e[2] = math.remainder(e[2], 2 * math.pi)
    assert list(errors.name) == list(ERROR_NAMES)
    np.testing.assert_allclose(errors.position, [*e, 0.05, -0.05], atol=1e-12)
    assert f"e_x {e[0]:+.3f} m" in markers["errors"].text


def test_the_force_arrow_and_the_thrusters_are_scaled_to_their_capacity(drawn):
    markers, _ = drawn
    force = markers["force"]
    assert force.type == Marker.ARROW
    start, end = body(xy(force))
    # Half of X's capacity: half a hull length, forward.
    np.testing.assert_allclose(start, [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(end, [0.5 * 76.2, 0.0], atol=1e-9)
    tunnel = body(xy(markers["thruster/tunnel_1"]))
    # Half its thrust: half of a quarter hull length, from x = 30 m, to starboard.
    np.testing.assert_allclose(tunnel, [[30.0, 0.0], [30.0, -0.5 * 0.25 * 76.2]], atol=1e-9)
    port = markers["thruster/main_port"]
    np.testing.assert_allclose(body(xy(port)), [[0.0, 8.0], [0.25 * 76.2, 8.0]], atol=1e-9)
    grey = [port.color.r, port.color.g, port.color.b, port.color.a]
    np.testing.assert_allclose(grey, COLOURS["limit"], atol=1e-6)    # at its limit
    colour = markers["thruster/tunnel_1"].color
    np.testing.assert_allclose([colour.r, colour.g, colour.b, colour.a], COLOURS["thruster"],
                               atol=1e-6)
    # A quarter of N's capacity: a quarter of 270 degrees, counter-clockwise.
    arc = body(xy(markers["moment"]))
    swept = math.atan2(arc[-1, 1], arc[-1, 0]) - math.atan2(arc[0, 1], arc[0, 0])
    assert swept == pytest.approx(math.radians(0.25 * 270.0))


def test_nothing_is_drawn_while_nobody_subscribes(ros):
    node = ros.start(VesselMarkers, {"rate_hz": 50.0})
    odom = ros.probe.create_publisher(Odometry, "odom", 10)
    ros.spin_for(0.2)
    odom.publish(state_to_odometry_cdr(ETA, np.zeros(3), T_NS, "odom", "base_link"))
    ros.spin_until(lambda: node.pose is not None, timeout=5.0)
    ros.spin_for(0.2)
    assert node.pose is not None and node.frames == 0


@pytest.mark.parametrize("overrides, message", [
    ({"vessel": "tanker"}, "vessel: 'tanker' is neither a preset"),
    ({"thrusters": "nowhere.yaml"}, "thrusters: "),
    ({"hull.beam": 0.0}, "hull.beam"),
    ({"rate_hz": -1.0}, "rate_hz"),
])
def test_bad_parameters_are_refused_naming_them(ros, overrides, message):
    with pytest.raises(Exception, match=message):
        ros.start(VesselMarkers, overrides)
