"""
The nodes of a run: a vessel's four, the bag recorder and a fleet's lockstep clock.

A :class:`Vessel` is the nodes of one namespace: the adaptive controller, the scenario
recorder that keeps its rows, the trajectory generator, the thrust allocator (a vessel
driven by thrusters) and the plant simulator, built in that order on the run's parameters
file. The single vessel of ``vessel_control run`` has
no namespace and its plant publishes ``/clock``; the vessels ``vessel<i>`` of a fleet
have their frames prefixed and their start pose and reference moved
(:func:`vessel_control.params.fleet.vessel_overrides`), and in lockstep step on the
``/clock`` of one :func:`lockstep_clock` node.
"""

from vessel_control.runner.thrusters import THRUSTER_TOPICS

__all__ = ["RUN_TOPICS", "SHARED_TOPICS", "Vessel", "bag_recorder", "lockstep_clock"]

#: The run's own topics recorded besides the controller's internals: (name, type, latched).
RUN_TOPICS = (
    ("/parameter_events", "rcl_interfaces/msg/ParameterEvent", False),
    ("/clock", "rosgraph_msgs/msg/Clock", False),
    ("odom", "nav_msgs/msg/Odometry", False),
    ("odom/truth", "nav_msgs/msg/Odometry", False),
    ("cmd_wrench", "geometry_msgs/msg/WrenchStamped", False),
    ("reference", "trajectory_msgs/msg/MultiDOFJointTrajectory", True),
    ("reference/path", "nav_msgs/msg/Path", True),
    ("disturbance", "geometry_msgs/msg/WrenchStamped", False),
    ("disturbance/applied", "geometry_msgs/msg/WrenchStamped", False),
    ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", False),
)
#: What a fleet's bag records once for all vessels (``/parameter_events`` comes with the
#: bag recorder's own ``topics``).
SHARED_TOPICS = (
    ("/clock", "rosgraph_msgs/msg/Clock", False),
    ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", False),
)


class Vessel:
    """
    The nodes of one namespace of a run, and what the run made of them.

    Parameters
    ----------
    namespace : str or None
        ``vessel<i>`` in a fleet; None for the single vessel (no namespace).
    offset : (float, float)
        How far (m) its start pose and reference are moved, along x and y.
    overrides : dict, optional
        ``{node name: {parameter: value}}`` given to its nodes over the file's values.

    """

    def __init__(self, namespace=None, offset=(0.0, 0.0), overrides=None):
        self.namespace = namespace
        self.offset = tuple(offset)
        self.overrides = overrides or {}
        self.controller = self.recorder = self.generator = self.plant = None
        #: The thrust allocator, between controller and plant with thrusters, else None;
        #: the thruster layout (preset or path) the vessel is driven by, or None.
        self.allocator, self.thrusters = None, None
        #: The controller's internals and their topic, kept once it is built (a controller
        #: shut down forgets its settings).
        self.internal_names, self.internals_topic = (), None
        #: Set by the run: the rows' stamps (ns), their origin, the horizons of I, and
        #: the :class:`~vessel_control.runner.result.ScenarioRun`.
        self.stamps, self.origin, self.horizons, self.run = None, 0, (), None

    @property
    def name(self):
        """Return the namespace, or ``""`` for the single vessel."""
        return self.namespace or ""

    @property
    def nodes(self):
        """Return the vessel's nodes, in the order they are built."""
        nodes = [self.controller, self.recorder, self.generator, self.plant]
        return nodes if self.allocator is None else nodes[:3] + [self.allocator] + nodes[3:]

    @property
    def loop_nodes(self):
        """Return the nodes that make the loop go (stopped before a bag is drained)."""
        loop = [self.plant, self.controller, self.generator]
        return loop if self.allocator is None else loop + [self.allocator]

    def recorded_topics(self, lockstep):
        """Return the ``(topic, type, latched)`` of this vessel a bag records."""
        topics = RUN_TOPICS + (THRUSTER_TOPICS if self.thrusters is not None else ())
        if self.namespace is None:
            return [entry for entry in topics if entry[0] != "/clock" or lockstep]
        return [(f"/{self.namespace}/{topic}", msgtype, latched)
                for topic, msgtype, latched in topics if not topic.startswith("/")]

    def build(self, session, common, mode, law=None, bag=None):
        """
        Create the vessel's nodes in ``session``.

        Parameters
        ----------
        session : RunSession
            The run's context; the nodes are added to it.
        common : list of rclpy.parameter.Parameter
            Overrides of every node of the package.
        mode : {"lockstep", "realtime"}
            The controller's and the plant's mode.
        law : {"adaptive", "linearizing"}, optional
            Overrides the controller's ``law`` of the file.
        bag : BagRecorder, optional
            Records the vessel's topics; the recorder then reads its rows from the bag
            recorder's bytes (one delivery less) instead of subscribing.

        """
        from rclpy.parameter import Parameter

        from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
        from vessel_control.nodes.plant_simulator import PlantSimulator
        from vessel_control.nodes.recorder import ScenarioRecorder
        from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

        lockstep = mode == "lockstep"

        def parameters(node, extra):
            return common + extra + [Parameter(name, value=value) for name, value in
                                     self.overrides.get(node, {}).items()]
        space = dict(session.node_kwargs)
        if self.namespace is not None:
            space["namespace"] = self.namespace
        if bag is not None:
            # Before the plant, whose first odometry goes out as it is built.
            for topic, msgtype, latched in self.recorded_topics(lockstep):
                bag.add_topic(topic, msgtype, latched=latched)
        law_override = [] if law is None else [Parameter("law", value=law)]
        self.controller = session.add(AdaptiveControllerNode(parameter_overrides=parameters(
            "adaptive_controller", law_override + [
                Parameter("mode", value=mode), Parameter("use_sim_time", value=False),
                # The managed controller configures and activates itself.
                Parameter("start_state", value="active")]), **space))
        controller = self.controller
        self.internal_names = tuple(controller.internal_names)
        self.internals_topic = controller.internals_topic
        if bag is not None:
            bag.add_topic(controller.internals_topic, "sensor_msgs/msg/JointState")
        quiet = {key: value for key, value in space.items() if key != "start_parameter_services"}
        self.recorder = session.add(ScenarioRecorder(
            controller.internal_names, controller.internals_topic, subscribe=bag is None,
            start_parameter_services=False, enable_rosout=False,
            parameter_overrides=[Parameter("start_type_description_service", value=False)],
            **quiet))
        if bag is not None:
            for topic, callback in self.recorder.handlers().items():
                bag.add_listener(topic, callback)
        self.generator = session.add(TrajectoryGenerator(parameter_overrides=parameters(
            "trajectory_generator", [Parameter("use_sim_time", value=lockstep)]), **space))
        if self.thrusters is not None:
            from vessel_control.nodes.thrust_allocator import ThrustAllocatorNode

            # Its values are overrides; the file may have no section for it.
            self.allocator = session.add(ThrustAllocatorNode(
                parameter_overrides=parameters("thrust_allocator", []),
                check_parameters_files=False, **space))
            self.allocator.keep_rows()
        self.plant = session.add(PlantSimulator(parameter_overrides=parameters(
            "plant_simulator", [Parameter("mode", value=mode),
                                Parameter("use_sim_time", value=False)]), **space))
        if self.thrusters is not None:
            self.plant.keep_thruster_rows()


