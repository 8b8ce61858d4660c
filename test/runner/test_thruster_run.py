"""
The run engine with thrusters: the lockstep run is the offline loop with an actuator.

``run_scenario(..., thrusters="supply")`` puts a ``thrust_allocator`` between controller
and plant and drives the plant by its thrusters; its rows equal
``simulate_sampled(..., actuator=ThrusterActuator(supply, QPAllocator))`` to 1e-9: pose,
velocity, the command, the wrench the thrusters applied and their speeds. Its
description has a ``thrusters`` section; each vessel of a fleet on thrusters gives the
single vessel's run.
"""

import numpy as np
import pytest
import yaml

from vessel_control.core.errors import ParameterError
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.thrusters.actuator import ThrusterActuator
from vessel_control.core.thrusters.metrics import energy, saturation_fraction, wear
from vessel_control.core.thrusters.qp import QPAllocator
from vessel_control.params.experiments import load_experiment
from vessel_control.params.thrusters import load_thrusters
from vessel_control.runner.engine import run_fleet, run_scenario

DURATION = 8.0
CONFIG = "config/supply_dp.yaml"


@pytest.fixture(scope="module")
def runs():
    """Run supply_dp in lockstep with the supply vessel's thrusters, and offline."""
    run = run_scenario(CONFIG, duration=DURATION, thrusters="supply")
    layout = load_thrusters("supply")
    offline = simulate_sampled(**load_experiment(CONFIG, DURATION).sampled_arguments(),
                               actuator=ThrusterActuator(layout, QPAllocator(layout)),
                               achieved_feedback=True)
    return run, offline


