"""
Benchmarks of the control step, the offline loop and the loop over DDS.

``vessel_control bench`` is :mod:`benchmarks.cli`; the measurements are in
:mod:`~benchmarks.step` (core only), :mod:`~benchmarks.dds`,
:mod:`~benchmarks.realtime` and :mod:`~benchmarks.memory_probe`
(with rclpy); the report is :mod:`~benchmarks.report` with its template
``report_template.md``.
"""

__all__ = []
