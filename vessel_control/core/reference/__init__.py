"""The desired trajectory: analytic trajectories, and a reference sampled on a time grid."""

__all__ = []
