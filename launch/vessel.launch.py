r"""
One vessel: plant simulator, trajectory generator and adaptive controller, optionally recorded.

    ros2 launch vessel_control vessel.launch.py
    ros2 launch vessel_control vessel.launch.py config:=rest_to_rest mode:=realtime \
        law:=linearizing namespace:=vessel1 record:=true output:=runs/trial1
    ros2 launch vessel_control vessel.launch.py vessel:=supply
    ros2 launch vessel_control vessel.launch.py config:=supply_dp thrusters:=supply

Its arguments:

- ``config``: a packaged parameters file by name (``ellipse``, ``rest_to_rest``) or a path;
- ``mode``: ``lockstep`` (the plant publishes /clock and steps once per command; the
  generator and controller use sim time) or ``realtime`` (wall-clock timers);
- ``law``: ``adaptive`` (controller O), ``linearizing`` (L), or empty for the file's;
- ``vessel``: the plant's vessel description, a preset of ``config/vessels`` (``paper``,
  ``supply``, ``cybership2``) or a path, or empty for the file's (its ``model.*``); the
  controller's gains stay the file's;
- ``thrusters``: a thruster layout, a preset of ``config/thrusters`` (``supply``,
  ``cybership2``, ``harbour``) or a path, or empty (the default) for none: with one, a
  ``thrust_allocator`` goes between the controller and the plant (its other parameters
  the file's ``thrust_allocator`` section, if any; ``allocation.period`` the controller's
  period unless set there) and the plant's ``actuation`` becomes ``thrusters``;
- ``namespace``: the vessel's namespace (topics and node names under it; the file's
  sections by node name reach the nodes there too);
- ``frame_prefix``: put in front of the file's frames (``vessel1/`` gives ``vessel1/odom``,
  ``vessel1/base_link``);
- ``offset``: ``x,y`` (m), added to the plant's start pose and to the reference;
- ``clock``: ``own`` (the plant publishes ``/clock``) or ``shared`` (lockstep on a fleet's
  ``lockstep_clock``; ``fleet.launch.py`` sets it);
- ``record``: ``true`` starts ``bag_recorder`` on the vessel's topics, into ``output``;
  in lockstep the vessel stays at rest until the recorder listens to its odometry;
- ``recorded``: ``true`` where a recorder outside this launch records the vessel
  (``fleet.launch.py record:=true``): in lockstep the vessel waits for it the same way;
- ``controller_state``: the lifecycle state the managed controller takes by itself:
  ``active`` (the default: configured and activated, commanding at once), ``inactive``
  (configured, waiting for ``ros2 lifecycle set <ns>/adaptive_controller activate``) or
  ``unconfigured``, for a supervisor that drives its transitions. In lockstep the plant
  steps only once commanded (``lockstep.on_timeout: hold`` steps after its
  ``lockstep.timeout`` with the last command held).
- ``markers``: ``true`` starts ``vessel_markers`` (the live view's MarkerArray on
  ``markers``; its hull from ``vessel``, its arrows from ``thrusters``);
- ``rviz``: ``true`` starts the markers and RViz on the package's ``views/vessel.rviz``,
  where RViz is installed (without it, a line says so and the rest runs).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import Parameter

from vessel_control.core.errors import ParameterError
from vessel_control.params.controller import START_STATES
from vessel_control.params.files import load_parameters_file, resolve_config
from vessel_control.params.fleet import vessel_overrides
from vessel_control.params.launch_files import any_namespace_values

__all__ = ["ARGUMENTS", "RECORDED", "THRUSTER_RECORDED", "generate_launch_description",
           "node_parameters", "parse_offset", "recorded_topics", "vessel_nodes", "view_nodes"]

#: The vessel's topics a recording takes (relative: under its namespace).
RECORDED = ("odom", "cmd_wrench", "reference", "reference/path", "disturbance/applied",
            "adaptive_controller/internals", "/diagnostics")
#: What a recording takes besides, of a vessel driven by thrusters.
THRUSTER_RECORDED = ("thruster_cmd", "thruster_states", "achieved_wrench")


def recorded_topics(namespace="", thrusters=False):
    """Return the fully qualified topics a recording of the vessel in ``namespace`` takes."""
    return [topic if topic.startswith("/") else
            f"/{namespace.strip('/')}/{topic}".replace("//", "/")
            for topic in RECORDED + (THRUSTER_RECORDED if thrusters else ())]


#: The types of the topics a recorder must hear before the lockstep vessel moves.
_GATED_TYPES = {"cmd_wrench": "geometry_msgs/msg/WrenchStamped",
                "thruster_cmd": "sensor_msgs/msg/JointState",
                "thruster_states": "sensor_msgs/msg/JointState",
                "achieved_wrench": "geometry_msgs/msg/WrenchStamped"}


def typed_topic(topic):
    """Return ``topic`` as ``name:pkg/msg/Type`` when the recorder's gate waits for it."""
    msgtype = _GATED_TYPES.get(topic.rsplit("/", 1)[-1])
    return f"{topic}:{msgtype}" if msgtype else topic