def bag_recorder(session, path, storage, lockstep):
    """
    Create the run's bag recorder in ``session`` (first, so it hears every node start).

    Parameters
    ----------
    session : RunSession
        The run's context.
    path : str
        The new bag's folder.
    storage : {"mcap", "sqlite3"}
        The bag's storage.
    lockstep : bool
        Stamp the bag's messages on the run's ``/clock``.

    Returns
    -------
    vessel_control.nodes.bag_recorder.BagRecorder

    """
    from rclpy.parameter import Parameter

    from vessel_control.nodes.bag_recorder import BagRecorder

    return session.add(BagRecorder(
        context=session.context, start_parameter_services=False,
        parameter_overrides=[
            Parameter("output", value=str(path)), Parameter("storage", value=storage),
            Parameter("topics", value=["/parameter_events:rcl_interfaces/msg/ParameterEvent"]),
            Parameter("use_sim_time", value=lockstep),
            Parameter("start_type_description_service", value=False)]))


def lockstep_clock(session, common, vessels, members):
    """
    Create the ``lockstep_clock`` node of a lockstep fleet in ``session``.

    It advances ``/clock`` once every vessel has answered, at the rate of the first
    vessel's plant and with its ``lockstep.on_timeout`` and ``lockstep.timeout``.
    ``members`` names the vessels it waits for: ``vessels``' names, or, for a fleet
    spread over processes, all of them, here and elsewhere.

    Returns
    -------
    vessel_control.nodes.lockstep_clock.LockstepClockNode

    """
    from rclpy.parameter import Parameter

    from vessel_control.nodes.lockstep_clock import LockstepClockNode

    settings = vessels[0].plant.settings
    return session.add(LockstepClockNode(parameter_overrides=common + [
        Parameter("vessels", value=list(members)),
        Parameter("rate_hz", value=settings.rate_hz),
        Parameter("lockstep.on_timeout", value=settings.lockstep_on_timeout),
        Parameter("lockstep.timeout", value=settings.lockstep_timeout),
        Parameter("use_sim_time", value=False)], **session.node_kwargs))
