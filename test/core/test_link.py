"""The impaired link of the core: each impairment against what it must do, message by message."""

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError
from vessel_control.core.link import (ImpairedLink, impairment_draws, IMPAIRMENTS, LinkImpairment,
                                      loop_impairments, loop_stream)
from vessel_control.params.plant import plant_settings

MS = 1_000_000          # ns


def _stream(link, count=200, period=10 * MS, horizon=None):
    """Send 0..count-1 one period apart; return [(delivered at, item)] polled every 1 ms."""
    out = []
    end = horizon if horizon is not None else count * period + 500 * MS
    sends = {k * period: k for k in range(count)}
    for now in range(0, end, MS):
        if now in sends:
            link.send(sends[now], now)
        out.extend((now, item) for item in link.deliver(now))
    return out


def test_a_link_without_impairments_delivers_each_message_at_once_in_order():
    link = ImpairedLink(LinkImpairment())
    assert not link.impairment.active
    out = _stream(link, count=50)
    assert out == [(k * 10 * MS, k) for k in range(50)]
    assert link.counts() == {"sent": 50, "lost": 0, "duplicated": 0, "reordered": 0,
                             "delivered": 50, "in_flight": 0}


def test_a_fixed_delay_delivers_every_message_exactly_that_late():
    link = ImpairedLink(LinkImpairment(delay=0.03))
    assert _stream(link, count=50) == [(k * 10 * MS + 30 * MS, k) for k in range(50)]


def test_lockstep_rounds_the_delay_to_whole_steps():
    link = ImpairedLink(LinkImpairment(delay=0.026), step_ns=10 * MS)
    link.send("a", 0)
    assert link.deliver(20 * MS) == [] and link.deliver(30 * MS) == ["a"]


def test_jitter_stays_within_its_bounds_and_lets_messages_overtake():
    link = ImpairedLink(LinkImpairment(delay=0.005, jitter=0.04), seed=3)
    out = _stream(link, count=400)
    lateness = np.array([now - item * 10 * MS for now, item in out])
    assert sorted(item for _, item in out) == list(range(400))      # none lost
    assert lateness.min() >= 5 * MS and lateness.max() <= 45 * MS + MS
    # uniform on [5, 45) ms: the mean near 25 ms (400 draws: standard error 0.6 ms)
    assert abs(lateness.mean() / MS - 25.0) < 3.0
    order = [item for _, item in out]
    assert any(b < a for a, b in zip(order, order[1:]))               # overtaken


def test_loss_drops_its_share_and_the_same_seed_drops_the_same_messages():
    first = _stream(ImpairedLink(LinkImpairment(loss=0.1), seed=5), count=2000)
    again = _stream(ImpairedLink(LinkImpairment(loss=0.1), seed=5), count=2000)
    other = _stream(ImpairedLink(LinkImpairment(loss=0.1), seed=6), count=2000)
    assert first == again and first != other
    lost = 2000 - len(first)
    assert 150 <= lost <= 250                           # binomial(2000, 0.1): sd 13


def test_duplicates_come_right_after_the_original():
    link = ImpairedLink(LinkImpairment(duplicate=0.3), seed=1)
    out = [item for _, item in _stream(link, count=300)]
    assert sorted(set(out)) == list(range(300))
    twice = [k for k in range(300) if out.count(k) == 2]
    assert len(twice) == link.duplicated and 60 <= len(twice) <= 120
    for k in twice:
        at = out.index(k)
        assert out[at + 1] == k


def test_reordering_swaps_a_message_with_the_next_one():
    link = ImpairedLink(LinkImpairment(reorder=0.2), seed=2)
    out = [item for _, item in _stream(link, count=300)]
    held_at_the_end = link.in_flight                    # the last one, if it was held
    assert sorted(out) == list(range(300 - held_at_the_end))
    swapped = [k for k in range(len(out) - 1) if out[k + 1] == out[k] - 1]
    assert len(swapped) == link.reordered - held_at_the_end
    assert 30 <= link.reordered <= 90                   # binomial(300, 0.2) less chains
    # Apart from the swapped neighbours, the order is the order sent.
    for k in swapped:
        out[k], out[k + 1] = out[k + 1], out[k]
    assert out == list(range(300 - held_at_the_end))


def test_changing_one_impairment_does_not_reshuffle_the_others():
    lossy = _stream(ImpairedLink(LinkImpairment(loss=0.2), seed=9), count=500)
    lossy_jittery = _stream(ImpairedLink(LinkImpairment(loss=0.2, jitter=0.002), seed=9),
                            count=500)
    assert sorted(i for _, i in lossy) == sorted(i for _, i in lossy_jittery)


