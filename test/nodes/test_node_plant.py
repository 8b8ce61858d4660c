"""plant_simulator alone, against commands the test publishes."""

import math

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rosgraph_msgs.msg import Clock as ClockMsg

from vessel_control.core.disturbances import (CompositeDisturbance, ConstantDisturbance,
                                              GaussMarkovDisturbance, NoDisturbance,
                                              PaperDisturbance, SinusoidalDisturbance)
from vessel_control.core.vessel.current import Current
from vessel_control.core.vessel.integration import integrate_plant
from vessel_control.core.vessel.model import FossenModel, VesselModel, wrap_angle
from vessel_control.messages.build import vector_to_wrench
from vessel_control.messages.read import odometry_to_state, stamp_to_ns, wrench_to_vector
from vessel_control.nodes import plant_steps
from vessel_control.nodes.plant_simulator import PlantSimulator

RATE = 50.0
H = 1.0 / RATE
ETA0 = [1.0, -2.0, 3.1]          # yaw close to pi: the quaternion wraps it
NU0 = [0.5, 0.1, 0.2]
TAU = np.array([2.0, -1.0, 0.5])
BASE = {"mode": "lockstep", "rate_hz": RATE, "initial.eta": ETA0, "initial.nu": NU0}

SINUSOIDS = {"amplitudes": [0.3, 0.2, 0.1, 0.1, 0.0, 0.05],
             "frequencies": [0.5, 1.0, 2.0, 3.0, 0.0, 1.5]}
DISTURBANCES = {
    "none": ({}, NoDisturbance()),
    "paper": ({"disturbance.models": ["paper"]}, PaperDisturbance()),
    "sum": ({"disturbance.models": ["constant", "sinusoids", "gauss_markov"],
             "disturbance.constant.value": [0.5, -0.2, 0.1],
             "disturbance.constant.frame": "body",
             "disturbance.sinusoids.amplitudes": SINUSOIDS["amplitudes"],
             "disturbance.sinusoids.frequencies": SINUSOIDS["frequencies"],
             "disturbance.sinusoids.phases": [0.0] * 6,
             "disturbance.gauss_markov.sigma": [0.2, 0.2, 0.05],
             "disturbance.gauss_markov.time_constant": 2.0,
             "disturbance.gauss_markov.seed": 7},
            CompositeDisturbance([
                ConstantDisturbance([0.5, -0.2, 0.1], "body"),
                SinusoidalDisturbance(np.reshape(SINUSOIDS["amplitudes"], (2, 3)),
                                      np.reshape(SINUSOIDS["frequencies"], (2, 3))),
                GaussMarkovDisturbance([0.2, 0.2, 0.05], 2.0, seed=7)])),
}


def offline(disturbance, commands, eta0=ETA0, nu0=NU0, model=None):
    """States 0..len(commands) of the core integration with each command held."""
    model = model or VesselModel()
    disturbance.reset()
    states = [np.array(eta0 + nu0, dtype=float)]
    for k, tau in enumerate(commands):
        states.append(integrate_plant(model, disturbance, states[-1], tau, k * H, k * H + H,
                                      "rk4", 10))
    return np.array(states)


def assert_state(msg, expected, atol=1e-12):
    _, eta, nu = odometry_to_state(msg)
    np.testing.assert_allclose(eta[0:2], expected[0:2], rtol=0, atol=atol)
    assert abs(wrap_angle(eta[2] - expected[2])) <= atol
    np.testing.assert_allclose(nu, expected[3:6], rtol=0, atol=atol)


class Answerer:
    """
    Plays the controller: answers the odometry of each step with a command.

    Subscribes before the plant starts, so that the first odometry is heard.
    """

    def __init__(self, ros):
        self.ros, self.plant = ros, None
        self.odom = ros.collect(Odometry, "odom")
        self.applied = ros.collect(WrenchStamped, "disturbance/applied")
        self.clock = ros.collect(ClockMsg, "/clock")
        self.pub = None

    def latest(self, step):
        stamp = round(step * H * 1e9)
        found = [m for m in self.odom if stamp_to_ns(m.header.stamp) == stamp]
        return found[-1] if found else None

    def run(self, commands, first=0):
        """Answer steps ``first``, ``first + 1``, ... with ``commands``."""
        if self.pub is None:
            self.pub = self.ros.publisher(WrenchStamped, "cmd_wrench")
        for k, tau in enumerate(commands, start=first):
            assert self.ros.spin_until(lambda: self.latest(k) is not None), f"no odometry {k}"
            self.pub.publish(vector_to_wrench(tau, stamp_to_ns(self.latest(k).header.stamp),
                                              "base_link"))
            assert self.ros.spin_until(lambda: self.plant.step_index == k + 1), f"no step {k}"
        assert self.ros.spin_until(lambda: self.latest(first + len(commands)) is not None)


