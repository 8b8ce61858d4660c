"""
What a live view of the vessel draws, as plain geometry in the Earth frame (numpy only).

A view is a tuple of :class:`Shape`: polylines, arrows and one text, each with its points
in the Earth-fixed frame (``odom``, REP 103: x east, y north; m) and an RGBA colour. The
marker node turns them into ``visualization_msgs/Marker``s and the package's plotting draws
the same shapes with matplotlib, so a picture of the view is what RViz and Foxglove show.

:class:`LiveView` keeps what a view needs between frames (the path travelled, bounded;
the largest force and thrusts seen, for arrows without a capacity) and builds a frame
from the latest pose, reference, command and thrusters:

- ``hull``: the hull's outline at the vessel's pose, to scale (length L by beam B);
- ``desired``: the same outline at the desired pose ``eta_d(t)``;
- ``ahead``: the reference's positions from ``t`` to the end of its horizon;
- ``trail``: the positions travelled (at most ``trail_points``, ``trail_spacing`` apart);
- ``force``: the commanded force ``(X, Y)`` as an arrow from the vessel's origin, one hull
  length at the force capacity; ``moment``: the commanded yaw moment ``N`` as an arc
  about the origin, 270 degrees at the moment capacity (counter-clockwise for N > 0);
- ``thruster/<name>``: each thruster's thrust as an arrow from its position along the
  direction it pushes the hull, ``thruster_length`` at its largest thrust, grey at its
  limit;
- ``errors``: text with the tracking errors ``e = eta - eta_d`` of (19) (m, m, deg) and
  the time since the first pose recorded.
"""

from collections import deque
from dataclasses import dataclass
import math

import numpy as np

from vessel_control.core.errors import ParameterError, ShapeError
from vessel_control.core.validate import as_vector, POSITIVE, POSITIVE_OR_INF, scalar
from vessel_control.core.vessel.model import wrap_angle

__all__ = ["COLOURS", "LIMIT_FRACTION", "LiveView", "Shape", "arrow_length", "error_text",
           "hull_outline", "to_earth", "tracking_error"]

#: RGBA colours (0..1) of the view's shapes; ``limit`` is a thruster at its limit.
COLOURS = {"hull": (0.05, 0.25, 0.6, 1.0), "desired": (0.1, 0.65, 0.2, 0.8),
           "ahead": (0.1, 0.65, 0.2, 1.0), "trail": (0.3, 0.3, 0.3, 0.7),
           "force": (0.85, 0.1, 0.1, 1.0), "moment": (0.85, 0.1, 0.1, 1.0),
           "thruster": (1.0, 0.55, 0.0, 1.0), "limit": (0.55, 0.55, 0.55, 1.0),
           "errors": (0.0, 0.0, 0.0, 1.0)}
#: A thrust at or above this fraction of its thruster's limit is drawn as at the limit.
LIMIT_FRACTION = 0.999
#: Fraction of the hull's length taken by the bow's taper.
_BOW = 0.3
#: Points along each side of the bow's curve.
_BOW_POINTS = 8
#: The arc of the moment: degrees at the capacity, radius in hull lengths, points.
_ARC_DEGREES, _ARC_RADIUS, _ARC_POINTS = 270.0, 0.3, 24


@dataclass(frozen=True)
class Shape:
    """
    One thing the view draws.

    Attributes
    ----------
    name : str
        ``hull``, ``desired``, ``ahead``, ``trail``, ``force``, ``moment``,
        ``thruster/<name>`` or ``errors``.
    kind : {"loop", "line", "arrow", "text"}
        A closed polyline, an open one, an arrow from ``points[0]`` to ``points[1]``, or
        text at ``points[0]``.
    points : ndarray, shape (k, 2)
        Earth-frame positions (m).
    colour : tuple of 4 float
        RGBA, each in [0, 1].
    width : float
        Line width, arrow shaft diameter or text height (m).
    text : str
        The text of a ``text`` shape.

    """

    name: str
    kind: str
    points: np.ndarray
    colour: tuple
    width: float
    text: str = ""


def hull_outline(length, beam):
    """
    Return the hull's outline in the body frame: a transom stern and a tapered bow.

    Parameters
    ----------
    length, beam : float
        L and B (m), > 0; the outline spans x in [-L/2, L/2] and y in [-B/2, B/2].

    Returns
    -------
    ndarray, shape (k, 2)
        ``base_link`` points (x forward, y left; m), counter-clockwise from the stern's
        starboard corner, not repeating the first.

    """
    length = scalar("length", length, POSITIVE)
    beam = scalar("beam", beam, POSITIVE)
    half_l, half_b = 0.5 * length, 0.5 * beam
    shoulder = half_l - _BOW * length
    # The bow: y = half_b (1 - s^2) over s in [0, 1] from the shoulder to the stem.
    s = np.linspace(0.0, 1.0, _BOW_POINTS + 1)
    bow_x = shoulder + s * (half_l - shoulder)
    bow_y = half_b * (1.0 - s ** 2)
    starboard = np.column_stack([bow_x, -bow_y])
    port = np.column_stack([bow_x[::-1], bow_y[::-1]])[1:]
    return np.vstack([[[-half_l, -half_b]], starboard, port, [[-half_l, half_b]]])


