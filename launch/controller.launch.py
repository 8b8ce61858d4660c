r"""
The adaptive controller alone, against a real vessel (or another simulator).

    ros2 launch vessel_control controller.launch.py params:=my_vessel.yaml \
        odom:=/my_vessel/odometry cmd_wrench:=/my_vessel/wrench_cmd

The controller runs in realtime on the wall clock with the parameters of ``params``
(start from the packaged ``real_vessel.yaml``); its topics are remapped onto the vessel's:
``odom`` (nav_msgs/Odometry in), ``cmd_wrench`` (geometry_msgs/WrenchStamped out, body
frame) and ``reference`` (trajectory_msgs/MultiDOFJointTrajectory in; ``generator:=true``
also starts the package's trajectory generator on the same file).

The controller is a managed node: ``controller_state`` (default ``active``) is the lifecycle
state it takes by itself; ``inactive`` (configured) or ``unconfigured`` leave it to a
supervisor, or to ``ros2 lifecycle set /adaptive_controller activate``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import Parameter

from vessel_control.params.controller import START_STATES
from vessel_control.params.files import resolve_config

__all__ = ["ARGUMENTS", "generate_launch_description"]


#: The launch arguments: (name, default, description).
ARGUMENTS = (
    ("params", "real_vessel", "parameters file (packaged name or path)"),
    ("odom", "odom", "the vessel's odometry topic"),
    ("cmd_wrench", "cmd_wrench", "the vessel's body-frame wrench command topic"),
    ("reference", "reference", "the reference trajectory topic"),
    ("namespace", "", "namespace"),
    ("generator", "false", "true: start the trajectory generator too"),
    ("controller_state", "active",
     "lifecycle state the controller takes by itself: active, inactive (configured) or "
     "unconfigured (for a supervisor to drive with ros2 lifecycle set)"),
)


def _launch(context):
    value = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    path = resolve_config(value["params"])
    if value["controller_state"] not in START_STATES:
        raise ValueError(f"controller_state must be one of {', '.join(START_STATES)}, "
                         f"got {value['controller_state']!r}")
    remaps = [("odom", value["odom"]), ("cmd_wrench", value["cmd_wrench"]),
              ("reference", value["reference"])]
    common = {"output": "screen", "namespace": value["namespace"], "emulate_tty": True}
    nodes = [Node(package="vessel_control", executable="adaptive_controller",
                  name="adaptive_controller", remappings=remaps,
                  parameters=[path, Parameter("mode", "realtime"),
                              Parameter("use_sim_time", False),
                              Parameter("start_state", value["controller_state"])], **common)]
    if value["generator"].lower() in ("true", "1", "yes"):
        nodes.append(Node(package="vessel_control", executable="trajectory_generator",
                          name="trajectory_generator", remappings=remaps[2:],
                          parameters=[path, Parameter("use_sim_time", False)], **common))
    return nodes


def generate_launch_description():
    """Declare the arguments and the controller (and, if asked, the generator)."""
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=description)
          for name, default, description in ARGUMENTS),
        OpaqueFunction(function=_launch),
    ])
