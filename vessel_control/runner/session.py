"""
The ROS side of one run: its context, its nodes and the executor they spin on.

A :class:`RunSession` initialises a private rclpy context on the run's parameters file
(``--ros-args --params-file``, as ``ros2 run`` takes it), with discovery switched off
while it does (:class:`IsolatedDiscovery`) unless the run is visible, so that a batch run
never publishes a ``/clock`` onto a ROS graph in use. Every node of the run is created in
it and added to it; :meth:`RunSession.close` shuts the executor down, destroys the nodes
and the context, in that order, whatever happened before.
"""

import os

__all__ = ["IsolatedDiscovery", "RunSession"]


class IsolatedDiscovery:
    """
    Set ``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF`` while a context initialises.

    Parameters
    ----------
    enabled : bool
        False leaves the environment as it is.

    """

    def __init__(self, enabled):
        self.enabled = enabled
        self._saved = None

    def __enter__(self):
        if self.enabled:
            self._saved = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"

    def __exit__(self, *exc):
        if self.enabled:
            if self._saved is None:
                os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
            else:
                os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = self._saved


class RunSession:
    """
    A private rclpy context on a parameters file, the run's nodes and their executor.

    Parameters
    ----------
    parameters_file : str
        The ROS 2 parameters file every node of the context reads.
    isolated : bool
        Keep the run's topics inside this process; its nodes then start no parameter or
        type description services (nobody could reach them; they only slow the executor).
    executor : {"events", "single"}
        The executor's name (:func:`vessel_control.nodes.executors.make_executor`), built
        by :meth:`spin_all` once every node exists.
    teardown : bool
        False: :meth:`close` leaves the executor, the nodes and the context to the end of
        the process, for a process that exits right after (a fleet's group: rclpy's
        ``Node.destroy_node`` was seen spinning for good, holding the GIL, in
        ``destroy_when_not_in_use``).

    """

    def __init__(self, parameters_file, isolated, executor, teardown=True):
        import rclpy
        from rclpy.context import Context

        self.isolated = isolated
        self.executor_choice = executor
        self.teardown = teardown
        self.context = Context()
        with IsolatedDiscovery(isolated):
            rclpy.init(context=self.context, args=["--ros-args", "--params-file",
                                                   parameters_file])
        self.nodes = []
        #: The executor, once :meth:`spin_all` built it, and its name.
        self.executor = None
        self.executor_name = None

    @property
    def node_kwargs(self):
        """Return the keyword arguments of a node of the run that serves the graph."""
        return {"context": self.context, "start_parameter_services": not self.isolated}

    def common_parameters(self):
        """Return the parameter overrides of every node of the package in the run."""
        from rclpy.parameter import Parameter

        return [Parameter("start_type_description_service", value=not self.isolated)]

    def add(self, node):
        """Keep ``node`` for the executor and the teardown; returns it."""
        self.nodes.append(node)
        return node

    def spin_all(self):
        """Build the executor and add every node to it."""
        from vessel_control.nodes.executors import make_executor

        self.executor, self.executor_name = make_executor(self.executor_choice, self.context)
        for node in self.nodes:
            self.executor.add_node(node)

    def remove(self, nodes):
        """Take ``nodes`` off the executor: their callbacks no longer run."""
        for node in nodes:
            self.executor.remove_node(node)

    def close(self):
        """Shut the executor down, destroy every node, shut the context down."""
        import rclpy

        if not self.teardown:
            return

        try:
            if self.executor is not None:
                self.executor.shutdown()
        finally:
            for node in self.nodes:
                node.destroy_node()
            rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
