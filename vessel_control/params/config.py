"""The parameters of the three nodes as plain data, and the core objects they build.

ROS parameters are flat: ``gains.k_p``, ``disturbance.paper.scale`` and so on (the
nested mappings of a parameters YAML file flatten to dotted names). This module lists
every parameter of each node as a :class:`ParameterSpec` (name, default, description,
range, read-only flag) and turns a mapping ``{name: value}`` into validated core objects
(:func:`plant_settings`, :func:`generator_settings`, :func:`controller_settings`). The
nodes declare their parameters from these tables and call the same builders at start-up
and on every runtime change, so a value is accepted or refused in one place, with or
without ROS. Every :class:`~vessel_control.core.errors.ParameterError` raised here starts with
the full parameter name.

It also reads parameters files (:func:`load_parameters_file`, :func:`node_parameters`) and
finds the package's own ``config/*.yaml`` (:func:`resolve_config`). No rclpy.
"""

import math
import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from vessel_control.core.adaptive import AdaptiveController, AdaptiveGains
from vessel_control.core.control import LinearizingController
from vessel_control.core.disturbances import (CompositeDisturbance, ConstantDisturbance,
                                         GaussMarkovDisturbance, NoDisturbance,
                                         PaperDisturbance, SinusoidalDisturbance)
from vessel_control.core.errors import ParameterError
from vessel_control.core.model import PAPER_D, PAPER_M, VesselModel
from vessel_control.core.simulation import INTEGRATORS
from vessel_control.core.trajectories import (EllipseTrajectory, RestToRestTrajectory,
                                         StationKeepingTrajectory)

PLANT_NODE = "plant_simulator"
GENERATOR_NODE = "trajectory_generator"
CONTROLLER_NODE = "adaptive_controller"
NODE_NAMES = (PLANT_NODE, GENERATOR_NODE, CONTROLLER_NODE)

MODES = ("realtime", "lockstep")
LAWS = ("adaptive", "linearizing")
FRAMES = ("earth", "body")
DISTURBANCE_MODELS = ("none", "paper", "constant", "sinusoids", "gauss_markov")
TRAJECTORY_TYPES = ("ellipse", "rest_to_rest", "station_keeping")
START_MODES = ("first_tick", "absolute")

INF = math.inf


