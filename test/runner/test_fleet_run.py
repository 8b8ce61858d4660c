"""
A fleet over topics: ``run --vessels N``, the lockstep clock node and a plant on its clock.

Vessels that do not interact give, each, the single vessel's run (to 1e-9, and bit for bit
for the first, which is not moved); the clock advances once for all and leaves a silent
vessel behind after its timeout; a plant on the shared clock steps on the later of its
command and the clock.
"""

import json

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rosgraph_msgs.msg import Clock as ClockMsg

from vessel_control.commands.analyze import load_run
from vessel_control.commands.cli import main
from vessel_control.core.errors import ParameterError
from vessel_control.core.metrics import json_ready
from vessel_control.messages.build import ns_to_stamp, vector_to_wrench
from vessel_control.messages.read import stamp_to_ns, wrench_to_vector
from vessel_control.nodes.lockstep_clock import LockstepClockNode
from vessel_control.nodes.plant_simulator import PlantSimulator
from vessel_control.runner.engine import run_fleet, run_scenario

DURATION = 5.0
#: The rows compared between the fleet's vessels and the single run.
FIELDS = ("nu", "tau", "e", "e_dot", "s", "z", "k_hat", "eta_d_dot", "disturbance")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Run the single ellipse and a fleet of three of it, the fleet recorded to a bag."""
    bag = tmp_path_factory.mktemp("fleet") / "bag"
    single = run_scenario("ellipse", duration=DURATION)
    fleet = run_fleet("ellipse", 3, duration=DURATION, spacing=40.0, bag=str(bag))
    return single, fleet, bag


def _shift(run):
    return np.array(run.info["offset"] + [0.0])


def test_each_vessel_of_a_fleet_gives_the_single_vessels_run(runs):
    single, fleet, _ = runs
    assert list(fleet.vessels) == ["vessel1", "vessel2", "vessel3"]
    assert fleet.problems == [] and fleet.info["clock_timeouts"] == 0
    for name, run in fleet.vessels.items():
        result, reference = run.result, single.result
        assert run.info["steps"] == single.info["steps"] == 500
        assert run.info["lockstep_timeouts"] == 0
        np.testing.assert_array_equal(result.t, reference.t)
        np.testing.assert_allclose(result.eta - _shift(run), reference.eta, rtol=0, atol=1e-9)
        np.testing.assert_allclose(result.eta_d - _shift(run), reference.eta_d, rtol=0,
                                   atol=1e-9)
        for field in FIELDS:
            np.testing.assert_allclose(getattr(result, field), getattr(reference, field),
                                       rtol=0, atol=1e-9, err_msg=f"{name}: {field}")
        for key in ("I", "rms", "max_abs_tau"):
            for dof, value in run.metrics[key].items():
                assert value == pytest.approx(single.metrics[key][dof], rel=1e-9, abs=1e-9)
        assert run.metrics["settling_time"] == single.metrics["settling_time"]
    # The first vessel is not moved: its numbers are the single run's, bit for bit.
    first = fleet.vessels["vessel1"]
    np.testing.assert_array_equal(first.result.eta, single.result.eta)
    np.testing.assert_array_equal(first.result.tau, single.result.tau)
    assert json.dumps(json_ready(first.metrics)) == json.dumps(json_ready(single.metrics))


def test_the_vessels_are_spread_and_their_frames_prefixed(runs):
    _, fleet, _ = runs
    for i, (name, run) in enumerate(fleet.vessels.items()):
        assert run.info["offset"] == [40.0 * i, 0.0]
        assert run.info["frame_id"] == f"{name}/odom"
        assert run.info["child_frame_id"] == f"{name}/base_link"
        # Each tracks its own copy of the reference: within the ellipse around its offset.
        x = run.result.eta[:, 0] - 40.0 * i
        assert np.all(np.abs(x) <= 11.0)
        assert np.all(np.abs(run.result.eta_d[:, 0] - 40.0 * i) <= 10.0 + 1e-9)


def test_the_fleets_bag_gives_each_vessels_rows_back(runs):
    _, fleet, bag = runs
    assert fleet.info["bag"] == str(bag)
    for name, run in fleet.vessels.items():
        result, info, _ = load_run(bag, namespace=name)
        assert info["rows"] == run.info["steps"] + 1
        for field in ("eta", "tau", "e", "k_hat"):
            np.testing.assert_array_equal(getattr(result, field), getattr(run.result, field))


def test_analyze_compares_the_vessels_of_a_fleets_run_or_takes_one(runs, tmp_path):
    _, fleet, bag = runs
    assert main(["analyze", str(bag), "--out", str(tmp_path / "all")]) == 0
    written = json.loads((tmp_path / "all" / "metrics.json").read_text(encoding="utf-8"))
    assert [label.split()[-1] for label in written] == ["vessel1", "vessel2", "vessel3"]
    for label, metrics in written.items():
        live = json_ready(fleet.vessels[label.split()[-1]].metrics, infinity="null")
        assert metrics == live, label
    assert main(["analyze", str(bag), "--vessel", "vessel2", "--out", str(tmp_path / "one")]) == 0
    one = json.loads((tmp_path / "one" / "metrics.json").read_text(encoding="utf-8"))
    assert list(one.values()) == [written[next(k for k in written if k.endswith("vessel2"))]]


def test_run_vessels_writes_metrics_per_vessel(tmp_path, capsys):
    out = tmp_path / "fleet"
    status = main(["run", "ellipse", "--vessels", "2", "--spacing", "30", "--duration", "1",
                   "--no-figures", "--no-bag", "--out", str(out)])
    printed = capsys.readouterr().out
    assert status == 0, printed
    written = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert written["fleet_size"] == 2 and written["spacing"] == 30.0
    assert set(written) >= {"real_time_factor", "wall_time", "clock_timeouts"}
    assert list(written["vessels"]) == ["vessel1", "vessel2"]
    for name, vessel in written["vessels"].items():
        assert vessel["vessel"] == name and vessel["frame_id"] == f"{name}/odom"
        assert vessel["steps"] == 100 and vessel["health"]["problems"] == []
        assert set(vessel["metrics"]) >= {"I", "rms", "settling_time", "effort"}
    assert written["vessels"]["vessel2"]["offset"] == [30.0, 0.0]
    assert "vessel1: law adaptive" in printed and "vessel2: law adaptive" in printed
    assert "offset (30, 0) m, frames vessel2/odom / vessel2/base_link" in printed


@pytest.mark.parametrize("value", ["0", "-1", "2.5", "two"])
def test_run_refuses_a_bad_number_of_vessels(value, tmp_path, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(["run", "ellipse", "--vessels", value, "--out", str(tmp_path / "x")])
    assert stopped.value.code == 2
    assert (f"argument --vessels: the number of vessels must be an integer >= 1, got "
            f"{value!r}") in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_run_fleet_refuses_a_bad_count_or_spacing():
    with pytest.raises(ParameterError, match="vessels must be an integer >= 1, got 0"):
        run_fleet("ellipse", 0, duration=1.0)
    with pytest.raises(ParameterError, match="spacing must be a finite number >= 0"):
        run_fleet("ellipse", 2, duration=1.0, spacing=-3.0)


def test_a_realtime_fleet_runs_each_vessel_on_its_own_timers():
    fleet = run_fleet("ellipse", 2, duration=2.0, mode="realtime")
    for i, (name, run) in enumerate(fleet.vessels.items()):
        assert run.info["mode"] == "realtime" and run.info["frame_id"] == f"{name}/odom"
        assert run.result.t[-1] >= 2.0 - 1e-9
        assert np.all(np.isfinite(run.result.eta))
        assert np.all(np.abs(run.result.eta[:, 0] - 40.0 * i) <= 11.0)


def _command(stamp_ns, frame="base_link"):
    return vector_to_wrench(np.zeros(3), stamp_ns, frame)


def test_the_clock_node_advances_once_all_answered_and_leaves_a_silent_one_behind(ros):
    clock = ros.start(LockstepClockNode, {"vessels": ["a", "b"], "rate_hz": 100.0,
                                          "lockstep.timeout": 0.3,
                                          "lockstep.on_timeout": "hold"})
    ticks = ros.collect(ClockMsg, "/clock")
    to_a = ros.publisher(WrenchStamped, "/a/cmd_wrench")
    to_b = ros.publisher(WrenchStamped, "/b/cmd_wrench")
    # Until every vessel answered its first odometry, /clock at 0 is sent again.
    assert ros.spin_until(lambda: len(ticks) >= 3, timeout=10.0)
    assert {stamp_to_ns(msg.clock) for msg in ticks} == {0}
    to_a.publish(_command(0))
    ros.spin_for(0.5)
    assert clock.step_index == 0 and clock.lockstep_timeouts == 0    # waits for b at start
    to_b.publish(_command(0))
    assert ros.spin_until(lambda: stamp_to_ns(ticks[-1].clock) == 10_000_000, timeout=10.0)
    assert clock.step_index == 1
    # Only a answers step 1: after lockstep.timeout the clock goes on without b.
    to_a.publish(_command(10_000_000))
    assert ros.spin_until(lambda: stamp_to_ns(ticks[-1].clock) == 20_000_000, timeout=10.0)
    assert clock.step_index == 2 and clock.lockstep_timeouts == 1


def test_the_clock_node_waits_by_default_and_says_for_whom(ros, monkeypatch):
    from vessel_control.nodes import lockstep_clock
    monkeypatch.setattr(lockstep_clock, "WAIT_REPORT_PERIOD", 0.5)
    logs = ros.collect(Log, "/rosout")
    clock = ros.start(LockstepClockNode, {"vessels": ["a", "b"], "rate_hz": 100.0,
                                          "lockstep.timeout": 0.1})
    ticks = ros.collect(ClockMsg, "/clock")
    to_a = ros.publisher(WrenchStamped, "/a/cmd_wrench")
    to_b = ros.publisher(WrenchStamped, "/b/cmd_wrench")
    assert ros.spin_until(lambda: any("waiting for the first command on /a/cmd_wrench, "
                                      "/b/cmd_wrench" in m.msg for m in logs))
    to_a.publish(_command(0))
    to_b.publish(_command(0))
    assert ros.spin_until(lambda: clock.step_index == 1, timeout=10.0)
    to_a.publish(_command(10_000_000))
    ros.spin_for(1.5)                       # 15 timeouts' worth: the clock does not go on
    assert clock.step_index == 1 and clock.lockstep_timeouts == 0
    assert {stamp_to_ns(m.clock) for m in ticks[-5:]} == {10_000_000}
    assert any("waiting for the commands answering t = 0.010 s on /b/cmd_wrench (no answer "
               "for" in m.msg for m in logs), [m.msg for m in logs]
    to_b.publish(_command(10_000_000))
    assert ros.spin_until(lambda: clock.step_index == 2, timeout=10.0)


def test_a_plant_on_the_shared_clock_steps_on_its_command_and_the_clock(ros):
    plant = ros.start(PlantSimulator, {"mode": "lockstep", "rate_hz": 100.0,
                                       "lockstep.clock": "shared", "lockstep.timeout": 30.0},
                      namespace="vessel1")
    odometry = ros.collect(Odometry, "/vessel1/odom")
    ticks = ros.collect(ClockMsg, "/clock")
    to_plant = ros.publisher(WrenchStamped, "/vessel1/cmd_wrench")
    clock = ros.publisher(ClockMsg, "/clock")
    assert ros.spin_until(lambda: odometry, timeout=10.0)
    to_plant.publish(_command(0))
    ros.spin_for(0.3)
    assert plant.step_index == 0                        # answered; the clock not there yet
    clock.publish(ClockMsg(clock=ns_to_stamp(10_000_000)))
    assert ros.spin_until(lambda: stamp_to_ns(odometry[-1].header.stamp) == 10_000_000,
                          timeout=10.0)
    assert plant.step_index == 1
    clock.publish(ClockMsg(clock=ns_to_stamp(20_000_000)))      # the clock first this time
    ros.spin_for(0.3)
    assert plant.step_index == 1
    to_plant.publish(_command(10_000_000))
    assert ros.spin_until(lambda: stamp_to_ns(odometry[-1].header.stamp) == 20_000_000,
                          timeout=10.0)
    ros.spin_for(0.2)
    # It publishes no /clock of its own, and counted no timeout.
    assert {stamp_to_ns(msg.clock) for msg in ticks} == {10_000_000, 20_000_000}
    assert plant.lockstep_timeouts == 0


def test_the_clock_sends_its_time_again_while_it_waits_at_a_step(ros):
    """A plant whose subscription matched after the advance hears the clock's time later."""
    clock = ros.start(LockstepClockNode, {"vessels": ["a"], "rate_hz": 100.0,
                                          "lockstep.timeout": 30.0})
    ticks = ros.collect(ClockMsg, "/clock")
    to_a = ros.publisher(WrenchStamped, "/a/cmd_wrench")
    assert ros.spin_until(lambda: ticks, timeout=10.0)
    to_a.publish(_command(0))
    assert ros.spin_until(lambda: clock.step_index == 1, timeout=10.0)
    # Nothing answers step 1 (and the timeout is long): 10 ms is sent again and again.
    assert ros.spin_until(
        lambda: sum(stamp_to_ns(msg.clock) == 10_000_000 for msg in ticks) >= 3, timeout=10.0)
    assert clock.step_index == 1 and clock.lockstep_timeouts == 0
    assert {stamp_to_ns(msg.clock) for msg in ticks} == {0, 10_000_000}


