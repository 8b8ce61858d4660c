"""The command for the period it holds (gains.predict_sample): exact, and at 10 Hz."""

import math

import numpy as np
import pytest

from benchmarks.vessels import _ellipse
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.surface import sample_drift, surface_term
from vessel_control.core.metrics import performance_index
from vessel_control.params.tuning_file import tune_vessel
from vessel_control.params.vessels import load_vessel

#: The law in its linear range near the surface (a switching gain far above A^-1 s) and
#: one sample's correction (nominal_inertia = the inertia): the command is -(m / h) q.
NEAR = {"k_hat0": (1e6, 1e-9, 1e-9), "nominal_inertia": (2.0, 3.0, 0.5),
        "lam": (1.5, 0.7, 2.0)}


def test_the_drift_is_lambda_h_e_dot_or_the_braking_curves_change():
    e, e_dot, lam = (0.3, -2.0, 0.1), (-0.8, 1.2, 0.4), (1.5, 0.7, 2.0)
    assert sample_drift(e, e_dot, 0.1, lam) == pytest.approx([0.15 * -0.8, 0.07 * 1.2, 0.08])
    braking = (0.2, 0.05, math.inf)
    expected = [surface_term(x + 0.1 * v, lm, b) - surface_term(x, lm, b)
                for x, v, lm, b in zip(e, e_dot, lam, braking)]
    assert sample_drift(e, e_dot, 0.1, lam, braking) == pytest.approx(expected, rel=1e-15)
    assert expected[2] == pytest.approx(0.08, rel=1e-12)     # inside the knee: the line


@pytest.mark.parametrize("predict", [False, True])
def test_the_command_aims_at_the_surface_one_period_on(predict):
    # At rest in heading and yaw rate, so the frames agree: tau_n = -(m / h) q with
    # q = s, or s + Lambda h e_dot one period on.
    h = 0.1
    law = AdaptiveController(AdaptiveGains(predict_sample=predict, **NEAR), dt=h)
    eta, nu = (0.3, -2.0, 0.0), (-0.8, 1.2, 0.0)
    out = law.step(eta, nu, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    e, e_dot = np.array(eta), np.array(nu)
    lam, m = np.array(NEAR["lam"]), np.array(NEAR["nominal_inertia"])
    q = e_dot + lam * e + (lam * h * e_dot if predict else 0.0)
    np.testing.assert_allclose(out.tau_n, -(m / h) * q, rtol=1e-9)


@pytest.mark.parametrize("delay", [0.0, 0.05])
def test_the_body_command_is_rotated_at_the_heading_of_the_periods_middle(delay):
    h, psi, r = 0.1, 0.4, 0.9
    gains = AdaptiveGains(predict_sample=True, loop_delay=delay, **NEAR)
    law = AdaptiveController(gains, dt=h)
    out = law.step((1.0, -0.5, psi), (0.3, 0.2, r), (0.0, 0.0, 0.2), (0.1, 0.0, 0.0))
    turned = psi + r * (delay + h / 2)
    c, s = math.cos(turned), math.sin(turned)
    t = out.tau_n
    np.testing.assert_allclose(out.tau, [c * t[0] + s * t[1], -s * t[0] + c * t[1], t[2]],
                               rtol=1e-12)


def test_the_rule_commands_for_the_period():
    assert tune_vessel(load_vessel("paper"), 10.0).tuning.gains["predict_sample"] is True


def _index_at_10_hz(**changes):
    gains = tune_vessel(load_vessel("paper"), 10.0).tuning.gains
    gains.pop("tau_max", None)
    gains.update(changes)
    run = _ellipse(AdaptiveGains(**gains), 10.0)
    return performance_index(run.t, run.e, run.e_dot)[-1]


def test_the_paper_ellipse_at_10_hz_comes_within_15_percent_of_100_hz():
    # I(40) 2.83 against 2.47 (+14 %); the paper's step with the same gains: 3.27 (+32 %).
    reference = _ellipse(AdaptiveGains(), 100.0)
    at_100 = performance_index(reference.t, reference.e, reference.e_dot)[-1]
    assert _index_at_10_hz() <= 1.15 * at_100
    assert _index_at_10_hz(predict_sample=False) > 1.25 * at_100
