"""
A run's live view (``vessel_control run --live``): markers and a Foxglove bridge on a thread.

:class:`LiveNodes` adds to a run a ``vessel_markers`` node per vessel (its hull from the
plant's ``vessel`` description, else the controller's ``tau_max`` for the arrows; its
thrusters when the run has them) and one ``live_bridge`` serving every topic of the run
on ``ws://127.0.0.1:<port>``. They share the run's context (an isolated run's topics
stay in the process) but spin on an executor of their own, on a thread of their own,
on wall-clock timers: the loop's executor never runs their callbacks, and they read
the loop's topics through taps (:mod:`vessel_control.nodes.tap`), so the loop pays
nothing per message for them.
"""

import threading

__all__ = ["LiveNodes", "marker_overrides"]

#: How long (wall-clock s) the live thread's executor waits at most: how soon it stops.
_WAIT = 0.1


def marker_overrides(vessel):
    """Return the ``vessel_markers`` overrides of a built :class:`~.vessel.Vessel`."""
    described = vessel.plant.get_parameter("vessel").value
    tau_max = vessel.controller.settings.tau_max          # None: not saturated
    overrides = {"vessel": described} if described else {} if tau_max is None else {
        "tau_max": [float(x) for x in tau_max]}
    if vessel.thrusters is not None:
        overrides["thrusters"] = vessel.thrusters
    return overrides


class LiveNodes:
    """
    The live view's nodes of a run, spun on their own thread until :meth:`close`.

    Parameters
    ----------
    session : RunSession
        The run's context.
    vessels : list of Vessel
        Built: one marker node each, in its namespace.
    port : int
        The bridge's TCP port (0: any free one; :attr:`port` says which).

    """

    def __init__(self, session, vessels, port):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from vessel_control.nodes.live_bridge import LiveBridge
        from vessel_control.nodes.vessel_markers import VesselMarkers

        self.nodes, self.markers = [], []
        self.executor = SingleThreadedExecutor(context=session.context)
        self._stop = threading.Event()
        self._thread = None
        common = session.common_parameters()
        try:
            for vessel in vessels:
                space = dict(session.node_kwargs)
                if vessel.namespace is not None:
                    space["namespace"] = vessel.namespace
                self.markers.append(self._add(VesselMarkers(parameter_overrides=common + [
                    Parameter(name, value=value)
                    for name, value in marker_overrides(vessel).items()],
                    check_parameters_files=False, **space)))
            self.bridge = self._add(LiveBridge(
                parameter_overrides=common + [Parameter("port", value=int(port))],
                check_parameters_files=False, **session.node_kwargs))
        except Exception:
            self.close()
            raise
        #: The port the bridge serves on.
        self.port = self.bridge.port

    def describe(self):
        """
        Return what the view did: its port, frames drawn, messages sent to clients.

        And ``busy_s``, the wall-clock time its nodes' callbacks took (s): what the loop's
        thread may have waited for them (Python runs one thread at a time).
        """
        return {"port": self.port, "marker_frames": sum(node.frames for node in self.markers),
                "bridge_messages": self.bridge.forwarded,
                "busy_s": self.bridge.busy_s + sum(node.busy_s for node in self.markers)}

    def _add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def start(self):
        """Start spinning the nodes on their thread."""
        self._thread = threading.Thread(target=self._spin, name="live view", daemon=True)
        self._thread.start()

    def _spin(self):
        from rclpy.executors import ExternalShutdownException

        from vessel_control.nodes.base import RCLError

        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=_WAIT)
            except (ExternalShutdownException, RCLError):
                return

    def close(self):
        """Stop the thread, the executor and the nodes (the bridge's server with them)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        self.nodes = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