@pytest.mark.parametrize("field, value, message", [
    ("delay", -0.01, "link.cmd.delay must be in [0, inf), got -0.01"),
    ("jitter", float("nan"), "link.cmd.jitter must be finite, got nan"),
    ("loss", 1.0, "link.cmd.loss must be in [0, 1), got 1"),
    ("duplicate", -0.1, "link.cmd.duplicate must be in [0, 1), got -0.1"),
    ("reorder", "often", "link.cmd.reorder must be a number, got 'often'"),
])
def test_bad_impairments_are_refused_naming_the_field(field, value, message):
    with pytest.raises(ParameterError) as caught:
        LinkImpairment(**{field: value}, name="link.cmd.")
    assert str(caught.value) == message


@pytest.mark.parametrize("direction", ["odom", "cmd"])
def test_the_plant_parameters_build_both_directions(direction):
    values = {f"link.{direction}.{name}": 0.01 * (k + 1) for k, name in enumerate(IMPAIRMENTS)}
    link = plant_settings(values).link
    assert link[direction] == LinkImpairment(0.01, 0.02, 0.03, 0.04, 0.05,
                                             name=f"link.{direction}.")
    other = "cmd" if direction == "odom" else "odom"
    assert not link[other].active
    with pytest.raises(ParameterError, match=f"link.{direction}.loss must be in"):
        plant_settings({f"link.{direction}.loss": 1.5})


# --- the offline loop's link ----------------------------------------------------------------
@pytest.mark.parametrize("loop_name, link_name, value", [
    ("loss", "loss", 1.0), ("loss", "loss", -0.1), ("loss", "loss", float("nan")),
    ("loss", "loss", "often"), ("latency", "delay", -0.01), ("jitter", "jitter", -0.01),
    ("jitter", "jitter", float("inf")),
])
def test_the_offline_loop_refuses_what_the_link_refuses_in_the_same_words(loop_name, link_name,
                                                                          value):
    with pytest.raises(ParameterError) as by_link:
        LinkImpairment(**{link_name: value})
    with pytest.raises(ParameterError) as by_loop:
        loop_impairments(**{loop_name: value})
    assert str(by_loop.value) == str(by_link.value).replace(link_name, loop_name, 1)


@pytest.mark.parametrize("kwargs, message", [
    ({"delay": 1.5}, "delay must be a whole number of control periods >= 0, got 1.5"),
    ({"delay": -1}, "delay must be a whole number of control periods >= 0, got -1"),
    ({"noise": (0.1, -0.1, 0.0, 0.0, 0.0, 0.0)}, r"noise[1] must be in [0, inf), got -0.1"),
    ({"noise": (0.1,) * 5}, "noise must have shape (6,), got shape (5,)"),
    ({"seed": -1}, "seed must be an integer >= 0, got -1"),
    ({"delay": 2, "jitter": 0.01}, "give the loop delay either in periods (delay = 2) or in "
                                   "seconds (latency = 0, jitter = 0.01), not both"),
])
def test_the_offline_loop_refuses_its_own_forms_naming_the_argument(kwargs, message):
    with pytest.raises(ParameterError) as caught:
        loop_impairments(**kwargs)
    assert str(caught.value) == message


def test_the_offline_loop_takes_good_impairments_as_plain_values():
    assert loop_impairments(2.0, 0, (0.0,) * 6, 3.0) == (2, 0.0, None, 3, 0.0, 0.0)
    _, _, noise, _, latency, jitter = loop_impairments(noise=(0.1,) * 6, latency=0.02,
                                                       jitter=0.005)
    np.testing.assert_array_equal(noise, np.full(6, 0.1))
    assert (latency, jitter) == (0.02, 0.005)


def test_a_run_draws_each_impairment_from_its_own_stream_of_the_seed():
    """The streams are SeedSequence(seed).spawn(...)[0, 1, 2] as they always were."""
    lost, noise, extra = impairment_draws(4, 20, 0.5, np.full(6, 2.0), jitter=0.01)
    old = np.random.SeedSequence(4).spawn(3)
    np.testing.assert_array_equal(lost, np.random.default_rng(old[0]).random(20) < 0.5)
    np.testing.assert_array_equal(
        noise, np.random.default_rng(old[1]).standard_normal((20, 6)) * 2.0)
    np.testing.assert_array_equal(extra, np.random.default_rng(old[2]).random(20) * 0.01)
    for name, values in (("loss", lost), ("jitter", extra)):
        draws = np.random.default_rng(loop_stream(4, name)).random(20)
        np.testing.assert_array_equal(values, draws < 0.5 if name == "loss" else draws * 0.01)
    assert impairment_draws(4, 20, 0.0, None) == (None, None)