def test_a_plant_on_the_shared_clock_sends_its_first_odometry_until_the_clock_moves(ros):
    """The clock may come up after the first command: answered again, it hears it."""
    plant = ros.start(PlantSimulator, {"mode": "lockstep", "rate_hz": 100.0,
                                       "lockstep.clock": "shared", "lockstep.timeout": 30.0},
                      namespace="vessel1")
    odometry = ros.collect(Odometry, "/vessel1/odom")
    to_plant = ros.publisher(WrenchStamped, "/vessel1/cmd_wrench")
    clock = ros.publisher(ClockMsg, "/clock")
    assert ros.spin_until(lambda: odometry, timeout=10.0)
    to_plant.publish(_command(0))
    assert ros.spin_until(lambda: plant._answered, timeout=10.0)
    answered_at = len(odometry)
    assert ros.spin_until(lambda: len(odometry) >= answered_at + 3, timeout=10.0)
    assert plant.step_index == 0
    assert {stamp_to_ns(msg.header.stamp) for msg in odometry} == {0}
    clock.publish(ClockMsg(clock=ns_to_stamp(10_000_000)))
    assert ros.spin_until(lambda: plant.step_index == 1, timeout=10.0)
    ros.spin_for(0.5)
    # Once stepped, it waits for the command of step 1, sending that odometry again.
    stamps = [stamp_to_ns(msg.header.stamp) for msg in odometry]
    first = stamps.index(10_000_000)
    assert set(stamps[first:]) == {10_000_000} and len(stamps) - first >= 2, stamps[-5:]