def parse_offset(text):
    """Return the ``offset`` argument ``x,y`` (or ``[x, y]``) as two floats (m)."""
    parts = [part for part in text.strip().strip("[]").replace(",", " ").split() if part]
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if len(values) != 2 or not all(abs(v) < float("inf") for v in values):
        raise ParameterError(f"offset must be two finite numbers x,y (m), got {text!r}")
    return values


def node_parameters(path, document, node_name, namespace, values):
    """
    Return a node's ``parameters`` for launch_ros: the file, then ``values`` as ``-p`` rules.

    In a namespace the file is not passed: ROS matches a bare node name (``plant_simulator:``)
    only outside any namespace, so the values the file's sections give the node there are
    passed as rules too. No file is written either way (see
    :mod:`vessel_control.params.launch_files`).
    """
    if namespace.strip("/"):
        values = {**any_namespace_values(document, node_name, namespace), **values}
        head = []
    else:
        head = [path]
    return head + [Parameter(name, value) for name, value in values.items()]


def vessel_nodes(config, mode, law="", namespace="", overrides=None, record=False,
                 output="", frame_prefix="", offset=(0.0, 0.0), clock="own",
                 controller_state="active", recorded=False, vessel="", thrusters=""):
    """
    Return the launch_ros Nodes of one vessel.

    Parameters
    ----------
    config : str
        Parameters file or packaged name.
    mode : {"lockstep", "realtime"}
        Timing of the plant and the controller; sets ``use_sim_time`` to match.
    law : str
        ``adaptive``, ``linearizing`` or empty for the file's.
    namespace : str
        Namespace of the vessel ('' for none).
    overrides : dict, optional
        ``{node name: {parameter: value}}`` applied after the file.
    record : bool
        Add a ``bag_recorder`` on the vessel's topics.
    output : str
        The recorder's bag folder.
    frame_prefix : str
        Put in front of the file's frames of every node.
    offset : sequence of 2 float
        Translation (m) of the plant's start pose and of the reference.
    clock : {"own", "shared"}
        Lockstep: the plant publishes ``/clock``, or steps on a fleet's.
    controller_state : {"active", "inactive", "unconfigured"}
        The controller's ``start_state``: the lifecycle state it takes by itself.
    recorded : bool
        A recorder outside this launch (a fleet's) records the vessel.
    vessel : str
        The plant's ``vessel`` (a preset name or a path), '' for the file's.
    thrusters : str
        A thruster layout (a preset name or a path), '' for none: then a
        ``thrust_allocator`` (in ``controller_state``, like the controller) between the
        controller and the plant, whose ``actuation`` becomes ``thrusters``.

    In lockstep, a recorded vessel stays at rest until the recorder subscribes to its
    odometry (the plant's ``lockstep.wait_for_subscribers``: the controller and the
    recorder), so that the bag holds the run from its first step.

    """
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"mode must be lockstep or realtime, got {mode!r}")
    if clock not in ("own", "shared"):
        raise ValueError(f"clock must be own or shared, got {clock!r}")
    if controller_state not in START_STATES:
        raise ValueError(f"controller_state must be one of {', '.join(START_STATES)}, "
                         f"got {controller_state!r}")
    path = resolve_config(config)
    document = load_parameters_file(path)
    fleet = vessel_overrides(document, frame_prefix, offset,
                             shared_clock=clock == "shared" and mode == "lockstep") \
        if frame_prefix or any(offset) or clock == "shared" else {}
    overrides = overrides or {}
    overrides = {node: {**fleet.get(node, {}), **overrides.get(node, {})}
                 for node in {*fleet, *overrides}}
    sim_time = mode == "lockstep"
    if sim_time and (record or recorded):
        overrides["plant_simulator"] = {"lockstep.wait_for_subscribers": 2,
                                        **overrides.get("plant_simulator", {})}
    plant = {"mode": mode, "use_sim_time": False, **({"vessel": vessel} if vessel else {}),
             **({"actuation": "thrusters", "thrusters": thrusters} if thrusters else {}),
             **overrides.get("plant_simulator", {})}
    common = {"output": "screen", "namespace": namespace, "emulate_tty": True}
    controller = {"mode": mode, "use_sim_time": sim_time, "start_state": controller_state,
                  **overrides.get("adaptive_controller", {})}
    if law:
        controller["law"] = law
    nodes = [
        Node(package="vessel_control", executable="plant_simulator", name="plant_simulator",
             parameters=node_parameters(path, document, "plant_simulator", namespace, plant),
             **common),
        Node(package="vessel_control", executable="trajectory_generator",
             name="trajectory_generator",
             parameters=node_parameters(path, document, "trajectory_generator", namespace, {
                 "use_sim_time": sim_time, **overrides.get("trajectory_generator", {})}),
             **common),
        Node(package="vessel_control", executable="adaptive_controller",
             name="adaptive_controller",
             parameters=node_parameters(path, document, "adaptive_controller", namespace,
                                        controller), **common),
    ]
    if thrusters:
        nodes.insert(2, _allocator_node(path, document, namespace, thrusters, controller,
                                        controller_state, common))
    if record:
        topics = recorded_topics(namespace, thrusters=bool(thrusters))
        gate = []
        if sim_time:
            # The plant waits for the recorder's odometry subscription, which the recorder
            # makes once it hears the commands: else, beside other work, the bag missed the
            # first 11 s of a 10 Hz run's thruster commands.
            topics = [typed_topic(topic) for topic in topics]
            gate = [Parameter("gate_topics", [recorded_topics(namespace)[0]])]
        nodes.append(Node(package="vessel_control", executable="bag_recorder",
                          name="bag_recorder", parameters=[
                              Parameter("output", output), Parameter("topics", topics),
                              Parameter("use_sim_time", sim_time), *gate], **common))
    return nodes


