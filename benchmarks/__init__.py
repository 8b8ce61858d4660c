"""
Benchmarks of the control step, the offline loop and the loop over DDS.

Run from a checkout (they are not installed with the package): ``python -m benchmarks
bench`` is :mod:`benchmarks.cli`, ``python -m benchmarks stress``
:mod:`benchmarks.stress` and ``python -m benchmarks faults``
:mod:`benchmarks.faults` (:mod:`benchmarks.__main__`); the nodes as processes
are :mod:`benchmarks.processes`. The measurements of ``bench`` are in
:mod:`~benchmarks.step` (core only), :mod:`~benchmarks.dds`,
:mod:`~benchmarks.realtime` and :mod:`~benchmarks.memory_probe`
(with rclpy); the report is :mod:`~benchmarks.report` with its template
``report_template.md``.
"""

__all__ = []
