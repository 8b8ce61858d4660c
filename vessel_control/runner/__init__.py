"""
The run engine: the nodes of one vessel or of a fleet, in one process, spun and recorded.

Between the nodes and the commands: :mod:`~vessel_control.runner.engine` runs them
(``run_scenario``, ``run_fleet``); :mod:`~vessel_control.runner.session` owns the ROS
context and the executor, :mod:`~vessel_control.runner.vessel` builds the nodes,
:mod:`~vessel_control.runner.spin` spins them, :mod:`~vessel_control.runner.result` and
:mod:`~vessel_control.runner.health` say what came out, and
:mod:`~vessel_control.runner.stop` ends a run early on SIGINT or SIGTERM.
"""

__all__ = []
