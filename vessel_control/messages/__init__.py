"""ROS messages and the core's arrays: reading fields and building messages."""

__all__ = []
