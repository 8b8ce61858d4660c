"""
The numerical core: model, disturbances, trajectories, control laws, simulation, metrics.

Imports numpy and scipy only: nothing of ROS and nothing from the package's other folders,
so that every law and every figure can be computed, tested and studied without a ROS graph.
"""

__all__ = []