def start_plant(ros, overrides):
    answerer = Answerer(ros)
    answerer.plant = ros.start(PlantSimulator, dict(BASE, **overrides))
    return answerer.plant, answerer


@pytest.mark.parametrize("name", list(DISTURBANCES))
def test_constant_wrench_matches_the_core_integration(ros, name):
    overrides, disturbance = DISTURBANCES[name]
    plant, answerer = start_plant(ros, overrides)
    commands = [TAU] * 25
    answerer.run(commands)
    expected = offline(disturbance, commands)
    for k, state in enumerate(expected):
        assert_state(answerer.latest(k), state)
    # Stamps are k / rate_hz exactly, the same as /clock.
    stamps = sorted({stamp_to_ns(m.header.stamp) for m in answerer.odom})
    assert stamps == [round(k * H * 1e9) for k in range(len(commands) + 1)]
    assert ros.spin_until(
        lambda: sorted({stamp_to_ns(m.clock) for m in answerer.clock}) == stamps)
    assert answerer.odom[0].header.frame_id == "odom"
    assert answerer.odom[0].child_frame_id == "base_link"
    assert plant.lockstep_timeouts == 0
    # The applied disturbance is the core's d_E at each sample.
    disturbance.reset()
    for msg in answerer.applied:
        k = round(stamp_to_ns(msg.header.stamp) * 1e-9 / H)
        state = expected[k]
        np.testing.assert_allclose(wrench_to_vector(msg)[0],
                                   disturbance.body_force(k * H, state[0:3], state[3:6]),
                                   rtol=0, atol=1e-12)
        assert msg.header.frame_id == "base_link"


@pytest.mark.parametrize("scales", [{}, {"model.coriolis": 0.5, "model.quadratic_damping": 3.0}])
def test_the_fossen_model_steps_as_the_core_integrates_it(ros, scales):
    """model.kind fossen: the odometry is the core's FossenModel integrated, to 1e-9."""
    overrides, disturbance = DISTURBANCES["paper"]
    plant, answerer = start_plant(ros, {**overrides, "model.kind": "fossen", **scales})
    commands = [TAU * (1.0 + 0.1 * k) for k in range(20)]
    answerer.run(commands)
    model = FossenModel(coriolis=scales.get("model.coriolis", 1.0),
                        quadratic=scales.get("model.quadratic_damping", 1.0))
    expected = offline(disturbance, commands, model=model)
    for k, state in enumerate(expected):
        assert_state(answerer.latest(k), state, atol=1e-9)
    # The test can tell the two models apart: the paper's would be far off by the end.
    linear = offline(disturbance, commands)
    assert np.max(np.abs(linear[-1] - expected[-1])) > 1e-3
    assert plant.lockstep_timeouts == 0


SUPPLY_TAU = np.array([2.0e5, -5.0e4, 1.0e6])       # N, N, N m: the SI supply vessel's scale


@pytest.mark.parametrize("current", [{}, {"current.speed": 0.5, "current.direction": 2.0,
                                          "current.variation.sigma": 0.1,
                                          "current.variation.seed": 5}],
                         ids=["still", "current"])