@dataclass(frozen=True)
class ParameterSpec:
    """One ROS parameter: its name, default (which fixes its type) and constraints.

    ``low``/``high`` bound a scalar (inclusive unless ``low_open``/``high_open``);
    ``choices`` restricts a string (or each element of a string array); ``length``
    fixes the number of elements of a double array, ``multiple_of`` only its
    multiple (tables of K rows of 3). Doubles must be finite unless ``allow_inf``
    (``.inf`` meaning "no bound"). ``read_only`` parameters cannot change after start-up.
    """

    name: str
    default: Any
    description: str
    low: float = None
    high: float = None
    low_open: bool = False
    high_open: bool = False
    read_only: bool = False
    choices: tuple = ()
    length: int = None
    multiple_of: int = None
    allow_inf: bool = False

    @property
    def kind(self):
        """``'double' | 'integer' | 'bool' | 'string' | 'double_array' | 'string_array'``."""
        value = self.default
        if isinstance(value, bool):
            return "bool"
        if isinstance(value, int):
            return "integer"
        if isinstance(value, float):
            return "double"
        if isinstance(value, str):
            return "string"
        if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
            return "string_array"
        if isinstance(value, (list, tuple)) and value and all(
                isinstance(v, float) for v in value):
            return "double_array"
        raise TypeError(f"parameter {self.name}: unsupported default {value!r}")

    def range_text(self):
        """The bounds as an interval, e.g. ``(0, inf)``, or '' when unbounded."""
        if self.low is None and self.high is None:
            return ""
        low = "-inf" if self.low is None else f"{self.low:g}"
        high = "inf" if self.high is None else f"{self.high:g}"
        closed_high = (self.high is None and self.allow_inf) or (
            self.high is not None and not self.high_open)
        return (f"{'(' if self.low_open or self.low is None else '['}{low}, {high}"
                f"{']' if closed_high else ')'}")

    def constraints(self):
        """A human-readable summary of the constraints, for the descriptor."""
        parts = []
        if self.range_text():
            each = "each element " if self.kind == "double_array" else ""
            parts.append(f"{each}in {self.range_text()}")
        if self.choices:
            parts.append("one of " + ", ".join(self.choices))
        if self.length is not None:
            parts.append(f"{self.length} elements")
        if self.multiple_of is not None:
            parts.append(f"a multiple of {self.multiple_of} elements (rows of x, y, psi)")
        return "; ".join(parts)

    def check(self, value):
        """Return ``value`` converted to plain Python, or raise ParameterError."""
        kind = self.kind
        if kind == "double":
            number = _number(self.name, value)
            self._check_bounds(self.name, number)
            return number
        if kind == "integer":
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ParameterError(f"{self.name} must be an integer, got {value!r}")
            self._check_bounds(self.name, int(value))
            return int(value)
        if kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise ParameterError(f"{self.name} must be true or false, got {value!r}")
            return bool(value)
        if kind == "string":
            if not isinstance(value, str):
                raise ParameterError(f"{self.name} must be a string, got {value!r}")
            if self.choices and value not in self.choices:
                raise ParameterError(
                    f"{self.name} must be one of {', '.join(self.choices)}, got {value!r}")
            return value
        if kind == "string_array":
            items = list(value) if isinstance(value, (list, tuple)) else None
            if not items or not all(isinstance(v, str) for v in items):
                raise ParameterError(
                    f"{self.name} must be a non-empty list of strings, got {value!r}")
            for item in items:
                if self.choices and item not in self.choices:
                    raise ParameterError(
                        f"{self.name} entries must be among {', '.join(self.choices)}, "
                        f"got {item!r}")
            return items
        # double_array
        try:
            items = [_number(f"{self.name}[{i}]", v) for i, v in enumerate(value)]
        except TypeError as exc:
            raise ParameterError(f"{self.name} must be a list of numbers, got {value!r}") from exc
        if self.length is not None and len(items) != self.length:
            raise ParameterError(
                f"{self.name} must have {self.length} elements, got {len(items)}")
        if self.multiple_of is not None and (not items or len(items) % self.multiple_of):
            raise ParameterError(
                f"{self.name} must have a non-zero multiple of {self.multiple_of} elements, "
                f"got {len(items)}")
        for i, item in enumerate(items):
            self._check_bounds(f"{self.name}[{i}]", item)
        return items

    def _check_bounds(self, name, number):
        if math.isnan(number) or (math.isinf(number) and not self.allow_inf):
            raise ParameterError(f"{name} must be finite, got {number}")
        too_low = self.low is not None and (number < self.low or
                                            (self.low_open and number == self.low))
        too_high = self.high is not None and (number > self.high or
                                              (self.high_open and number == self.high))
        if too_low or too_high:
            raise ParameterError(f"{name} must be in {self.range_text()}, got {number}")