def test_the_lockstep_run_with_thrusters_is_the_offline_loop(runs):
    run, offline = runs
    result = run.result
    assert run.problems == [] and run.info["steps"] == 80
    np.testing.assert_allclose(result.t, offline.t, rtol=0, atol=1e-12)
    for name in ("eta", "nu"):
        np.testing.assert_allclose(getattr(result, name), getattr(offline, name), rtol=0,
                                   atol=1e-9, err_msg=name)
    # The run's tau is the controller's command; the offline loop keeps it apart. Up to
    # 5e5 N, the last bits of a double differ (2.8e-9 N): 1e-12 relative.
    np.testing.assert_allclose(result.tau, offline.info["tau_commanded"], rtol=1e-12,
                               atol=1e-9)
    # The wrench the thrusters delivered (N, N, N m, up to 1e6): 1e-9 relative.
    np.testing.assert_allclose(result.info["tau_applied"], offline.tau, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(result.info["thruster_speeds"],
                               offline.info["thruster_speeds"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.info["thruster_thrusts"],
                               offline.info["thruster_thrusts"], rtol=1e-9, atol=1e-6)
    np.testing.assert_array_equal(result.info["thruster_at_limit"],
                                  offline.info["thruster_at_limit"])
    # Not trivially: the thrusters lag the command (T_n = 1 s), so applied != commanded.
    assert np.max(np.abs(offline.tau - offline.info["tau_commanded"])) > 1e3


def test_the_description_has_the_thrusters_section(runs):
    run, offline = runs
    section = run.info["thrusters"]
    names = list(load_thrusters("supply").names)
    assert section["names"] == names and section["layout"] == "supply"
    assert {"saturation_fraction", "peak_speed_rpm", "peak_thrust_n", "energy",
            "wear"} <= set(section)
    assert 0.0 <= section["saturation_fraction"] <= 1.0
    assert list(section["peak_speed_rpm"]) == names
    peak = np.max(np.abs(offline.info["thruster_speeds"]), axis=0)
    np.testing.assert_allclose(list(section["peak_speed_rpm"].values()), peak, rtol=1e-12)
    assert all(0.0 <= section["peak_speed_rpm"][n] <= section["n_max_rpm"][n] for n in names)
    assert section["energy"] > 0.0
    assert "thrust_allocator" in run.info["dropped_messages"]


def test_the_saturation_fraction_is_the_offline_loops_on_a_move_that_saturates(tmp_path):
    # supply_move's 20 m in 10 s instead of 60: more than the thrusters give for a while.
    with open("config/supply_move.yaml", encoding="utf-8") as stream:
        document = yaml.safe_load(stream)
    document["trajectory_generator"]["ros__parameters"]["trajectory"]["rest_to_rest"][
        "t_final"] = 10.0
    config, duration = str(tmp_path / "fast_move.yaml"), 30.0
    with open(config, "w", encoding="utf-8") as stream:
        yaml.safe_dump(document, stream)
    run = run_scenario(config, duration=duration, thrusters="supply")
    layout = load_thrusters("supply")
    offline = simulate_sampled(**load_experiment(config, duration).sampled_arguments(),
                               actuator=ThrusterActuator(layout, QPAllocator(layout)),
                               achieved_feedback=True)
    np.testing.assert_array_equal(run.result.info["thruster_at_limit"],
                                  offline.info["thruster_at_limit"])
    fraction = run.info["thrusters"]["saturation_fraction"]
    assert fraction == saturation_fraction(offline.info["thruster_at_limit"])
    assert 0.1 < fraction < 1.0
    np.testing.assert_allclose(run.info["thrusters"]["energy"],
                               energy(offline.t, offline.info["thruster_thrusts"]), rtol=1e-9)
    np.testing.assert_allclose(list(run.info["thrusters"]["wear"].values()),
                               wear(offline.info["thruster_speeds"]), rtol=1e-9, atol=1e-9)


def test_in_realtime_the_saturation_counts_the_allocations_at_a_limit(tmp_path):
    # The same fast move for 6 s of wall time: the allocation is at a limit for most of it,
    # while a first-order shaft only approaches its limit.
    with open("config/supply_move.yaml", encoding="utf-8") as stream:
        document = yaml.safe_load(stream)
    document["trajectory_generator"]["ros__parameters"]["trajectory"]["rest_to_rest"][
        "t_final"] = 10.0
    config = str(tmp_path / "fast_move.yaml")
    with open(config, "w", encoding="utf-8") as stream:
        yaml.safe_dump(document, stream)
    run = run_scenario(config, duration=6.0, mode="realtime", thrusters="supply")
    history = run.result.info
    assert len(history["thruster_t"]) >= 30                # 10 Hz samples of the plant
    assert run.info["thrusters"]["saturation_fraction"] > 0.3
    speeds = np.abs(history["thruster_speeds"])
    assert np.all(speeds < np.array(load_thrusters("supply").n_max) * (1 + 1e-9))


def test_each_vessel_of_a_fleet_on_thrusters_gives_the_single_vessel(runs):
    single, _ = runs
    fleet = run_fleet(CONFIG, 2, duration=3.0, spacing=50.0, thrusters="supply")
    assert fleet.problems == []
    rows = len(fleet.vessels["vessel1"].result.t)
    for i, (name, run) in enumerate(fleet.vessels.items()):
        assert run.info["thrusters"]["names"] == single.info["thrusters"]["names"]
        assert f"/{name}/thrust_allocator" in run.info["dropped_messages"]
        shift = np.array([50.0 * i, 0.0, 0.0])
        np.testing.assert_allclose(run.result.eta - shift, single.result.eta[:rows], rtol=0,
                                   atol=1e-9, err_msg=name)
        np.testing.assert_allclose(run.result.info["thruster_speeds"][:-1],
                                   single.result.info["thruster_speeds"][:rows - 1], rtol=0,
                                   atol=1e-9, err_msg=name)


def test_an_unknown_layout_is_refused_naming_it():
    with pytest.raises(ParameterError, match="no_such_layout"):
        run_scenario(CONFIG, duration=1.0, thrusters="no_such_layout")


def test_the_run_command_writes_the_thrusters_section_and_figure(tmp_path):
    import json

    from vessel_control.commands import cli

    out = tmp_path / "run"
    assert cli.main(["run", CONFIG, "--thrusters", "supply", "--duration", "2",
                     "--no-bag", "--out", str(out)]) == 0
    with open(out / "metrics.json", encoding="utf-8") as stream:
        section = json.load(stream)["thrusters"]
    assert {"saturation_fraction", "peak_speed_rpm", "peak_thrust_n", "energy", "wear"} <= \
        set(section)
    assert 0.0 <= section["saturation_fraction"] <= 1.0
    assert (out / "figures" / "thrusters.png").stat().st_size > 0


def test_a_files_thrust_allocator_section_turns_thrusters_on_with_its_settings(tmp_path):
    import yaml

    with open(CONFIG, encoding="utf-8") as stream:
        document = yaml.safe_load(stream)
    document["thrust_allocator"] = {"ros__parameters": {
        "thrusters": "supply", "allocation": {"method": "pseudo_inverse"},
        "failed": ["tunnel_4"]}}
    path = tmp_path / "with_allocator.yaml"
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    run = run_scenario(str(path), duration=2.0)
    section = run.info["thrusters"]
    assert section["allocation"] == "pseudo_inverse" and section["failed"] == ["tunnel_4"]
    assert section["peak_thrust_n"]["tunnel_4"] == 0.0
    assert section["peak_thrust_n"]["tunnel_3"] > 0.0


def test_with_two_bow_thrusters_failed_the_controller_freezes_on_what_was_not_delivered(
        tmp_path):
    # supply_move with the bow tunnel thrusters failed asks for more than the rest give:
    # the controller hears so on achieved_wrench and freezes z and K_hat, step for step as
    # the offline loop told each allocation's wrench does.
    import yaml

    with open("config/supply_move.yaml", encoding="utf-8") as stream:
        document = yaml.safe_load(stream)
    failed = ["tunnel_1", "tunnel_2"]
    document["thrust_allocator"] = {"ros__parameters": {"thrusters": "supply",
                                                        "failed": failed}}
    path = tmp_path / "bow_failed.yaml"
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    run = run_scenario(str(path), duration=20.0)
    layout = load_thrusters("supply")
    arguments = load_experiment(str(path), 20.0).sampled_arguments()
    offline = simulate_sampled(**arguments, achieved_feedback=True,
                               actuator=ThrusterActuator(layout, QPAllocator(layout),
                                                         failed=failed))
    assert arguments["controller"].law.undelivered_steps > 50
    for name in ("eta", "nu", "z", "k_hat"):
        np.testing.assert_allclose(getattr(run.result, name), getattr(offline, name), rtol=0,
                                   atol=1e-9, err_msg=name)
