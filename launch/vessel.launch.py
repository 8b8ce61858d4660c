r"""
One vessel: plant simulator, trajectory generator and adaptive controller, optionally recorded.

    ros2 launch vessel_control vessel.launch.py
    ros2 launch vessel_control vessel.launch.py config:=rest_to_rest mode:=realtime \
        law:=linearizing namespace:=vessel1 record:=true output:=runs/trial1

Its arguments:

- ``config``: a packaged parameters file by name (``ellipse``, ``rest_to_rest``) or a path;
- ``mode``: ``lockstep`` (the plant publishes /clock and steps once per command; the
  generator and controller use sim time) or ``realtime`` (wall-clock timers);
- ``law``: ``adaptive`` (controller O), ``linearizing`` (L), or empty for the file's;
- ``namespace``: the vessel's namespace (topics and node names under it);
- ``record``: ``true`` starts ``bag_recorder`` on the vessel's topics, into ``output``;
- ``controller_state``: the lifecycle state the managed controller takes by itself:
  ``active`` (the default: configured and activated, commanding at once), ``inactive``
  (configured, waiting for ``ros2 lifecycle set <ns>/adaptive_controller activate``) or
  ``unconfigured``, for a supervisor that drives its transitions. In lockstep the plant
  steps only once commanded (or after its ``lockstep.timeout``).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from vessel_control.params.controller import START_STATES
from vessel_control.params.files import resolve_config

__all__ = ["ARGUMENTS", "generate_launch_description", "vessel_nodes"]

#: The vessel's topics a recording takes (relative: under its namespace).
RECORDED = ("odom", "cmd_wrench", "reference", "reference/path", "disturbance/applied",
            "adaptive_controller/internals", "/diagnostics")


def vessel_nodes(config, mode, law="", namespace="", overrides=None, record=False,
                 output="", controller_state="active"):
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
    controller_state : {"active", "inactive", "unconfigured"}
        The controller's ``start_state``: the lifecycle state it takes by itself.

    """
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"mode must be lockstep or realtime, got {mode!r}")
    if controller_state not in START_STATES:
        raise ValueError(f"controller_state must be one of {', '.join(START_STATES)}, "
                         f"got {controller_state!r}")
    path = resolve_config(config)
    overrides = overrides or {}
    sim_time = mode == "lockstep"
    common = {"output": "screen", "namespace": namespace, "emulate_tty": True}
    controller = {"mode": mode, "use_sim_time": sim_time, "start_state": controller_state,
                  **overrides.get("adaptive_controller", {})}
    if law:
        controller["law"] = law
    nodes = [
        Node(package="vessel_control", executable="plant_simulator", name="plant_simulator",
             parameters=[path, {"mode": mode, "use_sim_time": False,
                                **overrides.get("plant_simulator", {})}], **common),
        Node(package="vessel_control", executable="trajectory_generator",
             name="trajectory_generator",
             parameters=[path, {"use_sim_time": sim_time,
                                **overrides.get("trajectory_generator", {})}], **common),
        Node(package="vessel_control", executable="adaptive_controller",
             name="adaptive_controller", parameters=[path, controller], **common),
    ]
    if record:
        topics = [topic if topic.startswith("/") else
                  f"/{namespace.strip('/')}/{topic}".replace("//", "/")
                  for topic in RECORDED]
        nodes.append(Node(package="vessel_control", executable="bag_recorder",
                          name="bag_recorder", parameters=[{
                              "output": output, "topics": topics, "use_sim_time": sim_time}],
                          **common))
    return nodes


#: The launch arguments: (name, default, description).
ARGUMENTS = (
    ("config", "ellipse", "packaged parameters file by name, or a path"),
    ("mode", "lockstep", "lockstep (sim time from the plant) or realtime"),
    ("law", "", "adaptive (O), linearizing (L), or '' for the file's"),
    ("namespace", "", "vessel namespace"),
    ("record", "false", "true: record the vessel's topics to a bag"),
    ("output", "", "bag folder of the recording (default bag_<time>)"),
    ("controller_state", "active",
     "lifecycle state the controller takes by itself: active, inactive (configured) or "
     "unconfigured (for a supervisor to drive with ros2 lifecycle set)"),
)


def _launch(context):
    value = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    return vessel_nodes(value["config"], value["mode"], value["law"], value["namespace"],
                        record=value["record"].lower() in ("true", "1", "yes"),
                        output=value["output"], controller_state=value["controller_state"])


def generate_launch_description():
    """Declare the arguments and the vessel's nodes."""
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=description)
          for name, default, description in ARGUMENTS),
        OpaqueFunction(function=_launch),
    ])
