"""
rosbag2 bags written and read with rosbags, and the rows of a run rebuilt from them.

Imports the core and :mod:`vessel_control.messages.read` only: no rclpy, no message
packages, so that recorded runs can be analysed where ROS is not installed.
"""

__all__ = []
