"""
The sliding surface's braking curve (gains.braking).

The paper's surface near the reference, a curve the vessel can stop on far from it, and
what it does to a vessel pushed far off.
"""

import math

import numpy as np
import pytest

from vessel_control.core.errors import ParameterError, ShapeError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.surface import surface_term, surface_terms
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.params.experiments import load_experiment

CASES = [(0.7644, 0.0036), (2.0, 0.5), (1.0, 1e-6), (0.3, 4.0)]


@pytest.mark.parametrize("lam, braking", CASES)
def test_the_term_is_lambda_e_inside_the_knee_and_the_braking_curve_beyond(lam, braking):
    knee = braking / (2 * lam * lam)
    for e in np.linspace(-knee, knee, 41):
        assert surface_term(e, lam, braking) == lam * e
    for e in (1.5 * knee, 10 * knee, 1e4 * knee):
        for sign in (1.0, -1.0):
            expected = sign * (math.sqrt(2 * braking * e) - braking / (2 * lam))
            assert surface_term(sign * e, lam, braking) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize("lam, braking", CASES)
def test_the_curve_meets_the_line_in_value_and_slope_and_never_asks_more_than_a(lam, braking):
    knee = braking / (2 * lam * lam)
    step = 1e-7 * knee
    below, above = surface_term(knee - step, lam, braking), surface_term(knee + step, lam,
                                                                         braking)
    assert above - below == pytest.approx(2 * step * lam, rel=1e-6)     # one slope, lam
    # On s = 0 the speed is f(e); the deceleration it asks for is f(e) f'(e): a / 2 at
    # the knee, rising towards a (the braking given) far out, never past it.
    for e in knee * np.array([1.0, 1.01, 2.0, 10.0, 1e3, 1e6]):
        f = surface_term(e, lam, braking)
        slope = (surface_term(e * (1 + 1e-7), lam, braking) - f) / (e * 1e-7)
        assert f * slope <= braking * (1 + 1e-6)
    assert surface_term(1e6 * knee, lam, braking) * math.sqrt(braking / (2e6 * knee)) \
        == pytest.approx(braking, rel=1e-3)


def test_the_array_form_is_the_scalar_form_and_inf_is_the_papers_surface():
    rng = np.random.default_rng(11)
    lam = np.array([0.5, 2.0, 1.0])
    braking = np.array([0.01, math.inf, 3.0])
    for e in rng.normal(scale=[1.0, 5.0, 0.5], size=(200, 3)):
        expected = [surface_term(v, lm, b) if math.isfinite(b) else lm * v
                    for v, lm, b in zip(e, lam, braking)]
        np.testing.assert_array_equal(surface_terms(e, lam, braking), expected)
    assert surface_terms([3.0, -2.0, 0.0], lam, [math.inf] * 3).tolist() == [1.5, -4.0, 0.0]


def test_the_law_with_infinite_braking_is_the_papers_to_the_bit():
    rng = np.random.default_rng(5)
    laws = [AdaptiveController(AdaptiveGains(), dt=0.01),
            AdaptiveController(AdaptiveGains(braking=(math.inf,) * 3), dt=0.01)]
    for _ in range(50):
        args = [tuple(rng.normal(size=3).tolist()) for _ in range(4)]
        assert laws[0].step_values(*args) == laws[1].step_values(*args)


def test_near_the_reference_the_bent_surface_is_the_papers():
    paper = AdaptiveController(AdaptiveGains(), dt=0.01)
    bent = AdaptiveController(AdaptiveGains(braking=(1.0, 1.0, 1.0)), dt=0.01)
    # The knees a / (2 lam^2): 0.5, 0.125, 0.125 for the paper's lam = (1, 2, 2).
    near = ((0.4, -0.1, 0.12), (0.0, 0.1, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert paper.step_values(*near) == bent.step_values(*near)
    far = ((30.0, -0.1, 0.12),) + near[1:]
    assert paper.step_values(*far)[4][0] > bent.step_values(*far)[4][0] > 0.0


@pytest.mark.parametrize("braking, overshoot, settled", [(None, (-0.1, 0.1), 52.0),
                                                         ("paper", (2.5, 4.0), 60.0)])
def test_a_supply_vessel_30_m_off_comes_back_without_overshoot(braking, overshoot, settled):
    # config/supply_dp.yaml's law (its braking from the tuning rule), its capacity as the
    # command's limit, 0.5 m/s current from 45 deg, 10 Hz; the vessel starts 30 m off in
    # sway. The paper's surface asks for a speed the thrusters cannot take off in time.
    arguments = load_experiment("supply_dp", 150.0).sampled_arguments()
    if braking == "paper":
        law = arguments["controller"].law
        law.__init__(law.gains.with_(braking=(math.inf,) * 3), law.dt)
    arguments["eta0"] = (0.0, 30.0, 0.0)
    run = simulate_sampled(**arguments)
    past = float(-run.e[:, 1].min())                 # beyond the reference, towards -y
    assert overshoot[0] < past < overshoot[1]
    distance = np.hypot(run.e[:, 0], run.e[:, 1])
    back = next(t for t in run.t if np.all(distance[run.t >= t] <= 0.5))
    assert back <= settled


@pytest.mark.parametrize("braking, error, match", [
    ((math.nan, 1.0, 1.0), ParameterError, r"braking\[0\] must be finite"),
    ((1.0, -1.0, 1.0), ParameterError, r"braking\[1\] must be in \(0, inf\]"),
    ((1.0, 0.0, 1.0), ParameterError, r"braking\[1\] must be in \(0, inf\]"),
    ((1.0, 2.0), ShapeError, r"braking must be a number or have shape \(3,\)"),
    ("fast", ParameterError, "braking must be a number or three numbers"),
])
def test_a_bad_braking_is_refused_naming_it(braking, error, match):
    with pytest.raises(error, match=match):
        AdaptiveGains(braking=braking)


def test_one_braking_value_is_every_axis_and_inf_is_allowed_per_axis():
    assert AdaptiveGains(braking=0.5).braking == (0.5, 0.5, 0.5)
    assert AdaptiveGains(braking=[1, math.inf, 2]).braking == (1.0, math.inf, 2.0)


def test_a_parameters_file_with_a_bad_braking_is_refused_naming_the_parameter(tmp_path):
    from vessel_control.params.files import resolve_config

    text = open(resolve_config("supply_dp"), encoding="utf-8").read()
    line = next(row for row in text.splitlines() if row.strip().startswith("braking:"))
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace(line, "      braking: [0.1, -0.1, 0.1]"), encoding="utf-8")
    with pytest.raises(ParameterError, match=r"adaptive_controller: gains\.braking"):
        load_experiment(str(bad), 1.0)
