"""
A fleet without ROS: names, places, the lockstep rule and what each vessel changes.

The run is the same for every vessel moved along x only if nothing in the loop depends on
the absolute position: checked here for every disturbance model and both laws' surfaces.
"""

import math

import numpy as np
import pytest

from vessel_control.core.disturbances import (ConstantDisturbance, GaussMarkovDisturbance,
                                              PaperDisturbance, SinusoidalDisturbance)
from vessel_control.core.errors import ParameterError
from vessel_control.core.fleet import (fleet_group, fleet_offsets, frame_prefix, group_spec,
                                       LockstepClock, prefixed_frame, SharedClockStep,
                                       vessel_count, vessel_names)
from vessel_control.core.reference.trajectories import EllipseTrajectory, TranslatedTrajectory
from vessel_control.messages.cdr import clock_from_cdr, clock_to_cdr
from vessel_control.params.files import load_parameters_file, resolve_config
from vessel_control.params.fleet import any_namespace_document, clock_settings, vessel_overrides
from vessel_control.params.generator import generator_settings


@pytest.mark.parametrize("value, count", [(1, 1), (10, 10), ("3", 3), (" 2 ", 2), ("+4", 4)])
def test_vessel_count_takes_integers_and_their_text(value, count):
    assert vessel_count(value) == count


@pytest.mark.parametrize("value", [0, -1, "0", "-2", 2.5, "2.5", "two", "", None, True, 3.0,
                                   "1e1", [2]])
def test_vessel_count_refuses_anything_else_naming_the_parameter(value):
    with pytest.raises(ParameterError, match=r"vessels must be an integer >= 1, got "):
        vessel_count(value)


def test_names_frames_and_offsets():
    assert vessel_names(3) == ["vessel1", "vessel2", "vessel3"]
    assert frame_prefix("vessel2") == frame_prefix("/vessel2/") == "vessel2/"
    assert frame_prefix("") == ""
    assert prefixed_frame("vessel2/", "odom") == "vessel2/odom"
    assert prefixed_frame("vessel2/", "vessel2/odom") == "vessel2/odom"      # once
    assert prefixed_frame("", "odom") == "odom"
    assert fleet_offsets(3, 25.0) == [[0.0, 0.0], [25.0, 0.0], [50.0, 0.0]]
    assert fleet_offsets(1) == [[0.0, 0.0]]


@pytest.mark.parametrize("spacing", [-1.0, math.inf, math.nan, "10"])
def test_offsets_refuse_a_bad_spacing(spacing):
    with pytest.raises(ParameterError, match="spacing must be a finite number >= 0"):
        fleet_offsets(2, spacing)


def test_the_clock_advances_once_every_member_answered_its_step():
    clock = LockstepClock(["vessel1", "vessel2", "vessel3"], 1e7)
    assert clock.stamp_ns == 0 and clock.pending == ["vessel1", "vessel2", "vessel3"]
    assert not clock.answer("vessel2", 0)
    assert not clock.answer("vessel2", 0)                        # a repeat counts once
    assert not clock.answer("vessel1", 10_000_000)               # not this step's
    assert clock.pending == ["vessel1", "vessel3"]
    assert not clock.answer("vessel1", 0)
    assert clock.answer("vessel3", 0)
    assert clock.advance() == 10_000_000 and clock.step_index == 1
    assert clock.pending == ["vessel1", "vessel2", "vessel3"]
    assert not clock.answer("vessel1", 0)                        # a late one of step 0
    for _ in range(299):
        for member in clock.members:
            clock.answer(member, clock.stamp_ns)
        clock.advance()
    assert clock.stamp_ns == 3_000_000_000                       # no drift over the grid
    with pytest.raises(ParameterError, match="'vessel9' is not a member"):
        clock.answer("vessel9", clock.stamp_ns)


@pytest.mark.parametrize("members, period, match", [
    ([], 1e7, "distinct members"), (["a", "a"], 1e7, "distinct members"),
    (["a"], 0.0, "period_ns"), (["a"], math.nan, "period_ns")])
