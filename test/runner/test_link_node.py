"""
The plant simulator's impaired link, with the nodes: lockstep against the core, and realtime.

In lockstep a command delay of d steps is the core's loop delay of d periods, to the
last digits; odometry that is late, lost, duplicated or reordered still gives a healthy run
inside the margin of docs/equations.md. In realtime the link never delivers early.
"""

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import yaml

from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.messages.build import vector_to_wrench
from vessel_control.messages.read import stamp_to_ns
from vessel_control.nodes.plant_simulator import PlantSimulator
from vessel_control.params.experiments import load_experiment
from vessel_control.params.files import resolve_config
from vessel_control.runner.engine import run_scenario

COMPARED = ("eta", "nu", "e", "e_dot", "s", "z", "k_hat", "eta_d", "disturbance")


def _config(tmp_path, link, loop_delay=0.0, name="link.yaml"):
    """config/ellipse.yaml with the plant's link and the controller's loop_delay set."""
    with open(resolve_config("ellipse"), encoding="utf-8") as handle:
        document = yaml.safe_load(handle)
    plant = document["plant_simulator"]["ros__parameters"]
    plant["link"] = {"seed": 4, **{direction: dict(values) for direction, values in link.items()}}
    document["adaptive_controller"]["ros__parameters"]["gains"]["loop_delay"] = loop_delay
    path = tmp_path / name
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    return str(path)


def _error_after(result, t0):
    late = result.t >= t0
    return (float(np.max(np.hypot(result.e[late, 0], result.e[late, 1]))),
            float(np.max(np.abs(result.e[late, 2]))))


def test_a_command_delay_in_lockstep_is_the_core_loop_delay_to_1e9(tmp_path):
    config = _config(tmp_path, {"cmd": {"delay": 0.03}}, loop_delay=0.03)
    run = run_scenario(config, duration=10.0)
    arguments = load_experiment(config, 10.0).sampled_arguments()
    reference = simulate_sampled(**dict(arguments, delay=3))
    result = run.result
    assert result.t.shape == reference.t.shape == (1001,)
    differences = {name: float(np.max(np.abs(getattr(result, name) -
                                             getattr(reference, name)))) for name in COMPARED}
    # The bag's tau is what the controller sent; the core's is what the plant applied.
    differences["tau"] = float(np.max(np.abs(result.tau - reference.info["tau_computed"])))
    assert max(differences.values()) <= 1e-9, differences
    assert run.info["link"]["cmd"]["sent"] >= 1000 and run.info["health"]["problems"] == []


def test_late_and_lossy_odometry_and_commands_still_track_inside_the_margin(tmp_path):
    # 20 ms each way and 10 % loss both ways: 4 periods of loop delay, predicted.
    link = {"odom": {"delay": 0.02, "loss": 0.1}, "cmd": {"delay": 0.02, "loss": 0.1}}
    run = run_scenario(_config(tmp_path, link, loop_delay=0.04), duration=16.0)
    position, yaw = _error_after(run.result, 12.0)
    assert position <= 0.05 and yaw <= 0.05, (position, yaw)
    odom = run.info["link"]["odom"]
    assert 0.07 <= odom["lost"] / odom["sent"] <= 0.13, odom
    health = run.info["health"]
    assert health["problems"] == [], health
    # The rows are the steps the controller took: the odometry that got through, in time.
    assert health["expected_steps"] < 1600 and health["steps"] >= 0.95 * health["expected_steps"]
    assert np.all(np.isfinite(run.result.eta))


def test_duplicated_and_reordered_odometry_never_makes_the_controller_step_twice(tmp_path):
    link = {"odom": {"duplicate": 0.2, "reorder": 0.1}}
    run = run_scenario(_config(tmp_path, link), duration=6.0)
    odom = run.info["link"]["odom"]
    assert odom["duplicated"] > 0 and odom["reordered"] > 0, odom
    stamps = run.result.t
    assert np.all(np.diff(stamps) > 0)                  # one step per stamp, in order
    # A reordered (older) odometry is ignored, a duplicate answered once: one step per
    # sample (the first, the start-up handshake, is not on the link) but the reordered.
    assert odom["sent"] == 600 and len(stamps) == 601 - odom["reordered"]
    assert run.info["health"]["problems"] == [], run.info["health"]
    assert max(_error_after(run.result, 5.5)) < 0.2


