"""ROS 2 nodes of vessel_control: thin translations between messages and the core."""

__all__ = []