def test_a_vessel_description_steps_as_the_core_integrates_it(ros, current):
    """vessel: supply (SI), in still water or a varying current: the core's model, to 1e-9."""
    from vessel_control.params.vessels import load_vessel

    plant, answerer = start_plant(ros, {"vessel": "supply", **current})
    commands = [SUPPLY_TAU * (1.0 + 0.1 * k) for k in range(20)]
    answerer.run(commands)
    model = load_vessel("supply").model()
    flow = None if not current else Current(0.5, 2.0, sigma=0.1, seed=5)
    states = [np.array(ETA0 + NU0, dtype=float)]
    for k, tau in enumerate(commands):
        states.append(integrate_plant(model, NoDisturbance(), states[-1], tau, k * H,
                                      k * H + H, "rk4", 10, current=flow))
    for k, state in enumerate(states):
        assert_state(answerer.latest(k), state, atol=1e-9)
    # Not the paper's dimensionless vessel, and the current moved it.
    assert np.max(np.abs(offline(NoDisturbance(), commands)[-1] - states[-1])) > 1e-3
    if current:
        still = [states[0]]
        for k, tau in enumerate(commands):
            still.append(integrate_plant(model, NoDisturbance(), still[-1], tau, k * H,
                                         k * H + H, "rk4", 10))
        # A 6e6 kg hull takes ~90 s (M / D) to follow the water: small, far above 1e-9.
        assert np.max(np.abs(still[-1][0:2] - states[-1][0:2])) > 1e-4
    assert plant.lockstep_timeouts == 0


def test_waits_for_the_first_command_then_times_out_holding_the_last(ros):
    plant, answerer = start_plant(ros, {"lockstep.timeout": 0.05,
                                        "lockstep.on_timeout": "hold"})
    # Before any command: no step, the first odometry is sent again.
    ros.spin_for(0.35)
    assert plant.step_index == 0
    assert len([m for m in answerer.odom if stamp_to_ns(m.header.stamp) == 0]) >= 2
    assert plant.lockstep_timeouts == 0
    answerer.run([TAU])
    # No more answers: the plant steps on the timeout with TAU held.
    assert ros.spin_until(lambda: answerer.latest(4) is not None, timeout=5.0)
    assert plant.lockstep_timeouts >= 3
    expected = offline(NoDisturbance(), [TAU] * 4)
    for k in range(5):
        assert_state(answerer.latest(k), expected[k])


def test_stays_at_rest_until_odom_has_the_subscribers_it_waits_for(ros):
    """lockstep.wait_for_subscribers: a recorder started beside it misses no step."""
    plant, answerer = start_plant(ros, {"lockstep.wait_for_subscribers": 2})
    pub = ros.publisher(WrenchStamped, "cmd_wrench")
    first = vector_to_wrench(TAU, 0, "base_link")
    assert ros.spin_until(lambda: answerer.latest(0) is not None)
    pub.publish(first)                   # answered, but odom has one subscriber, not two
    ros.spin_for(0.5)
    assert plant.step_index == 0
    assert len([m for m in answerer.odom if stamp_to_ns(m.header.stamp) == 0]) >= 2
    recorder = ros.collect(Odometry, "odom")     # the second subscriber
    assert ros.spin_until(lambda: plant._odom_pub.get_subscription_count() == 2)
    pub.publish(first)                   # the controller answers the resent odometry
    assert ros.spin_until(lambda: plant.step_index == 1)
    assert ros.spin_until(lambda: any(stamp_to_ns(m.header.stamp) == round(H * 1e9)
                                      for m in recorder))
    assert_state(answerer.latest(1), offline(NoDisturbance(), [TAU])[1])
    assert plant.lockstep_timeouts == 0


def test_by_default_waits_for_the_answer_and_says_for_what(ros, monkeypatch):
    """lockstep.on_timeout: wait (the default): no step without its answer, however late."""
    monkeypatch.setattr(plant_steps, "WAIT_REPORT_PERIOD", 0.5)
    logs = ros.collect(Log, "/rosout")
    plant, answerer = start_plant(ros, {"lockstep.timeout": 0.05})
    assert plant.settings.lockstep_on_timeout == "wait"
    assert ros.spin_until(lambda: any(
        "waiting for the first command on /cmd_wrench from a controller; is "
        "adaptive_controller running and active?" in m.msg for m in logs))
    answerer.run([TAU])
    ros.spin_for(1.2)                     # 24 timeouts' worth: none is taken
    assert plant.step_index == 1 and plant.lockstep_timeouts == 0
    assert plant.waiting_for() == "the command answering odometry t = 0.020 s on /cmd_wrench"
    # What the step waits on goes out again: its odometry and its /clock.
    assert len([m for m in answerer.odom if stamp_to_ns(m.header.stamp) == 20_000_000]) >= 2
    assert len([m for m in answerer.clock if stamp_to_ns(m.clock) == 20_000_000]) >= 2
    waits = [m.msg for m in logs if m.msg.startswith("waiting for the command answering")]
    assert waits and all("odometry t = 0.020 s on /cmd_wrench (no answer for" in text and
                         "lockstep.on_timeout: wait" in text for text in waits), waits
    # The late answer steps it, with exactly that command.
    answerer.run([-TAU], first=1)
    assert_state(answerer.latest(2), offline(NoDisturbance(), [TAU, -TAU])[2])
    assert plant.lockstep_timeouts == 0