def _allocator_node(path, document, namespace, thrusters, controller, state, common):
    """Return the ``thrust_allocator`` of a vessel driven by ``thrusters`` (its body frame)."""
    from vessel_control.params.allocator import ALLOCATOR_NODE
    from vessel_control.params.files import node_parameters as file_values

    given = file_values(document, "adaptive_controller")
    settings = {**given, **controller}
    values = {"thrusters": thrusters, "start_state": state,
              "frame_id": settings.get("body_frame_id", "base_link")}
    section = file_values(document, ALLOCATOR_NODE)
    if "allocation.period" not in section:
        values["allocation.period"] = 1.0 / float(settings.get("rate_hz", 100.0))
    # A file with no thrust_allocator section is not given to it: a node refuses a file
    # that says nothing of it (it would run on its defaults).
    parameters = node_parameters(path, document, ALLOCATOR_NODE, namespace, values) \
        if section or namespace.strip("/") else \
        [Parameter(name, value) for name, value in values.items()]
    return Node(package="vessel_control", executable="thrust_allocator", name=ALLOCATOR_NODE,
                parameters=parameters, **common)


def view_nodes(path, document, namespace="", vessel="", thrusters="", rviz=False,
               sim_time=False):
    """
    Return the live view's launch entities: ``vessel_markers``, and RViz where it exists.

    The marker node's hull is the ``vessel`` description's ('' for the file's
    ``vessel_markers`` section or its defaults), its arrows ``thrusters``'. RViz opens
    the package's ``views/vessel.rviz``; where the ``rviz2`` package is not installed (the
    PyPI builds of ROS 2) a log line says so instead.
    """
    from ament_index_python.packages import get_package_share_directory, PackageNotFoundError

    from vessel_control.params.live import MARKERS_NODE

    values = {"use_sim_time": sim_time, **({"vessel": vessel} if vessel else {}),
              **({"thrusters": thrusters} if thrusters else {})}
    common = {"output": "screen", "namespace": namespace, "emulate_tty": True}
    entities = [Node(package="vessel_control", executable=MARKERS_NODE, name=MARKERS_NODE,
                     parameters=node_parameters(path, document, MARKERS_NODE, namespace,
                                                values) if MARKERS_NODE in document
                     or namespace.strip("/") else [Parameter(n, v) for n, v in values.items()],
                     **common)]
    if rviz:
        try:
            get_package_share_directory("rviz2")
        except PackageNotFoundError:
            return entities + [LogInfo(msg="rviz:=true: RViz (the rviz2 package) is not "
                                           "installed here; the markers are published on "
                                           "'markers' for another viewer (README: Watch a run)")]
        view = f"{get_package_share_directory('vessel_control')}/views/vessel.rviz"
        entities.append(Node(package="rviz2", executable="rviz2", name="rviz2",
                             arguments=["-d", view], parameters=[
                                 Parameter("use_sim_time", sim_time)], **common))
    return entities


