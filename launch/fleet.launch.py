r"""
A fleet: N vessels in namespaces ``vessel1`` ... ``vessel<N>``, optionally recorded in one bag.

    ros2 launch vessel_control fleet.launch.py vessels:=3
    ros2 launch vessel_control fleet.launch.py vessels:=5 config:=rest_to_rest spacing:=30.0 \
        record:=true output:=runs/fleet1

Each vessel is ``vessel.launch.py`` included once, with ``namespace:=vessel<i>``,
``frame_prefix:=vessel<i>/`` (its frames ``vessel<i>/odom``, ``vessel<i>/base_link``) and
``offset:=(i-1)*spacing,0`` (its start pose and its reference moved along x, so the
vessels do not meet): whatever the single-vessel launch does, each vessel does. In
lockstep the plants step on one clock (``clock:=shared``): a ``lockstep_clock`` node
publishes ``/clock`` and advances it once every vessel's command has come. In realtime
each vessel runs on the wall clock. ``record:=true`` starts one ``bag_recorder`` for all
of them.

Its arguments:

- ``vessels``: how many (an integer >= 1);
- ``config``, ``mode``, ``law``, ``vessel``, ``thrusters``: as for ``vessel.launch.py``, the
  same for every vessel (``thrusters:=supply``: a ``thrust_allocator`` in each namespace);
- ``spacing``: the distance between neighbours along x (m);
- ``record``, ``output``: one bag of every vessel's topics (and ``/clock``).
"""

import importlib.util
import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription, OpaqueFunction
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import Parameter

from vessel_control.core.errors import ParameterError
from vessel_control.core.fleet import (DEFAULT_SPACING, fleet_offsets, frame_prefix,
                                       vessel_count, vessel_names)
from vessel_control.params.files import load_parameters_file, node_parameters, resolve_config
from vessel_control.params.plant import PLANT_NODE, PLANT_PARAMETERS

__all__ = ["ARGUMENTS", "VESSEL_LAUNCH", "fleet_actions", "generate_launch_description"]

#: The single-vessel launch file, included once per vessel.
VESSEL_LAUNCH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "vessel.launch.py")


def _vessel_launch_module():
    """Import ``vessel.launch.py`` (its name is no module name) for its recorded topics."""
    spec = importlib.util.spec_from_file_location("vessel_launch", VESSEL_LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _plant_value(document, name):
    values = node_parameters(document, PLANT_NODE)
    return values.get(name, next(s.default for s in PLANT_PARAMETERS if s.name == name))


def fleet_actions(vessels, config="ellipse", mode="lockstep", law="",
                  spacing=DEFAULT_SPACING, record=False, output="", vessel="", thrusters=""):
    """
    Return the launch actions of a fleet.

    Parameters
    ----------
    vessels : int or str
        How many, >= 1.
    config, mode, law : str
        As for ``vessel.launch.py``.
    spacing : float
        Distance between neighbours along x (m).
    record : bool
        One ``bag_recorder`` of every vessel's topics.
    output : str
        Its bag folder.
    vessel : str
        Every plant's ``vessel`` (a preset name or a path), '' for the file's.
    thrusters : str
        Every vessel's thruster layout (a preset name or a path), '' for none.

    """
    count = vessel_count(vessels)
    if mode not in ("lockstep", "realtime"):
        raise ParameterError(f"mode must be lockstep or realtime, got {mode!r}")
    path = resolve_config(config)
    names = vessel_names(count)
    lockstep = mode == "lockstep"
    actions = []
    for name, (dx, dy) in zip(names, fleet_offsets(count, spacing)):
        actions.append(IncludeLaunchDescription(
            PythonLaunchDescriptionSource(VESSEL_LAUNCH),
            launch_arguments={"config": path, "mode": mode, "law": law, "namespace": name,
                              "frame_prefix": frame_prefix(name), "offset": f"{dx!r},{dy!r}",
                              "clock": "shared" if lockstep else "own",
                              "record": "false", "vessel": vessel, "thrusters": thrusters,
                              "recorded": "true" if record else "false"}.items()))
    common = {"output": "screen", "emulate_tty": True}
    if lockstep:
        document = load_parameters_file(path)
        actions.append(Node(
            package="vessel_control", executable="lockstep_clock", name="lockstep_clock",
            parameters=[
                Parameter("vessels", names),
                Parameter("rate_hz", float(_plant_value(document, "rate_hz"))),
                Parameter("lockstep.timeout", float(_plant_value(document, "lockstep.timeout"))),
                Parameter("lockstep.on_timeout", _plant_value(document, "lockstep.on_timeout")),
                Parameter("use_sim_time", False)], **common))
    if record:
        vessel_launch = _vessel_launch_module()
        topics = sorted({topic for name in names
                         for topic in vessel_launch.recorded_topics(name, bool(thrusters))}
                        | ({"/clock"} if lockstep else set()))
        gate = []
        if lockstep:
            # Each plant waits for its odometry's second subscriber (the recorder's), which
            # the recorder makes only once it hears every vessel's commands: ungated, the
            # bag missed up to 29 s of a vessel's thruster commands beside a second suite.
            topics = [vessel_launch.typed_topic(topic) for topic in topics]
            gate = [Parameter("gate_topics", [vessel_launch.recorded_topics(name)[0]
                                              for name in names])]
        actions.append(Node(package="vessel_control", executable="bag_recorder",
                            name="bag_recorder", parameters=[
                                Parameter("output", output), Parameter("topics", topics),
                                Parameter("use_sim_time", lockstep), *gate], **common))
    return actions


#: The launch arguments: (name, default, description).
ARGUMENTS = (
    ("vessels", "3", "number of vessels, each in namespace vessel<i>"),
    ("config", "ellipse", "packaged parameters file by name, or a path"),
    ("mode", "lockstep", "lockstep (one /clock for the fleet) or realtime"),
    ("law", "", "adaptive (O), linearizing (L), or '' for the file's"),
    ("vessel", "", "every plant's vessel: paper, supply, cybership2 or a path; '' for the "
     "file's"),
    ("thrusters", "", "every vessel's thruster layout: supply, cybership2, harbour or a path; "
     "'' for none"),
    ("spacing", f"{DEFAULT_SPACING:g}", "distance between neighbouring vessels along x (m)"),
    ("record", "false", "true: record every vessel's topics to one bag"),
    ("output", "", "bag folder of the recording (default bag_<time>)"),
)


def _spacing(text):
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (0.0 <= value < float("inf")):
        raise ParameterError(f"spacing must be a finite number >= 0 (m), got {text!r}")
    return value


def _launch(context):
    value = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    return fleet_actions(value["vessels"], value["config"], value["mode"], value["law"],
                         _spacing(value["spacing"]),
                         record=value["record"].lower() in ("true", "1", "yes"),
                         output=value["output"], vessel=value["vessel"],
                         thrusters=value["thrusters"])


def generate_launch_description():
    """Declare the arguments and the fleet's vessels."""
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=description)
          for name, default, description in ARGUMENTS),
        OpaqueFunction(function=_launch),
    ])
