"""Parameters files refused before anything starts: unknown keys, wrong ROS types."""

import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.params.check import check_parameters_file, parameter_problems
from vessel_control.params.controller import CONTROLLER_PARAMETERS
from vessel_control.params.files import load_parameters_file, resolve_config


def _document(**sections):
    return {name: dict(values) for name, values in sections.items()}


# (document, what the error must say)
BAD_FILES = [
    (_document(adaptive_controller={"gains.kp": 10.0}),
     r"adaptive_controller: unknown parameter gains.kp \(did you mean gains.k_p\?\)"),
    (_document(plant_simulator={"substep": 4}),
     r"plant_simulator: unknown parameter substep \(did you mean substeps\?\)"),
    (_document(adaptive_controller={"gains.k_p": 10}),
     r"gains.k_p is a double: write 10.0, not 10"),
    (_document(adaptive_controller={"gains.lam": [1, 2.0, 2]}),
     r"gains.lam is a list of doubles: write \[1.0, 2.0, 2.0\]"),
    (_document(plant_simulator={"substeps": 4.0}), r"substeps is an integer: write 4, not 4.0"),
    (_document(plant_simulatr={"rate_hz": 100.0}),
     r"plant_simulatr: no node of this package is called that \(did you mean "
     r"plant_simulator\?\); the sections it reads are adaptive_controller, experiment, "
     r"live_bridge, plant_simulator, thrust_allocator, trajectory_generator, vessel_markers "
     r"and /\*\*"),
    (_document(experiment={"horizon": [15.0]}),
     r"experiment: unknown parameter horizon \(did you mean horizons\?\)"),
    ({"/**": {"rate_hz": 100.0}}, r"trajectory_generator: unknown parameter rate_hz"),
]


@pytest.mark.parametrize("document, message", BAD_FILES, ids=[m[:40] for _, m in BAD_FILES])
def test_a_bad_file_is_refused_naming_the_key(document, message):
    with pytest.raises(ParameterError, match=message):
        check_parameters_file(document, "my.yaml")


def test_every_problem_is_listed_at_once():
    document = _document(adaptive_controller={"gains.kp": 10.0, "gains.k_i": 25},
                         plant_simulator={"substep": 4})
    with pytest.raises(ParameterError) as error:
        check_parameters_file(document, "my.yaml")
    text = str(error.value)
    # One line per problem, below the file's name.
    lines = text.splitlines()
    assert [lines[0]] + sorted(lines[1:]) == [
        "my.yaml: 3 problems:",
        "  adaptive_controller: gains.k_i is a double: write 25.0, not 25 (ROS parameter "
        "types are strict)",
        "  adaptive_controller: unknown parameter gains.kp (did you mean gains.k_p?)",
        "  plant_simulator: unknown parameter substep (did you mean substeps?)"], text
    assert len(error.value.problems) == 3, text


def test_unknown_keys_may_be_allowed_explicitly():
    document = _document(adaptive_controller={"gains.kp": 10.0},
                         bag_recorder={"output": "x"})
    check_parameters_file(document, "my.yaml", allow_unknown=True)
    lenient = _document(adaptive_controller={"gains.kp": 10.0,
                                             "allow_unknown_parameters": True})
    check_parameters_file(lenient, "my.yaml")
    # Types are still checked: ROS would refuse them anyway.
    with pytest.raises(ParameterError, match="write 10.0"):
        check_parameters_file(_document(adaptive_controller={"gains.k_p": 10}), "my.yaml",
                              allow_unknown=True)


@pytest.mark.parametrize("name", ["ellipse", "rest_to_rest", "real_vessel"])
def test_the_packaged_files_pass(name):
    path = resolve_config(name)
    check_parameters_file(load_parameters_file(path), path)


def test_builtin_parameters_are_known():
    assert parameter_problems(CONTROLLER_PARAMETERS, {"use_sim_time": True}) == []


def test_the_offline_loop_takes_the_current_and_the_continuous_loop_refuses_it(tmp_path):
    import yaml

    from vessel_control.params.experiments import load_experiment

    with open(resolve_config("ellipse"), encoding="utf-8") as stream:
        raw = yaml.safe_load(stream)
    raw["plant_simulator"]["ros__parameters"]["current"] = {"speed": 0.5}
    path = tmp_path / "current.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    experiment = load_experiment(str(path), duration=1.0)
    assert experiment.sampled_arguments()["current"].speed == 0.5
    with pytest.raises(ParameterError, match="current.*the continuous-time loop takes no current"):
        experiment.run(rate_hz=None)
    assert load_experiment("ellipse").sampled_arguments()["current"] is None
