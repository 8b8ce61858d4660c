"""
Benchmarks of the control step, the offline loop and the loop over DDS.

``vessel_control bench`` is :mod:`vessel_control.bench.cli`; the measurements are in
:mod:`~vessel_control.bench.step` (core only), :mod:`~vessel_control.bench.dds`,
:mod:`~vessel_control.bench.realtime` and :mod:`~vessel_control.bench.memory_probe`
(with rclpy); the report is :mod:`~vessel_control.bench.report` with its template
``report_template.md``.
"""

__all__ = []
