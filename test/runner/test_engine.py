"""
The run engine: one vessel and a fleet through the same code, and what it refuses.

The single vessel (no namespace, its plant's own ``/clock``) reproduces the offline
sampled loop; a fleet of one gives it bit for bit in namespace ``vessel1``; each vessel of
a fleet of three gives it to 1e-9 once its offset is taken off. A bad file, duration,
mode, executor or rate is refused before any step, with the same error either way. A
stop ends a run where it is and keeps what ran, or, before the first step, nothing.
"""

import math
import signal

import numpy as np
import pytest
import yaml

from vessel_control.core.errors import ParameterError
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.params.experiments import load_experiment
from vessel_control.params.files import resolve_config
from vessel_control.runner.engine import run_fleet, run_scenario
from vessel_control.runner.stop import RunInterrupted, RunStop

DURATION = 3.0
FIELDS = ("nu", "tau", "e", "e_dot", "s", "z", "k_hat", "eta_d_dot", "disturbance")
SPACING = 25.0


@pytest.fixture(scope="module")
def runs():
    """Run the ellipse for 3 s: the single vessel, a fleet of one and a fleet of three."""
    return (run_scenario("ellipse", duration=DURATION),
            run_fleet("ellipse", 1, duration=DURATION),
            run_fleet("ellipse", 3, duration=DURATION, spacing=SPACING))


def test_the_single_vessel_reproduces_the_offline_loop(runs):
    single, _, _ = runs
    reference = simulate_sampled(**load_experiment("ellipse", DURATION).sampled_arguments())
    assert single.info["steps"] == 300 and single.problems == []
    np.testing.assert_allclose(single.result.t, reference.t, rtol=0, atol=1e-12)
    for name in ("eta", "eta_d") + FIELDS:
        np.testing.assert_allclose(getattr(single.result, name), getattr(reference, name),
                                   rtol=0, atol=1e-9, err_msg=name)


def test_the_plant_nodes_current_is_the_offline_loops(tmp_path):
    # The same current through the plant node (lockstep) and the offline loop: 1e-9 apart,
    # and far from the still-water run, so the current is not left out on either side.
    with open(resolve_config("ellipse"), encoding="utf-8") as stream:
        raw = yaml.safe_load(stream)
    raw["plant_simulator"]["ros__parameters"]["current"] = {
        "speed": 0.3, "direction": 0.7, "variation": {"sigma": 0.05, "time_constant": 5.0}}
    path = tmp_path / "current.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    run = run_scenario(str(path), duration=2.0)
    reference = simulate_sampled(**load_experiment(str(path), 2.0).sampled_arguments())
    still = simulate_sampled(**load_experiment("ellipse", 2.0).sampled_arguments())
    for name in ("eta", "nu", "tau"):
        np.testing.assert_allclose(getattr(run.result, name), getattr(reference, name),
                                   rtol=0, atol=1e-9, err_msg=name)
    assert np.max(np.abs(reference.tau - still.tau)) > 1e-2


def test_the_single_vessel_has_no_namespace_and_a_fleet_of_one_has(runs):
    single, one, _ = runs
    assert not {"vessel", "offset", "frame_id"} & set(single.info)
    assert set(single.info["dropped_messages"]) == {"plant_simulator", "adaptive_controller"}
    assert single.result.label == "ellipse.yaml lockstep adaptive"
    assert one.info["fleet_size"] == 1 and list(one.vessels) == ["vessel1"]
    vessel = one.vessels["vessel1"]
    assert vessel.info["frame_id"] == "vessel1/odom" and vessel.info["offset"] == [0.0, 0.0]
    assert set(vessel.info["dropped_messages"]) == {"/vessel1/plant_simulator",
                                                    "/vessel1/adaptive_controller"}
    assert vessel.result.label == "ellipse.yaml lockstep adaptive vessel1"


def test_a_fleet_of_one_gives_the_single_vessel_bit_for_bit(runs):
    single, one, _ = runs
    vessel = one.vessels["vessel1"]
    assert vessel.info["steps"] == single.info["steps"]
    for name in ("t", "eta", "eta_d") + FIELDS:
        np.testing.assert_array_equal(getattr(vessel.result, name),
                                      getattr(single.result, name), name)
    assert vessel.metrics["I"] == single.metrics["I"]
    assert vessel.info["health"] == single.info["health"]


def test_each_of_three_vessels_gives_the_single_vessel_once_moved_back(runs):
    single, _, three = runs
    assert list(three.vessels) == ["vessel1", "vessel2", "vessel3"]
    assert three.problems == [] and three.info["clock_timeouts"] == 0
    for i, (name, run) in enumerate(three.vessels.items()):
        shift = np.array([SPACING * i, 0.0, 0.0])
        assert run.info["offset"] == [SPACING * i, 0.0]
        np.testing.assert_array_equal(run.result.t, single.result.t)
        np.testing.assert_allclose(run.result.eta - shift, single.result.eta, rtol=0,
                                   atol=1e-9, err_msg=name)
        np.testing.assert_allclose(run.result.eta_d - shift, single.result.eta_d, rtol=0,
                                   atol=1e-9, err_msg=name)
        for field in FIELDS:
            np.testing.assert_allclose(getattr(run.result, field),
                                       getattr(single.result, field), rtol=0, atol=1e-9,
                                       err_msg=f"{name}: {field}")


