"""
Many trials of the offline sampled loop advanced together as arrays, for studies.

:func:`simulate_batch` takes the keyword arguments of several
:func:`~vessel_control.core.loop.sampled.simulate_sampled` runs and returns each one's
result, equal to what the scalar loop returns for it; :func:`scalar_reason` says which
runs it leaves to the scalar loop, and why. No ROS here: numpy only.
"""

from vessel_control.core.batch.loop import ALL_RECORDS, simulate_batch
from vessel_control.core.batch.route import scalar_reason

__all__ = ["ALL_RECORDS", "scalar_reason", "simulate_batch"]