def to_earth(points, eta):
    """
    Return body-frame points ``(k, 2)`` placed at the pose ``eta = [x, y, psi]`` (m, rad).

    ``p_E = [x, y] + R(psi) p_b``, the planar part of (2).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(eta[2]), math.sin(eta[2])
    return np.column_stack([eta[0] + c * points[:, 0] - s * points[:, 1],
                            eta[1] + s * points[:, 0] + c * points[:, 1]])


def arrow_length(value, reference, full_length, cap=1.5):
    """
    Return ``full_length * |value| / reference``, at most ``cap * full_length``.

    ``reference`` is the magnitude drawn ``full_length`` long (a capacity, or the largest
    seen); 0 or less draws nothing.
    """
    if not reference > 0.0 or not math.isfinite(value):
        return 0.0
    return full_length * min(abs(value) / reference, cap)


def tracking_error(eta, reference, t_ns):
    """
    Return ``e = eta - eta_d(t)`` of (19), ``e_psi`` wrapped to (-pi, pi], shape (3,).

    ``reference`` is a :class:`~vessel_control.core.reference.grid.SampledReference` that
    covers ``t_ns`` (ns).
    """
    e = np.asarray(eta, dtype=float) - reference.sample(t_ns)[0]
    e[2] = wrap_angle(float(e[2]))
    return e


def error_text(e, t=None):
    """Return the text of the tracking errors ``e = [e_x (m), e_y (m), e_psi (rad)]``."""
    head = "" if t is None else f"t {t:.1f} s  "
    return (f"{head}e_x {e[0]:+.3f} m  e_y {e[1]:+.3f} m  "
            f"e_psi {math.degrees(e[2]):+.2f} deg")


class LiveView:
    """
    The frames of a live view of one vessel (see the module's list of shapes).

    Parameters
    ----------
    length, beam : float
        The hull's L and B (m), > 0.
    tau_max : array_like, shape (3,)
        The force and moment capacities (N, N, N m), > 0, inf where none is known: the
        force arrow is one hull length at ``max(X, Y)``, the moment's arc 270 degrees at
        ``N``; without a capacity, at the largest magnitude seen so far.
    layout : ThrusterLayout, optional
        The thrusters drawn from :meth:`frame`'s ``thrusters``.
    trail_points : int
        Most positions kept in the path travelled, >= 2.
    trail_spacing : float
        Least distance (m) between kept positions, >= 0.
    thruster_length : float
        Length (m) of a thruster's arrow at its largest thrust; by default a quarter of L.

    """

    def __init__(self, length, beam, tau_max=(math.inf,) * 3, layout=None, trail_points=500,
                 trail_spacing=0.0, thruster_length=None):
        self.length = scalar("length", length, POSITIVE)
        self.beam = scalar("beam", beam, POSITIVE)
        tau_max = np.asarray(tau_max, dtype=float)
        if tau_max.shape != (3,):
            raise ShapeError(f"tau_max must have shape (3,), got shape {tau_max.shape}")
        self.tau_max = np.array([POSITIVE_OR_INF.check(f"tau_max[{i}]", float(x))
                                 for i, x in enumerate(tau_max)])
        if isinstance(trail_points, bool) or not isinstance(trail_points, (int, np.integer)) \
                or trail_points < 2:
            raise ParameterError(f"trail_points must be an integer >= 2, got {trail_points!r}")
        if not (math.isfinite(trail_spacing) and trail_spacing >= 0.0):
            raise ParameterError(f"trail_spacing must be finite and >= 0 (m), got "
                                 f"{trail_spacing!r}")
        self.layout = layout
        self.trail_spacing = float(trail_spacing)
        self.thruster_length = scalar("thruster_length", 0.25 * self.length
                                      if thruster_length is None else thruster_length, POSITIVE)
        self.outline = hull_outline(self.length, self.beam)
        self.trail = deque(maxlen=int(trail_points))
        #: The first stamp recorded (ns): the errors' text counts time from it.
        self.origin_ns = None
        # The largest magnitudes seen: the reference where no capacity is known.
        self._largest = {"force": 0.0, "moment": 0.0}
        self._largest_thrust = None if layout is None else np.zeros(len(layout))

    def record(self, eta, t_ns=None):
        """
        Add the position of ``eta`` to the path travelled, if far enough from the last.

        The first stamp ``t_ns`` (ns) recorded is the time origin of the errors' text.
        """
        if self.origin_ns is None and t_ns is not None:
            self.origin_ns = int(t_ns)
        point = (float(eta[0]), float(eta[1]))
        if not (math.isfinite(point[0]) and math.isfinite(point[1])):
            return
        if self.trail and math.hypot(point[0] - self.trail[-1][0],
                                     point[1] - self.trail[-1][1]) < self.trail_spacing:
            return
        self.trail.append(point)

    def _reference(self, key, capacity, value):
        self._largest[key] = max(self._largest[key], abs(value))
        return capacity if math.isfinite(capacity) else self._largest[key]

    def frame(self, eta, t_ns=None, reference=None, tau=None, thrusters=None):
        """
        Return the shapes of one frame, a tuple of :class:`Shape`.

        Parameters
        ----------
        eta : array_like, shape (3,)
            The vessel's pose ``[x, y, psi]`` (m, m, rad, Earth frame).
        t_ns : int, optional
            The pose's stamp (ns): where the reference is read.
        reference : SampledReference, optional
            The latest horizon of the reference; ``desired``, ``ahead`` and ``errors``
            need it to cover ``t_ns``.
        tau : array_like, shape (3,), optional
            The commanded body-frame wrench ``[X, Y, N]`` (N, N, N m).
        thrusters : tuple of (angles, thrusts), optional
            Each thruster's direction (rad, ``base_link``) and thrust (N, negative astern),
            shape (n,) each, in the layout's order.

        """
        eta = np.asarray(eta, dtype=float)
        length = self.length
        shapes = [Shape("hull", "loop", to_earth(self.outline, eta), COLOURS["hull"],
                        0.02 * length)]
        if len(self.trail) >= 2:
            shapes.append(Shape("trail", "line", np.array(self.trail), COLOURS["trail"],
                                0.01 * length))
        if reference is not None and t_ns is not None and reference.covers(t_ns):
            eta_d = reference.sample(t_ns)[0]
            ahead = reference.eta[reference.times_ns >= t_ns, 0:2]
            shapes.append(Shape("desired", "loop", to_earth(self.outline, eta_d),
                                COLOURS["desired"], 0.015 * length))
            shapes.append(Shape("ahead", "line", np.vstack([eta_d[0:2], ahead]),
                                COLOURS["ahead"], 0.03 * length))
            e = tracking_error(eta, reference, t_ns)
            shapes.append(Shape("errors", "text", eta[None, 0:2] + [[0.0, 0.9 * length]],
                                COLOURS["errors"], 0.12 * length,
                                error_text(e, (t_ns - (self.origin_ns or 0)) * 1e-9)))
        if tau is not None:
            shapes += self._wrench(eta, np.asarray(tau, dtype=float))
        if thrusters is not None and self.layout is not None:
            shapes += self._thrusters(eta, *thrusters)
        return tuple(shapes)

    def _wrench(self, eta, tau):
        length, shapes = self.length, []
        force = math.hypot(tau[0], tau[1])
        reach = arrow_length(force, self._reference(
            "force", max(self.tau_max[0], self.tau_max[1]), force), length)
        if reach > 0.0:
            direction = np.array([tau[0], tau[1]]) / force
            shapes.append(Shape("force", "arrow", to_earth([[0.0, 0.0], reach * direction],
                                                           eta), COLOURS["force"],
                                0.04 * length))
        sweep = math.radians(_ARC_DEGREES) * arrow_length(
            tau[2], self._reference("moment", self.tau_max[2], tau[2]), 1.0) * \
            math.copysign(1.0, tau[2])
        if sweep != 0.0:
            # Starting at the bow's side of the origin, turning the way N turns the hull.
            angles = np.linspace(0.0, sweep, _ARC_POINTS)
            radius = _ARC_RADIUS * length
            arc = radius * np.column_stack([np.cos(angles), np.sin(angles)])
            shapes.append(Shape("moment", "line", to_earth(arc, eta), COLOURS["moment"],
                                0.02 * length))
        return shapes

    def _thrusters(self, eta, angles, thrusts):
        layout = self.layout
        angles = as_vector("thruster angles", angles, len(layout))
        thrusts = as_vector("thrusts", thrusts, len(layout))
        self._largest_thrust = np.maximum(self._largest_thrust, np.abs(thrusts))
        shapes = []
        for i, name in enumerate(layout.names):
            limit = layout.thrust_max[i] if thrusts[i] >= 0.0 else -layout.thrust_min[i]
            at_limit = math.isfinite(limit) and abs(thrusts[i]) >= LIMIT_FRACTION * limit
            reference = limit if math.isfinite(limit) else self._largest_thrust[i]
            reach = arrow_length(thrusts[i], reference, self.thruster_length, cap=1.0)
            # The force on the hull: along the thruster's direction, backwards astern.
            direction = math.copysign(1.0, thrusts[i]) * np.array(
                [math.cos(angles[i]), math.sin(angles[i])])
            base = np.array([layout.x[i], layout.y[i]])
            shapes.append(Shape(f"thruster/{name}", "arrow",
                                to_earth([base, base + reach * direction], eta),
                                COLOURS["limit" if at_limit else "thruster"],
                                0.03 * self.length))
        return shapes