def test_hold_is_a_runtime_choice_and_counted(ros):
    plant, answerer = start_plant(ros, {"lockstep.timeout": 0.2})
    answerer.run([TAU])
    ros.spin_for(0.5)
    assert plant.step_index == 1
    assert set_plant(plant, "lockstep.on_timeout", "hold")
    assert ros.spin_until(lambda: plant.lockstep_timeouts >= 2, timeout=5.0)
    assert plant._diagnostic_values()["lockstep_timeouts"] == plant.lockstep_timeouts
    assert set_plant(plant, "lockstep.on_timeout", "wait")
    held = plant.step_index
    ros.spin_for(0.6)
    assert plant.step_index == held


def set_plant(plant, name, value):
    from rclpy.parameter import Parameter
    return plant.set_parameters([Parameter(name, value=value)])[0].successful


def test_refuses_commands_in_another_frame_or_not_finite(ros):
    plant, answerer = start_plant(ros, {})
    pub = ros.publisher(WrenchStamped, "cmd_wrench")
    assert ros.spin_until(lambda: answerer.latest(0) is not None)
    pub.publish(vector_to_wrench(TAU, 0, "odom"))
    bad = vector_to_wrench(TAU, 0, "base_link")
    bad.wrench.force.y = math.nan
    pub.publish(bad)
    assert ros.spin_until(lambda: plant.dropped_messages == 2)
    assert plant.step_index == 0
    stale = vector_to_wrench(TAU, 12345, "base_link")    # answers no odometry
    pub.publish(stale)
    assert ros.spin_until(lambda: plant.stale_commands == 1)
    assert plant.step_index == 0
    answerer.pub = pub
    answerer.run([TAU])
    assert_state(answerer.latest(1), offline(NoDisturbance(), [TAU])[1])


def test_warns_once_about_ignored_wrench_components(ros):
    logs = ros.collect(Log, "/rosout")
    plant, answerer = start_plant(ros, {})
    pub = ros.publisher(WrenchStamped, "cmd_wrench")
    for k in range(2):
        assert ros.spin_until(lambda: answerer.latest(k) is not None)
        msg = vector_to_wrench(TAU, round(k * H * 1e9), "base_link")
        msg.wrench.torque.x = 3.0
        msg.wrench.force.z = -1.0
        pub.publish(msg)
        assert ros.spin_until(lambda: plant.step_index == k + 1)
    ros.spin_for(0.1)
    warnings = [m for m in logs if m.name == "plant_simulator" and "ignored" in m.msg]
    assert len(warnings) == 1
    assert "force.z, torque.x and torque.y" in warnings[0].msg
    # The planar components were used as sent.
    assert_state(answerer.latest(2), offline(NoDisturbance(), [TAU, TAU])[2])


def test_external_disturbance_in_earth_and_body_frames(ros):
    plant, answerer = start_plant(ros, {"disturbance.models": ["paper"]})
    pub = ros.publisher(WrenchStamped, "disturbance")
    earth = np.array([1.0, 0.5, -0.2])
    body = np.array([-0.3, 0.4, 0.1])
    base = PaperDisturbance()

    def applied_is(expected_disturbance, k):
        state = expected[k]
        value = expected_disturbance.body_force(k * H, state[0:3], state[3:6])
        return lambda: any(stamp_to_ns(m.header.stamp) == round(k * H * 1e9) and np.allclose(
            wrench_to_vector(m)[0], value, rtol=0, atol=1e-12) for m in answerer.applied)

    with_earth = CompositeDisturbance([base, ConstantDisturbance(earth, "earth")])
    expected = offline(with_earth, [TAU] * 3)
    pub.publish(vector_to_wrench(earth, 0, "odom"))
    # While waiting for the first command the plant re-sends step 0, now with the force.
    assert ros.spin_until(applied_is(with_earth, 0))
    answerer.run([TAU] * 3)
    for k in range(4):
        assert_state(answerer.latest(k), expected[k])

    pub.publish(vector_to_wrench(body, 0, "base_link"))
    pub.publish(vector_to_wrench(body, 0, "map"))      # neither frame: dropped
    assert ros.spin_until(lambda: plant.dropped_messages == 1)
    with_body = CompositeDisturbance([base, ConstantDisturbance(body, "body")])
    start = plant.state
    commands = [TAU] * 3
    answerer.run(commands, first=3)
    state = start
    for k, tau in enumerate(commands, start=3):
        state = integrate_plant(VesselModel(), with_body, state, tau, k * H, k * H + H, "rk4", 10)
        assert_state(answerer.latest(k + 1), state)