def test_the_clock_refuses_bad_members_and_periods(members, period, match):
    with pytest.raises(ParameterError, match=match):
        LockstepClock(members, period)


def test_a_plant_on_the_shared_clock_steps_on_the_later_of_command_and_clock():
    step = SharedClockStep()
    assert not step.tick(0, 10)                 # the clock at the current step: no
    assert not step.answer(10)                  # answered, the clock not there yet
    assert step.tick(10, 10)                    # and now it is
    step.stepped()
    assert not step.answered
    assert not step.tick(20, 20)                # the clock first this time
    assert step.answer(20)
    step.stepped()
    assert not step.tick(5, 30)                 # an older clock reading changes nothing
    assert step.clock_ns == 20


def test_clock_messages_read_back():
    for stamp in (0, 10_000_000, 1_234_567_890_123):
        assert clock_from_cdr(clock_to_cdr(stamp)) == stamp


def test_a_translated_trajectory_is_the_same_trajectory_moved():
    base = EllipseTrajectory()
    moved = TranslatedTrajectory(base, [40.0, -5.0])
    for t in (0.0, 1.3, 17.0):
        eta, eta_dot, eta_ddot = moved.sample(t)
        ref = base.sample(t)
        np.testing.assert_array_equal(eta, ref[0] + [40.0, -5.0, 0.0])
        np.testing.assert_array_equal(eta_dot, ref[1])
        np.testing.assert_array_equal(eta_ddot, ref[2])
    with pytest.raises(ParameterError, match="offset"):
        TranslatedTrajectory(base, [1.0, math.nan])


def test_the_generator_offset_moves_any_trajectory_and_keeps_its_path_length():
    for values in ({}, {"trajectory.type": "rest_to_rest"}):
        plain = generator_settings(values)
        moved = generator_settings(dict(values, offset=[80.0, 0.0]))
        assert moved.path_duration == plain.path_duration > 0
        np.testing.assert_array_equal(moved.trajectory.sample(3.0)[0],
                                      plain.trajectory.sample(3.0)[0] + [80.0, 0.0, 0.0])
    assert not isinstance(generator_settings({}).trajectory, TranslatedTrajectory)
    assert isinstance(generator_settings({"offset": [0.0, 1.0]}).trajectory,
                      TranslatedTrajectory)


@pytest.mark.parametrize("disturbance", [
    PaperDisturbance(1.0), ConstantDisturbance([1.0, -2.0, 0.3], "earth"),
    ConstantDisturbance([1.0, -2.0, 0.3], "body"),
    SinusoidalDisturbance([[1.0, 0.5, 0.1]], [[0.3, 0.7, 1.1]], [[0.0, 1.0, 2.0]], "earth"),
    GaussMarkovDisturbance([0.5, 0.5, 0.05], 5.0, seed=3)])
def test_no_disturbance_depends_on_the_absolute_position(disturbance):
    nu = np.array([0.4, -0.1, 0.05])
    for t, psi in ((0.0, 0.5), (3.21, -2.0), (12.0, 7.0)):
        here = disturbance.body_force(t, np.array([5.0, 7.5, psi]), nu)
        there = disturbance.body_force(t, np.array([85.0, -32.5, psi]), nu)
        np.testing.assert_array_equal(here, there)


