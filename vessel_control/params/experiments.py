"""The paper's two experiments (Section 4) as ready-made set-ups."""

from dataclasses import dataclass, field

from vessel_control.core.adaptive import AdaptiveController, AdaptiveGains
from vessel_control.core.control import LinearizingController
from vessel_control.core.disturbances import PaperDisturbance
from vessel_control.core.errors import ParameterError
from vessel_control.core.model import VesselModel
from vessel_control.core.simulation import simulate_continuous, simulate_sampled
from vessel_control.core.trajectories import EllipseTrajectory, RestToRestTrajectory

LAWS = ("O", "L")


@dataclass
class Experiment:
    """A closed-loop set-up: plant, disturbance, reference, initial state, horizon."""

    name: str
    trajectory: object
    eta0: tuple
    nu0: tuple = (0.0, 0.0, 0.0)
    duration: float = 40.0
    horizons: tuple = ()          # times at which I(t) is read besides the end
    model: VesselModel = field(default_factory=VesselModel)
    disturbance: object = field(default_factory=PaperDisturbance)
    gains: AdaptiveGains = field(default_factory=AdaptiveGains)

    def controller(self, law):
        """A fresh controller O (adaptive, model-free) or L (linearizing, knows M, D)."""
        if law == "O":
            return AdaptiveController(self.gains)
        if law == "L":
            return LinearizingController(self.model, k_p=self.gains.k_p, lam=self.gains.lam)
        raise ParameterError(f"law must be one of {LAWS}, got {law!r}")

    def run(self, law, rate_hz=None, integrator="accurate", substeps=10, progress=None):
        """Simulate with ``law``; ``rate_hz=None`` runs the continuous-time loop."""
        common = dict(controller=self.controller(law), trajectory=self.trajectory,
                      model=self.model, disturbance=self.disturbance, eta0=self.eta0,
                      nu0=self.nu0, duration=self.duration, progress=progress)
        mode = "continuous" if rate_hz is None else f"{rate_hz:g} Hz"
        label = f"{self.name} {law} {mode}"
        if rate_hz is None:
            return simulate_continuous(label=label, **common)
        return simulate_sampled(rate_hz=rate_hz, integrator=integrator, substeps=substeps,
                                label=label, **common)


def ellipse_experiment(duration=60.0):
    """Experiment 1: the turning ellipse, eta(0) = (5 m, 7.5 m, 0.5 rad), v(0) = 0."""
    return Experiment("ellipse", EllipseTrajectory(), eta0=(5.0, 7.5, 0.5), duration=duration,
                      horizons=(40.0,))


def rest_to_rest_experiment(duration=40.0):
    """Experiment 2: Bezier rest-to-rest to (10 m, 15 m, 0) in 15 s from (0.1, 0.1, 0.5)."""
    return Experiment("rest_to_rest", RestToRestTrajectory(eta_final=(10.0, 15.0, 0.0),
                                                           t_final=15.0),
                      eta0=(0.1, 0.1, 0.5), duration=duration, horizons=(15.0,))