def _integrates_the_elapsed_time(odom, first_ns, tau, k):
    """Odometry k+1 is odometry k integrated over the wall time between their stamps."""
    h = 0.01
    _, eta, nu = odometry_to_state(odom[k])
    _, eta_next, nu_next = odometry_to_state(odom[k + 1])
    t0 = (stamp_to_ns(odom[k].header.stamp) - first_ns) * 1e-9
    t1 = (stamp_to_ns(odom[k + 1].header.stamp) - first_ns) * 1e-9
    substeps = max(1, math.ceil(10 * (t1 - t0) / h - 1e-9))
    predicted = integrate_plant(VesselModel(), NoDisturbance(), np.concatenate([eta, nu]),
                                tau, t0, t1, "rk4", substeps)
    difference = predicted - np.concatenate([eta_next, nu_next])
    difference[2] = wrap_angle(difference[2])              # the yaw passes pi here
    return bool(np.all(np.abs(difference) <= 1e-12))


def test_realtime_integrates_the_wall_time_and_applies_a_command_as_it_arrives(ros):
    odom = ros.collect(Odometry, "odom")
    plant = ros.start(PlantSimulator, dict(BASE, mode="realtime", rate_hz=100.0,
                                           command_timeout=math.inf))
    pub = ros.publisher(WrenchStamped, "cmd_wrench")
    assert ros.spin_until(lambda: len(odom) >= 3)
    pub.publish(vector_to_wrench(TAU, 0, "base_link"))      # any stamp in realtime
    assert ros.spin_until(lambda: len(odom) >= 30)
    first = stamp_to_ns(odom[0].header.stamp)
    zero = np.zeros(3)
    used = []
    for k in range(len(odom) - 1):
        used.append("zero" if _integrates_the_elapsed_time(odom, first, zero, k) else
                    "tau" if _integrates_the_elapsed_time(odom, first, TAU, k) else "split")
    # Zero until the command, one interval split at its arrival, the command from then on.
    switch = used.index("split")
    assert set(used[:switch]) == {"zero"} and set(used[switch + 1:]) == {"tau"}, used
    # Stamps are the state's instants on the node's clock (wall time), increasing.
    stamps = [stamp_to_ns(m.header.stamp) for m in odom]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert abs(stamps[-1] - plant.get_clock().now().nanoseconds) < 2e9


def test_realtime_thrust_goes_to_zero_when_commands_stop(ros):
    odom = ros.collect(Odometry, "odom")
    plant = ros.start(PlantSimulator, dict(BASE, mode="realtime", rate_hz=100.0,
                                           command_timeout=0.2))
    pub = ros.publisher(WrenchStamped, "cmd_wrench")
    assert ros.spin_until(lambda: len(odom) >= 3)
    pub.publish(vector_to_wrench(TAU, 0, "base_link"))
    sent = plant.get_clock().now().nanoseconds
    assert ros.spin_until(lambda: plant.command_timeouts == 1, timeout=10.0)
    zeroed = plant.get_clock().now().nanoseconds
    count = len(odom)
    assert ros.spin_until(lambda: len(odom) >= count + 15)
    first = stamp_to_ns(odom[0].header.stamp)
    after = [k for k, m in enumerate(odom[:-1]) if stamp_to_ns(m.header.stamp) > zeroed]
    assert after and all(_integrates_the_elapsed_time(odom, first, np.zeros(3), k)
                         for k in after[1:])
    # Not before the timeout (wall clock: only the lower bound is asserted).
    assert (zeroed - sent) * 1e-9 > 0.2