def test_lockstep_over_an_impaired_link_is_deterministic(tmp_path):
    link = {"odom": {"delay": 0.01, "jitter": 0.02, "loss": 0.05},
            "cmd": {"loss": 0.05, "duplicate": 0.1}}
    config = _config(tmp_path, link, loop_delay=0.02)
    first, second = run_scenario(config, duration=3.0), run_scenario(config, duration=3.0)
    assert first.info["link"] == second.info["link"]
    for name in ("t", *COMPARED, "tau"):
        assert np.array_equal(getattr(first.result, name), getattr(second.result, name)), name


def test_realtime_odometry_is_never_delivered_before_its_delay(ros):
    truth = ros.collect(Odometry, "odom/truth")
    odom = ros.collect(Odometry, "odom")
    arrivals = []
    ros.probe.create_subscription(
        Odometry, "odom", lambda msg: arrivals.append(
            (stamp_to_ns(msg.header.stamp), ros.probe.get_clock().now().nanoseconds)), 100)
    ros.start(PlantSimulator, {"mode": "realtime", "rate_hz": 50.0, "link.odom.delay": 0.08,
                               "link.odom.loss": 0.2, "link.seed": 1})
    assert ros.spin_until(lambda: len(arrivals) >= 40, timeout=30.0)
    # Wall clock, one-sided: a busy machine makes messages later, never earlier.
    assert min(arrived - stamp for stamp, arrived in arrivals) >= 0.08e9
    assert len(truth) > len(odom)                       # the truth is every step, unimpaired
    assert {stamp_to_ns(m.header.stamp) for m in odom} <= \
        {stamp_to_ns(m.header.stamp) for m in truth}


def test_realtime_commands_act_no_earlier_than_the_link_delivers_them(ros):
    plant = ros.start(PlantSimulator, {"mode": "realtime", "rate_hz": 50.0,
                                       "link.cmd.delay": 0.3, "command_timeout": 5.0})
    odom = ros.collect(Odometry, "odom")
    pub = ros.publisher(WrenchStamped, "cmd_wrench")
    assert ros.spin_until(lambda: len(odom) >= 2)
    tau = np.array([2.0, -1.0, 0.5])
    pub.publish(vector_to_wrench(tau, 0, "base_link"))
    sent = plant.get_clock().now().nanoseconds
    assert ros.spin_until(lambda: plant.link_counts()["cmd"]["sent"] == 1, timeout=10.0)
    assert ros.spin_until(lambda: np.any(plant._plant.command), timeout=10.0)
    applied = plant._plant.command_ns
    np.testing.assert_array_equal(plant._plant.command, tau)
    assert (applied - sent) * 1e-9 >= 0.3               # one-sided, as above


@pytest.mark.parametrize("name, value, message", [
    ("link.odom.loss", 1.0, "link.odom.loss"),
    ("link.cmd.delay", -0.02, "link.cmd.delay"),
])
def test_a_bad_link_parameter_is_refused_by_name(tmp_path, name, value, message):
    direction, field = name.split(".")[1:]
    config = _config(tmp_path, {direction: {field: value}})
    with pytest.raises(Exception, match=message):
        run_scenario(config, duration=1.0)


def test_the_bag_of_an_impaired_run_gives_back_its_rows(tmp_path):
    from vessel_control.commands.analyze import load_run

    link = {"odom": {"delay": 0.02, "loss": 0.1}, "cmd": {"loss": 0.1}}
    bag = tmp_path / "bag"
    run = run_scenario(_config(tmp_path, link, loop_delay=0.02), duration=3.0, bag=str(bag))
    result, info, _ = load_run(bag)
    assert info["info"]["link"]["odom"]["lost"] == run.info["link"]["odom"]["lost"] > 0
    for name in ("t", *COMPARED, "tau"):
        np.testing.assert_array_equal(getattr(result, name), getattr(run.result, name), name)
