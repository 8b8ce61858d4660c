"""Robustness studies: sweeps of trials over model mismatch, disturbances and loop timing."""

__all__ = []
