"""
Controller O's anti-windup from what the vessel gets: the achieved wrench.

A command the thrusters cannot deliver freezes z and K_hat at the next step (conditional
integration); through the supply vessel's six thrusters, a beam current beyond their
capacity winds z up thousands of times past its knee without it and not at all with it.
"""

import math

import numpy as np
import pytest

from vessel_control.core.laws.adaptive import AdaptiveController, DELIVERY_TOLERANCE
from vessel_control.core.laws.gains import AdaptiveGains
from vessel_control.core.laws.scaling import BisScaling, ScaledController
from vessel_control.core.loop.sampled import simulate_sampled
from vessel_control.core.thrusters.actuator import ThrusterActuator
from vessel_control.core.thrusters.qp import QPAllocator
from vessel_control.core.vessel.current import Current
from vessel_control.params.experiments import load_experiment
from vessel_control.params.thrusters import load_thrusters

ETA, NU = (0.4, -0.3, 0.2), (0.1, 0.0, 0.05)
REFERENCE = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def _stepped(achieved_share):
    """Two steps; between them the vessel is said to get ``share`` of the first command."""
    law = AdaptiveController(AdaptiveGains(), dt=0.01)
    first = law.step(ETA, NU, *REFERENCE)
    before = law.state
    if achieved_share is not None:
        law.achieved(first.tau * achieved_share)
    law.step(ETA, NU, *REFERENCE)
    return law, before


@pytest.mark.parametrize("share, frozen", [
    (None, False), (1.0, False), (1.0 + 0.5 * DELIVERY_TOLERANCE, False), (0.9, True),
    (0.0, True)])
def test_an_undelivered_command_freezes_z_and_k_hat_at_the_next_step(share, frozen):
    law, before = _stepped(share)
    # Frozen: z and K_i only leak, z_+ = z / (1 + h kappa), K_+ = K / (1 + h beta).
    leaked_z = before.z / (1.0 + 0.01 * 0.1)
    leaked_k = before.k_hat / (1.0 + 0.01 * np.array(law.gains.beta))
    assert np.allclose(law.state.z, leaked_z, rtol=0, atol=1e-15) == frozen
    assert np.allclose(law.state.k_hat, leaked_k, rtol=0, atol=1e-15) == frozen
    assert law.undelivered_steps == int(frozen)


def test_the_command_answered_can_be_named():
    law = AdaptiveController(AdaptiveGains(), dt=0.01)
    law.step(ETA, NU, *REFERENCE)
    assert law.achieved((1.0, 2.0, 3.0), commanded=(1.0, 2.0, 3.0))
    assert not law.achieved((1.0, 2.0, 3.0), commanded=(1.0, 2.5, 3.0))


def test_a_scaled_law_takes_the_achieved_wrench_in_si():
    scaling = BisScaling(76.2, 6.0e6)
    law = ScaledController(AdaptiveController(AdaptiveGains()), scaling, dt=0.1)
    tau = np.array(law.step((4.0, -3.0, 0.2), NU, *REFERENCE).tau)
    assert law.achieved(tau)                       # the same wrench, in N and N m
    assert not law.achieved(tau * 0.5)


def _beam_overload(feedback, bounded):
    """Supply DP through its thrusters; 3.5 m/s beam current from 60 s to 240 s."""
    arguments = load_experiment("supply_dp", 420.0).sampled_arguments()
    inner = arguments["controller"].law
    if not bounded:
        inner.gains = inner.gains.with_(tau_max=None, k_hat_max=math.inf, z_max=math.inf)
        inner.__init__(inner.gains, inner.dt)
    arguments["current"] = Current(0.5, math.pi / 2, changes=((60.0, 3.5), (240.0, 0.5)))
    layout = load_thrusters("supply")
    run = simulate_sampled(**arguments, actuator=ThrusterActuator(layout, QPAllocator(layout)),
                           achieved_feedback=feedback)
    return run, inner


def test_the_achieved_wrench_keeps_z_and_k_hat_from_winding_up_in_an_overload():
    knee = np.array(load_experiment("supply_dp").controller.gains.axes("integral_knee"))
    wound, _ = _beam_overload(feedback=False, bounded=False)
    held, law = _beam_overload(feedback=True, bounded=False)
    # Without: z far past its knee (the integral term stuck at k_I); with: within a few
    # knees (2.2 with the lead of the shipped file; the file's z_max is the knee itself).
    assert np.max(np.abs(wound.z[:, 1])) > 100.0 * knee[1]
    assert np.max(np.abs(held.z), axis=0)[1] < 3.0 * knee[1]
    assert np.max(held.k_hat) < 0.01 * np.max(wound.k_hat)
    assert law.undelivered_steps > 1000
    # Back on station after the drop: within 0.5 m for the last minute.
    late = held.t >= 360.0
    assert np.max(np.hypot(held.e[late, 0], held.e[late, 1])) < 0.5