def _number(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    return float(value)


def _flat(matrix):
    return [float(v) for v in np.asarray(matrix, dtype=float).ravel()]


def _spec(*args, **kwargs):
    return ParameterSpec(*args, **kwargs)


_MODE = _spec("mode", "realtime",
              "realtime: steps on a wall-clock timer; lockstep: one step per exchanged "
              "message, driven by the plant's /clock", choices=MODES, read_only=True)
_MODEL = (
    _spec("model.M", _flat(PAPER_M),
          "inertia matrix M of (1) including added mass, 9 elements row by row "
          "(kg, kg m, kg m^2), symmetric positive definite", length=9),
    _spec("model.D", _flat(PAPER_D),
          "linear damping matrix D of (1), 9 elements row by row, positive definite",
          length=9),
)

PLANT_PARAMETERS = (
    _MODE,
    _spec("rate_hz", 100.0, "plant step rate (Hz); odometry is published once per step",
          low=0.0, low_open=True, read_only=True),
    _spec("integrator", "rk4",
          "plant integration between steps: rk4 (fixed substeps) or accurate (DOP853)",
          choices=INTEGRATORS, read_only=True),
    _spec("substeps", 10, "RK4 steps per plant step", low=1, read_only=True),
    *_MODEL,
    _spec("initial.eta", [0.0, 0.0, 0.0],
          "initial pose [x (m), y (m), psi (rad)] in frame_id", length=3, read_only=True),
    _spec("initial.nu", [0.0, 0.0, 0.0],
          "initial body-frame velocity [u (m/s), v (m/s), r (rad/s)]", length=3,
          read_only=True),
    _spec("frame_id", "odom", "Earth-fixed frame of the published pose", read_only=True),
    _spec("child_frame_id", "base_link",
          "body frame of the published twist and of cmd_wrench", read_only=True),
    _spec("disturbance.models", ["none"],
          "disturbance models summed into d_E of (1); the external 'disturbance' topic "
          "is added on top", choices=DISTURBANCE_MODELS),
    _spec("disturbance.paper.scale", 1.0,
          "scale of the paper's Earth-frame delta(t, psi) of Section 4"),
    _spec("disturbance.constant.value", [0.0, 0.0, 0.0],
          "constant force/moment [X (N), Y (N), N (N m)]", length=3),
    _spec("disturbance.constant.frame", "earth", "frame of the constant force",
          choices=FRAMES),
    _spec("disturbance.sinusoids.amplitudes", [0.0, 0.0, 0.0],
          "amplitudes a_k (N, N, N m), K rows of 3 for sum_k a_k sin(w_k t + phi_k)",
          multiple_of=3),
    _spec("disturbance.sinusoids.frequencies", [0.0, 0.0, 0.0],
          "angular frequencies w_k (rad/s), K rows of 3", multiple_of=3, low=0.0),
    _spec("disturbance.sinusoids.phases", [0.0, 0.0, 0.0],
          "phases phi_k (rad), K rows of 3", multiple_of=3),
    _spec("disturbance.sinusoids.frame", "earth", "frame of the sinusoids", choices=FRAMES),
    _spec("disturbance.gauss_markov.sigma", [0.0, 0.0, 0.0],
          "stationary standard deviation per axis (N, N, N m)", length=3, low=0.0),
    _spec("disturbance.gauss_markov.time_constant", 10.0, "correlation time T (s)",
          low=0.0, low_open=True),
    _spec("disturbance.gauss_markov.dt", 0.01,
          "grid on which the Gauss-Markov force is drawn and held (s)", low=0.0,
          low_open=True),
    _spec("disturbance.gauss_markov.seed", 0, "seed of the Gauss-Markov noise", low=0),
    _spec("disturbance.gauss_markov.mean", [0.0, 0.0, 0.0],
          "mean force added to the Gauss-Markov process (N, N, N m)", length=3),
    _spec("disturbance.gauss_markov.frame", "earth", "frame of the Gauss-Markov force",
          choices=FRAMES),
    _spec("lockstep.timeout", 1.0,
          "lockstep: wall-clock seconds to wait for the command answering the latest "
          "odometry before stepping with the last command held (.inf: wait forever)",
          low=0.0, low_open=True, allow_inf=True),
)

GENERATOR_PARAMETERS = (
    _spec("trajectory.type", "ellipse", "desired trajectory", choices=TRAJECTORY_TYPES,
          read_only=True),
    # The parameters of the trajectory itself may change while running (same time base).
    _spec("trajectory.ellipse.semi_axis_x", 10.0, "semi-axis along x (m)"),
    _spec("trajectory.ellipse.semi_axis_y", 15.0, "semi-axis along y (m)"),
    _spec("trajectory.ellipse.angular_rate", 0.2, "angular rate along the ellipse (rad/s)"),
    _spec("trajectory.ellipse.yaw_rate", 0.2, "yaw rate of the reference (rad/s)"),
    _spec("trajectory.ellipse.initial_yaw", math.pi / 2.0, "reference yaw at t = 0 (rad)"),
    _spec("trajectory.ellipse.center", [0.0, 0.0], "centre [x, y] (m)", length=2),
    _spec("trajectory.rest_to_rest.eta_start", [0.0, 0.0, 0.0],
          "start pose [x (m), y (m), psi (rad)]", length=3),
    _spec("trajectory.rest_to_rest.eta_final", [10.0, 15.0, 0.0],
          "final pose [x (m), y (m), psi (rad)]", length=3),
    _spec("trajectory.rest_to_rest.t_start", 0.0, "start of the manoeuvre (s, trajectory time)"),
    _spec("trajectory.rest_to_rest.t_final", 15.0, "end of the manoeuvre (s, trajectory time)"),
    _spec("trajectory.station_keeping.eta_hold", [0.0, 0.0, 0.0],
          "pose to hold [x (m), y (m), psi (rad)]", length=3),
    _spec("start_mode", "first_tick",
          "first_tick: trajectory time 0 is start_time seconds after the first tick (the "
          "first /clock message with use_sim_time); absolute: trajectory time 0 is the ROS "
          "time start_time", choices=START_MODES, read_only=True),
    _spec("start_time", 0.0, "delay after the first tick, or absolute ROS time (s)", low=0.0,
          read_only=True),
    _spec("publish_rate_hz", 10.0, "rate at which a horizon of reference points is published",
          low=0.0, low_open=True, read_only=True),
    _spec("sample_rate_hz", 100.0,
          "spacing of the reference points (Hz); equal to the plant's rate_hz, the points "
          "fall on the odometry stamps in lockstep", low=0.0, low_open=True, read_only=True),
    _spec("horizon", 0.3,
          "how far ahead of its tick each published horizon reaches (s); must exceed the "
          "publish period", low=0.0, low_open=True, read_only=True),
    _spec("frame_id", "odom", "Earth-fixed frame of the reference", read_only=True),
    _spec("child_frame_id", "base_link", "the vessel's body frame (joint name)",
          read_only=True),
    _spec("path.duration", 0.0,
          "length of the published nav_msgs/Path (s); 0 for one lap of the ellipse or the "
          "whole rest-to-rest manoeuvre", low=0.0, read_only=True),
    _spec("path.sample_rate_hz", 10.0, "pose spacing of the published path (Hz)", low=0.0,
          low_open=True, read_only=True),
)

CONTROLLER_PARAMETERS = (
    _MODE,
    _spec("law", "adaptive",
          "adaptive: controller O (22)-(23); linearizing: the model-based law L (31), which "
          "uses model.M and model.D", choices=LAWS, read_only=True),
    _spec("rate_hz", 100.0,
          "control rate (Hz) in realtime mode; the control period h of the discrete law in "
          "both modes (in lockstep it must equal the plant's rate_hz)", low=0.0,
          low_open=True, read_only=True),
    _spec("gains.k_p", 10.0, "proportional gain k_p of (22) and (31)", low=0.0, low_open=True),
    _spec("gains.k_i", 25.0, "gain k_I of the saturated integral term of (22)", low=0.0),
    _spec("gains.kappa", 0.1, "leakage kappa of z_dot = s - kappa z (1/s)", low=0.0,
          low_open=True),
    _spec("gains.rho", 1.0, "exponent rho of [s]^rho", low=0.0, high=1.0, low_open=True),
    _spec("gains.lam", [1.0, 2.0, 2.0], "diagonal of Lambda in s = e_dot + Lambda e (1/s)",
          length=3, low=0.0, low_open=True),
    _spec("gains.beta", [0.01, 0.01, 0.01], "leakage beta_i of the adaptive gains (23)",
          length=3, low=0.0),
    _spec("gains.k_hat0", [0.1, 0.1, 0.1], "initial adaptive gains K_i(0)", length=3,
          low=0.0, low_open=True, read_only=True),
    _spec("gains.proportional", "power",
          "power: k_p [s]^rho of (22); saturated: k_p sigma[s] of (30)",
          choices=("power", "saturated"), read_only=True),
    _spec("gains.sigma", "saturation", "bounded function of the integral term",
          choices=("saturation", "tanh"), read_only=True),
    _spec("gains.theta", "error",
          "theta of (23): error = ||[e_T, e_T_dot]||, state = ||[eta, eta_dot]||",
          choices=("error", "state"), read_only=True),
    _spec("gains.sign_epsilon", 0.001, "smoothing of sign(s) = s / (||s|| + eps), explicit form",
          low=0.0, low_open=True),
    _spec("gains.dead_zone", 0.0, "adaptation stops while ||s|| <= dead_zone (15)", low=0.0),
    _spec("gains.discretization", "implicit",
          "implicit (backward-Euler switching term) or explicit (literal (22)-(23))",
          choices=("implicit", "explicit"), read_only=True),
    _spec("gains.nominal_inertia", [1.0, 1.0, 0.1],
          "lower estimate m_i of the Earth-frame inertia per axis (kg, kg, kg m^2), implicit "
          "form only; stable for true inertia J_i > m_i / 2", length=3, low=0.0,
          low_open=True),
    _spec("gains.k_hat_max", INF, "upper bound of each K_i (.inf for none)", low=0.0,
          low_open=True, allow_inf=True),
    _spec("gains.z_max", INF, "bound of each element of z (.inf for none)", low=0.0,
          low_open=True, allow_inf=True),
    _spec("tau_max", [INF, INF, INF],
          "body-frame actuator limits [X (N), Y (N), N (N m)]; .inf on every axis for none",
          length=3, low=0.0, low_open=True, allow_inf=True),
    *_MODEL,
    _spec("frame_id", "odom",
          "Earth-fixed frame expected in the odometry's and the reference's header",
          read_only=True),
    _spec("body_frame_id", "base_link",
          "body frame expected as the odometry's child_frame_id; frame of cmd_wrench",
          read_only=True),
    _spec("state_timeout", 0.5,
          "a zero wrench is sent while the odometry or the reference is older than this "
          "(s): in realtime the age is the clock minus the latest stamp, in lockstep the "
          "odometry's stamp minus the latest reference's (.inf to disable)",
          low=0.0, low_open=True, allow_inf=True),
    _spec("input_limits.position", 1.0e6,
          "odometry and reference positions beyond this magnitude (m) are dropped",
          low=0.0, low_open=True),
    _spec("input_limits.velocity", 100.0,
          "odometry and reference velocities beyond this magnitude (m/s, rad/s) are dropped",
          low=0.0, low_open=True),
    _spec("input_limits.acceleration", 1000.0,
          "reference accelerations beyond this magnitude (m/s^2, rad/s^2) are dropped",
          low=0.0, low_open=True),
    _spec("input_limits.quaternion_tolerance", 0.01,
          "orientations whose quaternion norm differs from 1 by more than this are dropped",
          low=0.0, low_open=True, high=1.0),
)

PARAMETERS = {PLANT_NODE: PLANT_PARAMETERS, GENERATOR_NODE: GENERATOR_PARAMETERS,
              CONTROLLER_NODE: CONTROLLER_PARAMETERS}


def checked_values(specs, values):
    """Defaults overlaid with ``values``, each checked against its spec.

    Raises
    ------
    ParameterError
        Naming the first unknown or invalid parameter.
    """
    by_name = {spec.name: spec for spec in specs}
    unknown = sorted(set(values) - set(by_name))
    if unknown:
        raise ParameterError(f"unknown parameter(s): {', '.join(unknown)}")
    merged = {}
    for spec in specs:
        merged[spec.name] = spec.check(values.get(spec.name, spec.default))
    return merged


@contextmanager
def _named(prefix):
    """Re-raise a core ParameterError with the ROS parameter prefix in front."""
    try:
        yield
    except ParameterError as exc:
        raise ParameterError(f"{prefix}{exc}") from exc


def _model(values):
    with _named("model."):
        return VesselModel(np.reshape(values["model.M"], (3, 3)),
                           np.reshape(values["model.D"], (3, 3)))


def _rows(values, name):
    return np.reshape(values[name], (-1, 3))


def disturbance_from_parameters(values):
    """The disturbance named by ``disturbance.models``, from checked plant values."""
    models = values["disturbance.models"]
    if len(set(models)) != len(models):
        raise ParameterError(f"disturbance.models must not repeat a model, got {models}")
    if "none" in models and len(models) > 1:
        raise ParameterError(f"disturbance.models: 'none' cannot be combined, got {models}")
    parts = []
    for kind in models:
        prefix = f"disturbance.{kind}."
        with _named(prefix):
            if kind == "none":
                continue
            if kind == "paper":
                parts.append(PaperDisturbance(values["disturbance.paper.scale"]))
            elif kind == "constant":
                parts.append(ConstantDisturbance(values["disturbance.constant.value"],
                                                 values["disturbance.constant.frame"]))
            elif kind == "sinusoids":
                parts.append(SinusoidalDisturbance(
                    _rows(values, "disturbance.sinusoids.amplitudes"),
                    _rows(values, "disturbance.sinusoids.frequencies"),
                    _rows(values, "disturbance.sinusoids.phases"),
                    values["disturbance.sinusoids.frame"]))
            elif kind == "gauss_markov":
                parts.append(GaussMarkovDisturbance(
                    values["disturbance.gauss_markov.sigma"],
                    values["disturbance.gauss_markov.time_constant"],
                    dt=values["disturbance.gauss_markov.dt"],
                    seed=values["disturbance.gauss_markov.seed"],
                    frame=values["disturbance.gauss_markov.frame"],
                    mean=values["disturbance.gauss_markov.mean"]))
            else:
                raise ParameterError(
                    f"disturbance.models entries must be among {DISTURBANCE_MODELS}, "
                    f"got {kind!r}")
    if not parts:
        return NoDisturbance()
    return parts[0] if len(parts) == 1 else CompositeDisturbance(parts)


@dataclass(frozen=True)
class PlantSettings:
    """Everything the plant simulator needs, validated."""

    mode: str
    rate_hz: float
    integrator: str
    substeps: int
    model: VesselModel
    disturbance: object
    eta0: np.ndarray
    nu0: np.ndarray
    frame_id: str
    child_frame_id: str
    lockstep_timeout: float

    @property
    def dt(self):
        """Step period h = 1 / rate_hz (s), as the offline simulation computes it."""
        return 1.0 / self.rate_hz

    @property
    def period_ns(self):
        """Step period in nanoseconds (float; exact when 1e9 / rate_hz is an integer)."""
        return 1e9 / self.rate_hz


def plant_settings(values):
    """:class:`PlantSettings` from a mapping of plant parameter values."""
    v = checked_values(PLANT_PARAMETERS, values)
    _frame_names(v, "frame_id", "child_frame_id")
    return PlantSettings(
        mode=v["mode"], rate_hz=v["rate_hz"], integrator=v["integrator"],
        substeps=v["substeps"], model=_model(v), disturbance=disturbance_from_parameters(v),
        eta0=np.array(v["initial.eta"]), nu0=np.array(v["initial.nu"]),
        frame_id=v["frame_id"], child_frame_id=v["child_frame_id"],
        lockstep_timeout=v["lockstep.timeout"])


def _frame_names(values, earth, body):
    for name in (earth, body):
        if not values[name].strip():
            raise ParameterError(f"{name} must not be empty")
    if values[earth] == values[body]:
        raise ParameterError(f"{earth} and {body} must differ, both are {values[earth]!r}")


@dataclass(frozen=True)
class GeneratorSettings:
    """Everything the trajectory generator needs, validated."""

    trajectory: object
    start_mode: str
    start_time: float
    publish_rate_hz: float
    sample_rate_hz: float
    horizon: float
    frame_id: str
    child_frame_id: str
    path_duration: float
    path_sample_rate_hz: float


def trajectory_from_parameters(values):
    """The trajectory named by ``trajectory.type``, from checked generator values."""
    kind = values["trajectory.type"]
    prefix = f"trajectory.{kind}."
    with _named(prefix):
        if kind == "ellipse":
            return EllipseTrajectory(
                values[prefix + "semi_axis_x"], values[prefix + "semi_axis_y"],
                values[prefix + "angular_rate"], values[prefix + "yaw_rate"],
                values[prefix + "initial_yaw"], values[prefix + "center"])
        if kind == "rest_to_rest":
            return RestToRestTrajectory(
                eta_final=values[prefix + "eta_final"], t_final=values[prefix + "t_final"],
                eta_start=values[prefix + "eta_start"], t_start=values[prefix + "t_start"])
        if kind == "station_keeping":
            return StationKeepingTrajectory(values[prefix + "eta_hold"])
    raise ParameterError(f"trajectory.type must be one of {TRAJECTORY_TYPES}, got {kind!r}")


def default_path_duration(trajectory):
    """The span of the 'whole reference' drawn as a path (s)."""
    if isinstance(trajectory, EllipseTrajectory):
        rate = abs(trajectory.angular_rate)
        return 2.0 * math.pi / rate if rate > 0.0 else 0.0
    if isinstance(trajectory, RestToRestTrajectory):
        return max(trajectory.t_final, 0.0)
    return 0.0


def generator_settings(values):
    """:class:`GeneratorSettings` from a mapping of generator parameter values."""
    v = checked_values(GENERATOR_PARAMETERS, values)
    _frame_names(v, "frame_id", "child_frame_id")
    trajectory = trajectory_from_parameters(v)
    if not v["horizon"] > 1.0 / v["publish_rate_hz"]:
        raise ParameterError(
            f"horizon must exceed the publish period 1/publish_rate_hz = "
            f"{1.0 / v['publish_rate_hz']:g} s, got {v['horizon']:g} s")
    path_duration = v["path.duration"] or default_path_duration(trajectory)
    return GeneratorSettings(
        trajectory=trajectory, start_mode=v["start_mode"], start_time=v["start_time"],
        publish_rate_hz=v["publish_rate_hz"], sample_rate_hz=v["sample_rate_hz"],
        horizon=v["horizon"], frame_id=v["frame_id"], child_frame_id=v["child_frame_id"],
        path_duration=path_duration, path_sample_rate_hz=v["path.sample_rate_hz"])


@dataclass(frozen=True)
class InputLimits:
    """Bounds beyond which an input value is taken for a fault, not a measurement.

    ``position`` (m), ``velocity`` (m/s and rad/s), ``acceleration`` (m/s^2, rad/s^2)
    bound the magnitude of each element; ``quaternion_tolerance`` bounds
    ``| ||q|| - 1 |`` of an orientation.
    """

    position: float = 1.0e6
    velocity: float = 100.0
    acceleration: float = 1000.0
    quaternion_tolerance: float = 0.01


_GAIN_FIELDS = ("k_p", "k_i", "kappa", "rho", "lam", "beta", "k_hat0", "proportional",
                "sigma", "theta", "sign_epsilon", "dead_zone", "discretization",
                "nominal_inertia", "k_hat_max", "z_max")


@dataclass(frozen=True)
class ControllerSettings:
    """Everything the controller node needs, validated."""

    mode: str
    law: str
    rate_hz: float
    gains: AdaptiveGains
    model: VesselModel
    tau_max: tuple
    frame_id: str
    body_frame_id: str
    state_timeout: float
    input_limits: "InputLimits"

    @property
    def dt(self):
        """Control period h = 1 / rate_hz (s)."""
        return 1.0 / self.rate_hz

    def make_law(self):
        """A fresh core controller (O or L) for these settings."""
        if self.law == "adaptive":
            return AdaptiveController(self.gains, self.dt)
        return LinearizingController(self.model, self.gains.k_p, self.gains.lam, self.dt,
                                     self.tau_max)


def controller_settings(values):
    """:class:`ControllerSettings` from a mapping of controller parameter values."""
    v = checked_values(CONTROLLER_PARAMETERS, values)
    _frame_names(v, "frame_id", "body_frame_id")
    tau_max = v["tau_max"]
    if all(math.isinf(x) for x in tau_max):
        tau_max = None
    elif any(math.isinf(x) for x in tau_max):
        raise ParameterError(
            f"tau_max must be finite on every axis or .inf on every axis, got {tau_max}")
    else:
        tau_max = tuple(tau_max)
    with _named("gains."):
        gains = AdaptiveGains(**{name: v[f"gains.{name}"] for name in _GAIN_FIELDS},
                              tau_max=tau_max)
    return ControllerSettings(
        mode=v["mode"], law=v["law"], rate_hz=v["rate_hz"], gains=gains, model=_model(v),
        tau_max=tau_max, frame_id=v["frame_id"], body_frame_id=v["body_frame_id"],
        state_timeout=v["state_timeout"],
        input_limits=InputLimits(v["input_limits.position"], v["input_limits.velocity"],
                                 v["input_limits.acceleration"],
                                 v["input_limits.quaternion_tolerance"]))


# --- parameters files ------------------------------------------------------------------

def _flatten(mapping, prefix=""):
    out = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def load_parameters_file(path):
    """Read a ROS 2 parameters YAML file: ``{node key: {dotted name: value}}``.

    Node keys are as written (``/**``, ``plant_simulator``, ``/ns/plant_simulator``);
    nested mappings below ``ros__parameters`` flatten to dotted names, as ROS does.

    Raises
    ------
    ParameterError
        If the file is not a mapping of node keys to ``ros__parameters`` mappings.
    """
    import yaml

    with open(path, encoding="utf-8") as stream:
        document = yaml.safe_load(stream)
    if not isinstance(document, dict):
        raise ParameterError(f"{path}: a parameters file must be a mapping of node names")
    out = {}
    for node, body in document.items():
        if not isinstance(body, dict) or set(body) != {"ros__parameters"} or not isinstance(
                body["ros__parameters"], dict):
            raise ParameterError(
                f"{path}: entry {node!r} must hold exactly one 'ros__parameters' mapping")
        out[str(node)] = _flatten(body["ros__parameters"])
    return out


def node_parameters(document, node_name, namespace="/"):
    """The values a node named ``node_name`` gets from a loaded parameters file.

    ``/**`` applies first, then ``node_name`` and ``/namespace/node_name``; parameters that
    rclpy declares itself (``use_sim_time``, ...) are left out.
    """
    full = "/" + "/".join(part for part in (namespace.strip("/"), node_name) if part)
    values = {}
    for key in ("/**", node_name, full):
        values.update(document.get(key, {}))
    for builtin in ("use_sim_time", "start_type_description_service"):
        values.pop(builtin, None)
    return values


def package_root():
    """The directory that holds the package's source checkout (setup.py, config/)."""
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def config_search_path():
    """Directories searched for the package's own ``config`` files, in order."""
    dirs = [os.path.join(package_root(), "config")]
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(os.path.join(get_package_share_directory("vessel_control"), "config"))
    except Exception:  # noqa: BLE001 - no ament index, or the package is not in it
        pass
    dirs.append(os.path.join(sys.prefix, "share", "vessel_control", "config"))
    return dirs


def resolve_config(path):
    """Find a configuration file: ``path`` as given, else in the package's config dirs.

    ``config/ellipse.yaml``, ``ellipse.yaml`` and ``ellipse`` all name the packaged
    ``ellipse.yaml``, whether from a source checkout, a pip install or a colcon install.

    Raises
    ------
    FileNotFoundError
        Listing the places searched.
    """
    if os.path.isfile(path):
        return os.path.abspath(path)
    name = os.path.basename(path)
    names = [name] if name.endswith((".yaml", ".yml")) else [name + ".yaml", name]
    searched = [os.path.abspath(path)]
    for directory in config_search_path():
        for candidate in names:
            full = os.path.join(directory, candidate)
            searched.append(full)
            if os.path.isfile(full):
                return full
    raise FileNotFoundError(f"no configuration file {path!r}; looked in: {', '.join(searched)}")


def simulation_arguments(document):
    """Keyword arguments of :func:`vessel_control.core.simulation.simulate_sampled` for the
    set-up of a loaded parameters file (all three nodes' sections).

    The offline counterpart of running the three nodes on the same file: the same
    model, disturbance, initial state, trajectory, law and rate.
    """
    plant = plant_settings(node_parameters(document, PLANT_NODE))
    generator = generator_settings(node_parameters(document, GENERATOR_NODE))
    controller = controller_settings(node_parameters(document, CONTROLLER_NODE))
    return dict(controller=controller.make_law(), trajectory=generator.trajectory,
                model=plant.model, disturbance=plant.disturbance, eta0=plant.eta0,
                nu0=plant.nu0, rate_hz=plant.rate_hz, integrator=plant.integrator,
                substeps=plant.substeps)