def test_a_fleet_starts_when_its_clock_comes_up_after_the_first_command(ros):
    """
    The lockstep clock started after a vessel's controller answered the first odometry.

    Its command went out before the clock subscribed; the plant sends that odometry
    again, the controller answers it again (no second step) and the fleet steps.
    """
    from vessel_control.nodes.adaptive_controller import AdaptiveControllerNode
    from vessel_control.nodes.trajectory_generator import TrajectoryGenerator

    commands = ros.collect(WrenchStamped, "/vessel1/cmd_wrench", 1000)
    lockstep = {"mode": "lockstep", "use_sim_time": True}
    controller = ros.start(AdaptiveControllerNode, dict(lockstep, start_state="active"),
                           namespace="vessel1")
    ros.start(TrajectoryGenerator, {"use_sim_time": True}, namespace="vessel1")
    plant = ros.start(PlantSimulator, {"mode": "lockstep", "lockstep.clock": "shared",
                                       "lockstep.timeout": 30.0}, namespace="vessel1")
    # The generator's first horizon needs /clock at 0, as the clock node sends at start-up.
    zero = ros.publisher(ClockMsg, "/clock")
    assert ros.spin_until(lambda: zero.publish(ClockMsg()) or plant._answered, timeout=30.0)
    ros.spin_for(0.5)
    assert plant.step_index == 0
    clock = ros.start(LockstepClockNode, {"vessels": ["vessel1"], "lockstep.timeout": 30.0})
    assert ros.spin_until(lambda: clock.step_index >= 50, timeout=60.0), \
        (clock.step_index, clock.clock.pending)
    assert clock.lockstep_timeouts == 0 and plant.step_index >= 49
    # The first odometry was answered more than once, always with the same command.
    first = [wrench_to_vector(m)[0] for m in commands if stamp_to_ns(m.header.stamp) == 0]
    assert len(first) >= 2
    for tau in first[1:]:
        np.testing.assert_array_equal(tau, first[0])
    assert controller.supervisor.restarts == 0