def test_vessel_overrides_prefix_the_files_frames_and_move_pose_and_reference():
    document = load_parameters_file(resolve_config("ellipse"))
    out = vessel_overrides(document, "vessel2/", [40.0, 0.0], shared_clock=True)
    assert out["plant_simulator"] == {
        "frame_id": "vessel2/odom", "child_frame_id": "vessel2/base_link",
        "initial.eta": [45.0, 7.5, 0.5], "lockstep.clock": "shared"}
    assert out["trajectory_generator"] == {
        "frame_id": "vessel2/odom", "child_frame_id": "vessel2/base_link",
        "offset": [40.0, 0.0]}
    assert out["adaptive_controller"] == {"frame_id": "vessel2/odom",
                                          "body_frame_id": "vessel2/base_link"}
    # The first vessel of a fleet: frames only; its pose and reference stay bit for bit.
    first = vessel_overrides(document, "vessel1/")
    assert "initial.eta" not in first["plant_simulator"]
    assert "offset" not in first["trajectory_generator"]
    # A file without frames or pose: the defaults are prefixed and moved.
    bare = vessel_overrides({}, "v/", [1.0, 2.0])
    assert bare["plant_simulator"]["initial.eta"] == [1.0, 2.0, 0.0]
    assert bare["adaptive_controller"]["body_frame_id"] == "v/base_link"


def test_any_namespace_document_keeps_wildcards_and_full_names():
    raw = {"plant_simulator": {"ros__parameters": {"rate_hz": 50.0}},
           "/**": {"ros__parameters": {"use_sim_time": True}},
           "/vessel2/adaptive_controller": {"ros__parameters": {"law": "adaptive"}}}
    assert list(any_namespace_document(raw)) == ["/**/plant_simulator", "/**",
                                                 "/vessel2/adaptive_controller"]


@pytest.mark.parametrize("values, match", [
    ({"vessels": []}, "vessels must be a non-empty list"),
    ({"vessels": ["vessel1", "vessel1"]}, "vessels must be distinct"),
    ({"vessels": ["vessel1", "/"]}, "vessels must be distinct, non-empty"),
    ({"command_topic": "/cmd_wrench"}, "command_topic must be a relative topic name"),
    ({"rate_hz": 0.0}, "rate_hz"),
    ({"lockstep.timeout": -1.0}, "lockstep.timeout")])
def test_the_clock_node_refuses_bad_parameters_naming_them(values, match):
    with pytest.raises(ParameterError, match=match):
        clock_settings(values)


def test_the_clock_node_settings():
    settings = clock_settings({"vessels": ["/vessel1/", "vessel2"], "rate_hz": 50.0})
    assert settings.vessels == ("vessel1", "vessel2")
    assert settings.period_ns == 2e7 and settings.command_topic == "cmd_wrench"


@pytest.mark.parametrize("count, groups, sizes", [
    (1, 1, [1]), (2, 2, [1, 1]), (5, 1, [5]), (5, 2, [3, 2]), (10, 3, [4, 3, 3]),
    (10, 4, [3, 3, 2, 2]), (7, 7, [1] * 7)])
def test_a_fleets_groups_are_contiguous_blocks_the_larger_first(count, groups, sizes):
    blocks = [fleet_group(count, index, groups) for index in range(groups)]
    assert [len(block) for block in blocks] == sizes
    assert [i for block in blocks for i in block] == list(range(count))


@pytest.mark.parametrize("count, index, groups, match", [
    (2, 0, 3, "3 groups for 2 vessels"), (4, 2, 2, r"group index must be an integer in 0\.\.1"),
    (4, -1, 2, "group index"), (4, 0, 0, "the number of groups must be an integer >= 1"),
    (4, 1.0, 2, "group index")])
def test_a_fleet_group_refuses_bad_counts_and_indices(count, index, groups, match):
    with pytest.raises(ParameterError, match=match):
        fleet_group(count, index, groups)


@pytest.mark.parametrize("text, parsed", [("1/1", (0, 1)), ("2/3", (1, 3)), (" 3 / 3 ", (2, 3))])
def test_group_spec_reads_one_based_groups(text, parsed):
    assert group_spec(text) == parsed


@pytest.mark.parametrize("text", ["0/2", "3/2", "2", "1/2/3", "a/b", "-1/2", "1.5/2", ""])
def test_group_spec_refuses_anything_but_i_of_p(text):
    with pytest.raises(ParameterError, match="a group is I/P"):
        group_spec(text)
