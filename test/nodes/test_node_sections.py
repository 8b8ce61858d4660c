"""A node given a parameters file with no section for it refuses to start (or to configure)."""

import importlib.util
import os

import pytest
from rclpy.node import Node

from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
from vessel_control.nodes.lifecycle import FAILURE
from vessel_control.nodes.lockstep_clock import LockstepClockNode
from vessel_control.nodes.parameters import given_parameters_files, STARTUP_ERRORS
from vessel_control.nodes.plant_simulator import PlantSimulator
from vessel_control.nodes.trajectory_generator import TrajectoryGenerator
from vessel_control.params.files import resolve_config


def _matches():
    """Return the table of section keys and node names of test/params/test_sections.py."""
    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "params",
                        "test_sections.py")
    spec = importlib.util.spec_from_file_location("params_test_sections", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.MATCHES


MATCHES = _matches()

# (node class, a value of its own the section gives, the parameter, how to read it back)
KINDS = {
    "plant_simulator": (PlantSimulator, "rate_hz: 20.0", lambda n: n.settings.rate_hz, 20.0),
    "trajectory_generator": (TrajectoryGenerator, "horizon: 3.0",
                             lambda n: n.settings.horizon, 3.0),
    "adaptive_controller": (AdaptiveControllerNode, "rate_hz: 20.0",
                            lambda n: n.settings.rate_hz, 20.0),
}


def _file(tmp_path, key, line):
    path = tmp_path / "params.yaml"
    path.write_text(f'"{key}":\n  ros__parameters:\n    {line}\n')
    return str(path)


@pytest.mark.parametrize("name", sorted(KINDS))
def test_a_file_with_no_section_for_the_node_is_refused(make_ros, tmp_path, name):
    node_class, line, _, _ = KINDS[name]
    misspelt = name.replace("_", "", 1)
    path = _file(tmp_path, misspelt, line)
    ros = make_ros(args=["--ros-args", "--params-file", path])
    message = (rf"--params-file {path} has no section for /{name} \(sections: {misspelt}\); "
               rf"is {misspelt} a misspelling of {name}\?; name the node in the file or "
               rf"use /\*\*")
    # The controller as the launch files start it: it configures itself, and refuses.
    with pytest.raises(STARTUP_ERRORS, match=message):
        ros.start_active(node_class)


def test_the_managed_controller_refuses_to_configure(make_ros):
    path = resolve_config("ellipse")
    ros = make_ros(args=["--ros-args", "--params-file", path, "-r", "__node:=test_controller"])
    controller = ros.start(AdaptiveControllerNode)
    assert controller.lifecycle_state == "unconfigured"
    assert controller.trigger_configure() == FAILURE
    assert controller.lifecycle_state == "unconfigured"
    assert controller.refusal.startswith(
        f"--params-file {path} has no section for /test_controller (sections: "
        f"plant_simulator, trajectory_generator, adaptive_controller, experiment)")
    assert controller.refusal.endswith("name the node in the file or use /**")
    # A value set at runtime does not make the file apply: it still refuses.
    controller.set_parameters([controller.get_parameter("rate_hz")])
    assert controller.trigger_configure() == FAILURE


@pytest.mark.parametrize("name", sorted(KINDS))
@pytest.mark.parametrize("key, namespace", [
    ("/**", ""), ("{name}", ""), ("/{name}", ""), ("/sim/{name}", "sim"),
    ("/**/{name}", "sim"), ("/*/{name}", "sim")])
def test_a_file_with_a_section_for_the_node_is_taken(make_ros, tmp_path, name, key,
                                                     namespace):
    node_class, line, read, expected = KINDS[name]
    path = _file(tmp_path, key.format(name=name), line)
    ros = make_ros(args=["--ros-args", "--params-file", path])
    node = ros.start_active(node_class, namespace=namespace)
    assert read(node) == expected


def test_every_file_given_must_have_a_section(make_ros, tmp_path):
    good = _file(tmp_path, "plant_simulator", "rate_hz: 20.0")
    other = tmp_path / "other.yaml"
    other.write_text("trajectory_generator:\n  ros__parameters:\n    horizon: 3.0\n")
    ros = make_ros(args=["--ros-args", "--params-file", good, "--params-file", str(other)])
    with pytest.raises(STARTUP_ERRORS, match=rf"--params-file {other} has no section for "
                                             rf"/plant_simulator \(sections: "
                                             rf"trajectory_generator\)"):
        ros.start(PlantSimulator)


def test_a_node_s_own_arguments_are_checked_too(ros, tmp_path):
    path = _file(tmp_path, "plant_simulatr", "rate_hz: 20.0")
    with pytest.raises(STARTUP_ERRORS, match=rf"--params-file {path} has no section"):
        ros.start(PlantSimulator, cli_args=["--ros-args", "--params-file", path])
    # Not the context's: this node ignores them.
    node = ros.start(TrajectoryGenerator, cli_args=["--ros-args", "--params-file", path],
                     use_global_arguments=False, check_parameters_files=False)
    assert node.settings.horizon != 3.0


def test_helper_nodes_built_with_overrides_opt_out(make_ros):
    path = resolve_config("ellipse")
    ros = make_ros(args=["--ros-args", "--params-file", path])
    # The fleet's clock has no section in the vessels' file, nor needs one.
    clock = ros.start(LockstepClockNode, {"vessels": ["vessel1"]})
    assert clock.settings.vessels == ("vessel1",)
    plant = ros.start(PlantSimulator, namespace="elsewhere", check_parameters_files=False)
    assert plant.settings.rate_hz == 100.0       # the default, as asked


def test_the_files_given_are_read_from_the_context(make_ros, tmp_path):
    one, two = str(tmp_path / "one.yaml"), str(tmp_path / "two.yaml")
    for path in (one, two):
        with open(path, "w", encoding="utf-8") as stream:
            stream.write("/**:\n  ros__parameters:\n    use_sim_time: false\n")
    ros = make_ros(args=["--ros-args", "--params-file", one, "--", "x", "--ros-args",
                         "--params-file", two])
    assert given_parameters_files(ros.context) == [one, two]
    assert given_parameters_files(ros.context, ["--ros-args", "--params-file", "three"],
                                  use_global_arguments=False) == ["three"]
    assert given_parameters_files(make_ros().context) == []


@pytest.mark.parametrize("key, fqn, applies", MATCHES)
def test_the_matching_rules_are_rcl_s(make_ros, tmp_path, key, fqn, applies):
    path = tmp_path / "params.yaml"
    path.write_text(f'"{key}":\n  ros__parameters:\n    x: 1\n')
    ros = make_ros(args=["--ros-args", "--params-file", str(path)])
    namespace, _, name = fqn.rpartition("/")
    node = ros.add(Node(name, namespace=namespace or "/", context=ros.context))
    assert ("x" in node._parameter_overrides) is applies


def test_the_executables_take_the_files_launch_writes(make_ros, tmp_path):
    """launch_ros writes its parameter dictionaries with yaml.dump: tuples carry a tag."""
    from vessel_control.nodes.executable import _file_problems

    path = tmp_path / "launch_params"
    path.write_text("/plant_simulator:\n  ros__parameters:\n    rate_hz: 20.0\n"
                    "    topics: !!python/tuple\n    - /odom\n")
    assert _file_problems(["--ros-args", "--params-file", str(path)]) == []
    nested = tmp_path / "nested.yaml"
    nested.write_text("/sim:\n  plant_simulator:\n    ros__parameters:\n      rate_hz: 20.0\n")
    ros = make_ros(args=["--ros-args", "--params-file", str(nested)])
    assert ros.start(PlantSimulator, namespace="sim").settings.rate_hz == 20.0