#: The launch arguments: (name, default, description).
ARGUMENTS = (
    ("config", "ellipse", "packaged parameters file by name, or a path"),
    ("mode", "lockstep", "lockstep (sim time from the plant) or realtime"),
    ("law", "", "adaptive (O), linearizing (L), or '' for the file's"),
    ("vessel", "", "the plant's vessel: paper, supply, cybership2 (config/vessels) or a "
     "path; '' for the file's model.*"),
    ("thrusters", "", "thruster layout: supply, cybership2, harbour (config/thrusters) or a "
     "path; '' (default) for none: with one, a thrust_allocator between controller and "
     "plant, the plant's actuation thrusters"),
    ("namespace", "", "vessel namespace"),
    ("frame_prefix", "", "prefix of the vessel's frames (vessel1/: vessel1/odom, ...)"),
    ("offset", "0,0", "x,y (m) added to the plant's start pose and to the reference"),
    ("clock", "own", "lockstep: own (the plant publishes /clock) or shared (a fleet's)"),
    ("record", "false", "true: record the vessel's topics to a bag"),
    ("recorded", "false", "true: a recorder outside this launch records the vessel (a "
                          "fleet's); in lockstep the vessel waits for it"),
    ("output", "", "bag folder of the recording (default bag_<time>)"),
    ("controller_state", "active",
     "lifecycle state the controller takes by itself: active, inactive (configured) or "
     "unconfigured (for a supervisor to drive with ros2 lifecycle set)"),
    ("markers", "false", "true: publish the live view's markers (vessel_markers)"),
    ("rviz", "false", "true: the markers and RViz on views/vessel.rviz, where RViz exists"),
)


def _launch(context):
    value = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}

    def true(name):
        return value[name].lower() in ("true", "1", "yes")
    nodes = vessel_nodes(value["config"], value["mode"], value["law"], value["namespace"],
                         record=true("record"), output=value["output"],
                         frame_prefix=value["frame_prefix"],
                         offset=parse_offset(value["offset"]), clock=value["clock"],
                         controller_state=value["controller_state"],
                         recorded=true("recorded"), vessel=value["vessel"],
                         thrusters=value["thrusters"])
    if true("markers") or true("rviz"):
        path = resolve_config(value["config"])
        nodes += view_nodes(path, load_parameters_file(path), value["namespace"],
                            value["vessel"], value["thrusters"], rviz=true("rviz"),
                            sim_time=value["mode"] == "lockstep")
    return nodes


def generate_launch_description():
    """Declare the arguments and the vessel's nodes."""
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=description)
          for name, default, description in ARGUMENTS),
        OpaqueFunction(function=_launch),
    ])
