"""
The live view's shapes as ``visualization_msgs/MarkerArray``.

Each :class:`~vessel_control.core.view.Shape` becomes one marker in the Earth frame (the
odometry's ``frame_id``, so neither RViz nor Foxglove needs a transform), its namespace
the shape's name: a closed or open polyline a ``LINE_STRIP``, an arrow an ``ARROW`` from
its two points, the errors a ``TEXT_VIEW_FACING``. Every array starts with a
``DELETEALL``, so a shape that is gone from a frame (no reference yet) is gone from the
view too.
"""

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from vessel_control.messages.build import ns_to_stamp

__all__ = ["MARKER_TYPES", "shapes_to_markers"]

#: The marker type of each kind of shape.
MARKER_TYPES = {"loop": Marker.LINE_STRIP, "line": Marker.LINE_STRIP, "arrow": Marker.ARROW,
                "text": Marker.TEXT_VIEW_FACING}


def _marker(shape, stamp, frame_id):
    marker = Marker(ns=shape.name, id=0, type=MARKER_TYPES[shape.kind], action=Marker.ADD)
    marker.header.stamp = stamp
    marker.header.frame_id = frame_id
    marker.pose.orientation.w = 1.0
    r, g, b, a = shape.colour
    marker.color = ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))
    points = shape.points.tolist()
    if shape.kind == "loop":
        points.append(points[0])
    if shape.kind == "text":
        marker.pose.position.x, marker.pose.position.y = points[0]
        marker.scale.z = float(shape.width)
        marker.text = shape.text
        return marker
    marker.points = [Point(x=x, y=y, z=0.0) for x, y in points]
    if shape.kind == "arrow":
        # Shaft diameter, head diameter, head length (0: RViz's default share).
        marker.scale.x, marker.scale.y = float(shape.width), 2.0 * float(shape.width)
    else:
        marker.scale.x = float(shape.width)
    return marker


def shapes_to_markers(shapes, stamp_ns, frame_id):
    """
    Return the ``MarkerArray`` of ``shapes`` (a frame of the live view).

    Parameters
    ----------
    shapes : sequence of Shape
        Earth-frame shapes (:meth:`~vessel_control.core.view.LiveView.frame`).
    stamp_ns : int
        ``header.stamp`` of every marker (ns): the odometry's.
    frame_id : str
        The Earth-fixed frame of the shapes' points.

    """
    stamp = ns_to_stamp(stamp_ns)
    clear = Marker(action=Marker.DELETEALL)
    clear.header.stamp = stamp
    clear.header.frame_id = frame_id
    return MarkerArray(markers=[clear] + [_marker(shape, stamp, frame_id) for shape in shapes])
