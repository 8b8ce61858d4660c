"""
The plant's odom -> base_link transform on ``/tf``, where ``tf2_msgs`` is installed.

The PyPI builds of ROS 2 carry no ``tf2_msgs``; a ROS 2 install does. Without it the
plant broadcasts nothing (the live view's markers are in the odometry's frame and need no
transform). With it, every step's true pose goes out as a ``tf2_msgs/TFMessage``
serialized by :func:`~vessel_control.messages.cdr.pose_transform_to_cdr` (QoS of
``tf2_ros.TransformBroadcaster``: depth 100, reliable, volatile).
"""

from vessel_control.messages.cdr import pose_transform_to_cdr
from vessel_control.nodes.qos import QUIET_PUBLISHER

try:
    from tf2_msgs.msg import TFMessage
except ImportError:          # the PyPI builds of ROS 2
    TFMessage = None

__all__ = ["OdomTransform", "TF_DEPTH", "odom_transform"]

#: The depth of tf2_ros's TransformBroadcaster.
TF_DEPTH = 100


class OdomTransform:
    """Broadcasts ``frame_id`` -> ``child_frame_id`` on ``/tf`` from a node."""

    def __init__(self, node, frame_id, child_frame_id, message_class=None):
        self._publisher = node.create_publisher(message_class or TFMessage, "/tf", TF_DEPTH,
                                                event_callbacks=QUIET_PUBLISHER)
        self.frame_id, self.child_frame_id = frame_id, child_frame_id

    def send(self, eta, stamp_ns):
        """Broadcast the pose ``eta = [x, y, psi]`` (m, rad) at ``stamp_ns`` (ns)."""
        self._publisher.publish(pose_transform_to_cdr(eta, stamp_ns, self.frame_id,
                                                      self.child_frame_id))


def odom_transform(node, frame_id, child_frame_id):
    """Return an :class:`OdomTransform` of ``node``, or None where tf2_msgs is missing."""
    if TFMessage is None:
        return None
    return OdomTransform(node, frame_id, child_frame_id)