def _single(**options):
    return run_scenario(options.pop("config", "ellipse"), **options)


def _fleet(**options):
    return run_fleet(options.pop("config", "ellipse"), 3, **options)


BAD_OPTIONS = [
    ({"duration": 0.0}, ParameterError, "duration must be a finite number > 0, got 0.0"),
    ({"duration": -2.0}, ParameterError, "duration must be a finite number > 0, got -2.0"),
    ({"duration": math.inf}, ParameterError, "duration must be a finite number > 0, got inf"),
    ({"duration": "5"}, ParameterError, "duration must be a finite number > 0, got '5'"),
    ({"mode": "fast"}, ParameterError, "mode must be one of realtime, lockstep, got 'fast'"),
    ({"executor": "multi"}, ParameterError, "executor must be one of events, single"),
    ({"config": "no_such_file.yaml"}, FileNotFoundError, "no_such_file"),
]


@pytest.mark.parametrize("run", [_single, _fleet], ids=["single", "fleet"])
@pytest.mark.parametrize("options, error, message", BAD_OPTIONS,
                         ids=[str(case[0]) for case in BAD_OPTIONS])
def test_bad_options_are_refused_naming_them(run, options, error, message):
    with pytest.raises(error, match=message.replace("(", r"\(").replace(")", r"\)")):
        run(**dict({"duration": 1.0}, **options))


def _edited(tmp_path, section, key, value):
    with open(resolve_config("ellipse"), encoding="utf-8") as handle:
        document = yaml.safe_load(handle)
    document[section]["ros__parameters"][key] = value
    path = tmp_path / "edited.yaml"
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("run", [_single, _fleet], ids=["single", "fleet"])
def test_a_file_the_nodes_refuse_is_refused_naming_the_file_and_parameter(run, tmp_path):
    config = _edited(tmp_path, "plant_simulator", "substeps", 0)
    with pytest.raises(ParameterError, match="edited.yaml.*substeps") as raised:
        run(config=config, duration=1.0)
    assert str(raised.value).count("edited.yaml") == 1, raised.value


@pytest.mark.parametrize("run", [_single, _fleet], ids=["single", "fleet"])
def test_a_lockstep_controller_off_the_plants_rate_is_refused(run, tmp_path):
    config = _edited(tmp_path, "adaptive_controller", "rate_hz", 50.0)
    with pytest.raises(ParameterError, match=r"in lockstep the controller's rate_hz \(50\) "
                                             r"must equal the plant's \(100\)") as raised:
        run(config=config, duration=1.0)
    assert str(raised.value).count("edited.yaml") == 1, raised.value


def test_a_stop_ends_a_lockstep_run_where_it_is_and_keeps_what_ran():
    stop = RunStop()

    def progress(fraction):
        if fraction >= 0.02:                    # 600 of the 30000 steps
            stop.request(signal.SIGINT)
    run = run_scenario("ellipse", duration=300.0, progress=progress, stop=stop)
    assert run.info["interrupted"] is True and run.info["signal"] == "SIGINT"
    rows = len(run.result.t)
    assert 601 <= rows < 30001 and run.info["steps"] == rows - 1
    assert run.info["duration"] == pytest.approx((rows - 1) / 100.0, abs=1e-12)
    assert run.problems == [] and run.info["health"]["expected_steps"] == rows - 1
    reference = simulate_sampled(**load_experiment("ellipse", (rows - 1) / 100.0)
                                 .sampled_arguments())
    for name in ("eta",) + FIELDS:
        np.testing.assert_allclose(getattr(run.result, name), getattr(reference, name),
                                   rtol=0, atol=1e-9, err_msg=name)
    # I is read only where the run got to.
    assert "end" in run.metrics["I"] and "300" not in run.metrics["I"], run.metrics["I"]


@pytest.mark.parametrize("run", [_single, _fleet], ids=["single", "fleet"])
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_run_stopped_before_its_first_step_keeps_nothing(run, mode):
    stop = RunStop()
    stop.request(signal.SIGTERM)
    with pytest.raises(RunInterrupted, match="interrupted by SIGTERM before its first step"):
        run(duration=5.0, mode=mode, stop=stop)
    assert stop.exit_status == 143


def test_a_stalled_run_says_what_its_plant_waits_for():
    from vessel_control.runner import spin

    class WaitingPlant:
        time, step_index = 1.23, 123

        def waiting_for(self):
            return "the command answering odometry t = 1.230 s on /cmd_wrench"

    message = spin._stall_message(WaitingPlant(), single=True, allowed=spin.STALL_TIMEOUT)
    assert message.startswith("the lockstep run stalled at t = 1.230 s (step 123): no step "
                              "for 10 s")
    assert message.endswith("waiting for the command answering odometry t = 1.230 s on "
                            "/cmd_wrench")
