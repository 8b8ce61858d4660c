"""Which sections of a parameters file apply to a node, and what is said when none does."""

import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.params.check import check_parameters_file
from vessel_control.params.files import load_parameters_file, read_yaml_file
from vessel_control.params.sections import (applying_sections, params_files_in_args,
                                            section_applies, section_keys, section_problem)

# (key, node's fully qualified name, applies): as rclpy 7.1.6 applied them
# (test/nodes/test_node_sections.py checks the table against rcl itself).
MATCHES = [
    ("/**", "/n", True), ("/**", "/a/ns/n", True),
    ("/**/n", "/n", True), ("/**/n", "/ns/n", True), ("/**/n", "/a/ns/n", True),
    ("n", "/n", True), ("n", "/ns/n", False),
    ("/n", "/n", True), ("/n", "/ns/n", False),
    ("/ns/n", "/ns/n", True), ("/ns/n", "/n", False), ("/ns/n", "/a/ns/n", False),
    ("ns/n", "/ns/n", True),
    ("/*/n", "/ns/n", True), ("/*/n", "/n", False), ("/*/n", "/a/ns/n", False),
    ("/*", "/n", True), ("/*", "/ns/n", False),
    ("/ns/*", "/ns/n", True), ("/ns/**", "/ns/n", True), ("/**/ns/n", "/a/ns/n", True),
    ("m", "/n", False), ("adaptive_contoller", "/adaptive_controller", False),
]


@pytest.mark.parametrize("key, node, applies", MATCHES)
def test_section_keys_match_as_rcl_matches_them(key, node, applies):
    assert section_applies(key, node) is applies


def test_a_file_without_a_section_for_the_node_is_named_with_its_sections():
    keys = ["plant_simulator", "trajectory_generator", "adaptive_controller", "experiment"]
    assert applying_sections(keys, "/test_controller") == []
    text = section_problem("config/ellipse.yaml", keys, "/test_controller",
                           "adaptive_controller")
    assert text.startswith(
        "--params-file config/ellipse.yaml has no section for /test_controller (sections: "
        "plant_simulator, trajectory_generator, adaptive_controller, experiment); ")
    assert "adaptive_controller is for a node named adaptive_controller, and this one was " \
           "renamed test_controller" in text
    assert text.endswith("; name the node in the file or use /**")


@pytest.mark.parametrize("keys, node, hint", [
    (["adaptive_contoller"], "/adaptive_controller",
     "is adaptive_contoller a misspelling of adaptive_controller?"),
    (["plant_simulator"], "/vessel1/plant_simulator",
     "plant_simulator names a node of that name in another namespace (write "
     "/**/plant_simulator for any namespace)"),
    ([], "/plant_simulator", "(sections: none)"),
])
def test_the_section_probably_meant_is_pointed_out(keys, node, hint):
    assert hint in section_problem("my.yaml", keys, node)


@pytest.mark.parametrize("keys", [["/**"], ["plant_simulator"], ["/**/plant_simulator"],
                                  ["other", "/plant_simulator"]])
def test_a_file_with_a_section_for_the_node_has_no_problem(keys):
    assert section_problem("my.yaml", keys, "/plant_simulator") is None


def test_params_files_are_read_from_the_ros_arguments_only():
    args = ["prog", "--params-file", "not_ros.yaml", "--ros-args", "-p", "a:=1",
            "--params-file", "one.yaml", "--", "--params-file", "also_not.yaml",
            "--ros-args", "--params-file", "two.yaml"]
    assert params_files_in_args(args) == ["one.yaml", "two.yaml"]
    assert params_files_in_args(None) == []


BROKEN_YAML = [
    ("adaptive_controller:\n  ros__parameters:\n    gains: {k_p: 1.0\n    rate_hz: 3.0\n",
     r"broken.yaml: not valid YAML at line 4, column 12: expected ',' or '}', but got ':'; "
     r"fix the file's syntax"),
    ("adaptive_controller:\n\tros__parameters:\n", r"not valid YAML at line 2, column 1: "),
    ("- adaptive_controller\n", r"must be a mapping of node names"),
]


@pytest.mark.parametrize("text, message", BROKEN_YAML)
def test_broken_yaml_is_refused_naming_the_line(tmp_path, text, message):
    path = tmp_path / "broken.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=message) as error:
        load_parameters_file(str(path))
    assert "\n" not in str(error.value)


def test_every_bad_value_of_a_file_is_named_with_the_node_and_the_value():
    document = {"adaptive_controller": {"gains.k_p": -10.0, "gains.k_i": -1.0,
                                        "rate_hz": -1.0, "law": "pid"}}
    with pytest.raises(ParameterError) as error:
        check_parameters_file(document, "four.yaml")
    assert str(error.value).splitlines() == [
        "four.yaml: 4 problems:",
        "  adaptive_controller: gains.k_p must be in (0, inf), got -10",
        "  adaptive_controller: gains.k_i must be in [0, inf), got -1",
        "  adaptive_controller: rate_hz must be in (0, inf), got -1",
        "  adaptive_controller: law must be one of adaptive, linearizing, got 'pid'"]


def test_nested_namespaces_and_tags_are_read_as_rcl_reads_them(tmp_path):
    path = tmp_path / "launch.yaml"
    # launch_ros writes its parameter dictionaries with yaml.dump: tuples get a tag.
    path.write_text("/vessel1:\n  plant_simulator:\n    ros__parameters:\n      topics: "
                    "!!python/tuple\n      - /odom\n/**:\n  ros__parameters: {a: 1}\n")
    document = read_yaml_file(str(path))
    assert section_keys(document) == ["/vessel1/plant_simulator", "/**"]
    assert document["/vessel1"]["plant_simulator"]["ros__parameters"]["topics"] == ["/odom"]
    assert section_applies(section_keys(document)[0], "/vessel1/plant_simulator")
