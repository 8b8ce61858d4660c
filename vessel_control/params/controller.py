"""The controller's parameters, its validated settings and the law they build."""

from dataclasses import dataclass
import math

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.laws.adaptive import AdaptiveController
from vessel_control.core.laws.base import LAWS
from vessel_control.core.laws.gains import (AdaptiveGains, AXIS_GAINS, GAIN_CHOICES,
                                            GAIN_RANGES)
from vessel_control.core.laws.linearizing import LinearizingController
from vessel_control.core.laws.scaling import BisScaling, ScaledController, SCALINGS
from vessel_control.core.safety.bumpless import INITIAL_COMMANDS, StartRule
from vessel_control.core.safety.rules import RestartRule
from vessel_control.core.validate import POSITIVE, POSITIVE_OR_INF, Range
from vessel_control.core.vessel.model import VesselModel
from vessel_control.params.schema import (checked_values, frame_names, MODE_SPEC,
                                          model_from_values, MODEL_SPECS,
                                          MULTIPLE_PUBLISHERS_SPEC, named, spec)

__all__ = ["ACTIVATE_FROM", "CONTROLLER_NODE", "CONTROLLER_PARAMETERS", "ControllerSettings",
           "InputLimits", "START_STATES", "TRIGGERS", "controller_settings"]

CONTROLLER_NODE = "adaptive_controller"
#: What makes the realtime controller step: each odometry, or its own timer.
TRIGGERS = ("odometry", "timer")
#: The lifecycle state the controller takes by itself at start-up: none of its own
#: (unconfigured, waiting for a ``configure``), configured, or configured and activated.
START_STATES = ("unconfigured", "inactive", "active")
#: Where an ``activate`` starts the law: z = 0 and K_hat(0), or z and K_hat as held.
ACTIVATE_FROM = ("initial", "held")


def _gain(name, default, description, **kwargs):
    """Declare a ``gains.*`` parameter whose range or choices are controller O's own."""
    if name in GAIN_CHOICES:
        kwargs["choices"] = GAIN_CHOICES[name]
    return spec(f"gains.{name}", default, description, GAIN_RANGES.get(name), **kwargs)


#: The per-axis (or, for k_hat_max, per-K_i) form of a scalar gain: ``gains.<name>_axes``.
_VECTOR_FORMS = {name: f"{name}_axes" for name in AXIS_GAINS}
_VECTOR_FORMS["k_hat_max"] = "k_hat_max_i"


def _per_axis(name, what, **kwargs):
    """
    Declare the three-value form of the double ``gains.<name>``, ``[0, 0, 0]`` when unused.

    ``gains.<name>`` keeps its type, a double: a ROS parameter has one type, and every
    parameters file writes ``k_p: 10.0``, which a double array would refuse. The array's
    elements are checked against ``gains.<name>``'s range when it is set.
    """
    bounds = Range(0.0, allow_inf=GAIN_RANGES[name].allow_inf)
    return spec(f"gains.{_VECTOR_FORMS[name]}", [0.0, 0.0, 0.0],
                f"{what}; [0.0, 0.0, 0.0] (the default): gains.{name} on all three, else "
                f"these replace it (each in {GAIN_RANGES[name].text()}). A separate array "
                f"because gains.{name} stays a double, as parameters files write it",
                bounds, length=3, **kwargs)


_START_STATE = spec(
    "start_state", "unconfigured",
    "lifecycle state the node takes by itself at start-up: unconfigured (waits for "
    "'ros2 lifecycle set <node> configure', then activate), inactive (configured, waits "
    "for activate) or active (configured and activated: commanding at once)",
    choices=START_STATES, read_only=True)

CONTROLLER_PARAMETERS = (
    MODE_SPEC,
    _START_STATE,
    spec("activate_from", "initial",
         "where each activate starts the law: initial (z = 0, K_hat = gains.k_hat0) or held "
         "(z and K_hat as the last deactivate held them; initial at the first activate)",
         choices=ACTIVATE_FROM),
    spec("law", "adaptive",
         "adaptive: controller O (22)-(23); linearizing: the model-based law L (31), which "
         "uses model.M and model.D", choices=LAWS, read_only=True),
    spec("trigger", "odometry",
         "realtime: odometry steps the law on each odometry as it arrives and stamps the "
         "command with the odometry's stamp (the timer at rate_hz then only watches its age); "
         "timer steps it at rate_hz with the latest odometry (lockstep always steps per "
         "odometry)", choices=TRIGGERS, read_only=True),
    spec("anti_windup.achieved_wrench", False,
         "subscribe achieved_wrench (geometry_msgs/WrenchStamped, body frame, stamped like "
         "the command it answers: a thrust allocator's) and freeze z and K_hat at the next "
         "step when a command was not delivered (controller O's conditional integration; "
         "docs/thrusters.md)", read_only=True),
    spec("rate_hz", 100.0,
         "control rate (Hz) in realtime mode; the control period h of the discrete law in "
         "both modes (in lockstep it must equal the plant's rate_hz)", POSITIVE,
         read_only=True),
    _gain("k_p", 10.0, "proportional gain k_p of (22) and (31), on every axis"),
    _per_axis("k_p", "k_p per Earth-frame axis [x, y, psi], for (22) and (31)"),
    _gain("k_i", 25.0, "gain k_I of the saturated integral term of (22), on every axis"),
    _per_axis("k_i", "k_I per Earth-frame axis [x, y, psi]"),
    _gain("kappa", 0.1, "leakage kappa of z_dot = s - kappa z (1/s), on every axis"),
    _per_axis("kappa", "kappa per Earth-frame axis [x, y, psi] (1/s)"),
    _gain("integral_knee", 1.0,
          "z_k of the integral term k_I sigma[z / z_k], on every axis: 1 is the paper's "
          "k_I sigma[z]; k_I is what the term can carry, k_I / z_k its gain per unit of z"),
    _per_axis("integral_knee", "z_k per Earth-frame axis [x, y, psi]"),
    _gain("rho", 1.0, "exponent rho of [s]^rho"),
    _gain("lam", [1.0, 2.0, 2.0], "diagonal of Lambda in s = e_dot + Lambda e (1/s)", length=3),
    _gain("beta", [0.01, 0.01, 0.01], "leakage beta_i of the adaptive gains (23)", length=3),
    _gain("k_hat0", [0.1, 0.1, 0.1], "initial adaptive gains K_i(0)", length=3,
          read_only=True),
    _gain("proportional", "power", "power: k_p [s]^rho of (22); saturated: k_p sigma[s] of (30)",
          read_only=True),
    _gain("sigma", "saturation", "bounded function of the integral term", read_only=True),
    _gain("theta", "error",
          "theta of (23): error = ||[e_T, e_T_dot]||, state = ||[eta, eta_dot]||",
          read_only=True),
    _gain("sign_epsilon", 0.001, "smoothing of sign(s) = s / (||s|| + eps), explicit form"),
    _gain("dead_zone", 0.0, "adaptation stops while ||s|| <= dead_zone (15)"),
    _gain("discretization", "implicit",
          "implicit (backward-Euler switching term) or explicit (literal (22)-(23))",
          read_only=True),
    _gain("nominal_inertia", [1.0, 1.0, 0.1],
          "lower estimate m_i of the Earth-frame inertia per axis (kg, kg, kg m^2), implicit "
          "form only; stable for true inertia J_i > m_i / 2. m_i / (control period) caps "
          "the law's gain on axis i: a bandwidth cap (docs/tuning.md)", length=3),
    spec("gains.model_inertia", [0.0, 0.0, 0.0],
         "inertia J_i per Earth-frame axis (kg, kg, kg m^2) with which gains.loop_delay's "
         "prediction moves the surface over the commands in flight; [0.0, 0.0, 0.0] (the "
         "default): gains.nominal_inertia", Range(0.0), length=3),
    _gain("k_hat_max", math.inf, "upper bound of each K_i (.inf for none)"),
    _per_axis("k_hat_max", "upper bounds of K_0, K_1, K_2 (the K_i multiply theta^i and "
              "have no axis; .inf for none)"),
    _gain("z_max", math.inf, "bound of each element of z (.inf for none)"),
    _per_axis("z_max", "bound of z per Earth-frame axis [x, y, psi] (.inf for none)"),
    _gain("loop_delay", 0.0,
          "known loop delay (s) from the odometry's stamp to the instant the command acts, "
          "beyond the sample hold; the law predicts its surface over the commands in "
          "flight (0: none). Measure it: a wrong estimate by a period or more destabilises"),
    _gain("actuator_lag", 0.0,
          "the actuators' first-order time constant T_a (s): with T_a > 0 the command goes "
          "through the lead (1 + T_a p) / (1 + T_r p) before it is clipped and sent, so the "
          "actuators answer as a lag of gains.compensated_lag (0: none; docs/tuning.md)"),
    _gain("compensated_lag", 0.0,
          "T_r (s), the lag the actuators show through gains.actuator_lag's lead: in (0, "
          "gains.actuator_lag] when that is > 0"),
    _gain("braking", [math.inf] * 3,
          "deceleration a_i per Earth-frame axis [x, y, psi] (law units) the surface may ask "
          "for: beyond |e_i| = a_i / (2 lam_i^2) its position term follows the braking curve "
          "sqrt(2 a_i |e_i|) instead of lam_i e_i, so a vessel far off comes in at a speed "
          "its thrusters can stop (.inf, the default: the paper's s = e_dot + Lambda e; "
          "docs/tuning.md)", length=3),
    _gain("predict_sample", False,
          "true: the implicit step solves for the surface one control period on, its "
          "position term moved by the measured error rate (lam h e_dot): at 5-10 Hz the "
          "drift of Lambda e over a period is no longer small (false: the paper's form; "
          "docs/tuning.md)"),
    _gain("observer_time", 0.0,
          "T_o (s) of the disturbance observer: with T_o > 0 the law subtracts from its "
          "command the disturbance seen in the measured velocity beyond the commands in "
          "force (over gains.loop_delay, through gains.actuator_lag), filtered with T_o; it "
          "uses gains.model_inertia (0: none; docs/tuning.md)"),
    spec("gains.scaling", "none",
         "none: the law runs in SI and gains.* are SI values; bis: it runs on the states "
         "normalized by the vessel's length gains.length and mass gains.mass (Fossen's bis "
         "units: length L, mass m, time sqrt(L / g)), gains.* are bis values (the paper's "
         "carry to any vessel of its class) but for the times gains.loop_delay, actuator_lag, "
         "compensated_lag and observer_time (s); tau_max, model.M "
         "and model.D stay SI and are converted", choices=SCALINGS, read_only=True),
    spec("gains.length", 76.2,
         "the vessel's length L (m), the bis unit of length (gains.scaling bis; default the "
         "paper's supply vessel)", POSITIVE, read_only=True),
    spec("gains.mass", 6.0e6,
         "the vessel's mass m (kg), the bis unit of mass (gains.scaling bis; default the "
         "paper's supply vessel)", POSITIVE, read_only=True),
    spec("tau_max", [math.inf] * 3,
         "body-frame actuator limits [X (N), Y (N), N (N m)]; .inf on every axis for none. "
         "Given, the command is clipped there (z and K_hat then only leak), and "
         "gains.k_hat_max and gains.z_max left at .inf default to the smallest capacity "
         "(law units, not below K_hat(0)) and gains.integral_knee",
         POSITIVE_OR_INF, length=3),
    *MODEL_SPECS,
    spec("frame_id", "odom",
         "Earth-fixed frame expected in the odometry's and the reference's header",
         read_only=True),
    spec("body_frame_id", "base_link",
         "body frame expected as the odometry's child_frame_id; frame of cmd_wrench",
         read_only=True),
    spec("state_timeout", 0.5,
         "a zero wrench is sent while the odometry or the reference is older than this "
         "(s): in realtime the age is the clock minus the latest stamp, in lockstep the "
         "odometry's stamp minus the latest reference's (.inf to disable)", POSITIVE_OR_INF),
    spec("restart.backward_time", 0.1,
         "an odometry stamped more than this (s) before the newest means the vessel or its "
         "simulator restarted (time going backwards): the law is reset, the references "
         "forgotten (.inf: never)", POSITIVE_OR_INF),
    spec("restart.position_jump", 1.0,
         "an odometry farther than this (m) from where the previous one's velocity led means "
         "the vessel or its simulator restarted (the state jumping): the law is reset "
         "(.inf: never)", POSITIVE_OR_INF),
    spec("restart.initial_command", "last_command",
         "the first command of a start (or an activate from initial) that joins a running "
         "vessel, one that a command was heard on cmd_wrench for within "
         "restart.command_age or, in realtime, that moves faster than restart.moving_speed: "
         "last_command continues from what the vessel is getting (that command, else zero "
         "thrust), bumpless: z solved from (22) so that the law's first command is that "
         "one, K_hat = gains.k_hat0, what z cannot carry faded out over "
         "restart.blend_time with z and K_hat only leaking meanwhile; law: the law's own "
         "first command from z = 0, K_hat(0). A fresh start on a vessel at rest, and every "
         "lockstep start with no command heard, is the law's own either way",
         choices=INITIAL_COMMANDS),
    spec("restart.blend_time", 1.0,
         "seconds over which a bumpless start fades out the difference between the command "
         "the vessel was getting and the law's (0: none, the first command only)",
         Range(0.0)),
    spec("restart.command_age", 0.5,
         "a command heard on cmd_wrench at most this long (s) before a start is what the "
         "vessel still gets; older, its command timeout has zeroed the thrust (the plant's "
         "command_timeout)", Range(0.0)),
    spec("restart.moving_speed", 0.05,
         "in realtime a start joins a running vessel when the norm of its body velocity "
         "[u (m/s), v (m/s), r (rad/s)] exceeds this (.inf: only a command heard counts)",
         POSITIVE_OR_INF),
    MULTIPLE_PUBLISHERS_SPEC,
    spec("input_limits.position", 1.0e6,
         "odometry and reference positions beyond this magnitude (m) are dropped", POSITIVE),
    spec("input_limits.velocity", 100.0,
         "odometry and reference velocities beyond this magnitude (m/s, rad/s) are dropped",
         POSITIVE),
    spec("input_limits.acceleration", 1000.0,
         "reference accelerations beyond this magnitude (m/s^2, rad/s^2) are dropped",
         POSITIVE),
    spec("input_limits.quaternion_tolerance", 0.01,
         "orientations whose quaternion norm differs from 1 by more than this are dropped",
         Range(0.0, 1.0, low_open=True)),
)


@dataclass(frozen=True)
class InputLimits:
    """
    Bounds beyond which an input value is taken for a fault, not a measurement.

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
                "nominal_inertia", "k_hat_max", "z_max", "loop_delay", "integral_knee",
                "actuator_lag", "compensated_lag", "braking", "predict_sample",
                "observer_time")
#: Three-value gains whose default [0, 0, 0] means "not given" (None in AdaptiveGains).
_UNSET_BY_ZEROS = ("model_inertia",)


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
    trigger: str = "odometry"
    #: Whether the node takes ``achieved_wrench`` into the law (``anti_windup.*``).
    achieved_wrench: bool = False
    #: The vessel's bis units when the law runs scaled (``gains.scaling: bis``), else None;
    #: ``gains`` are then bis values, but for ``tau_max`` (N, N m) and the times (s).
    scaling: BisScaling = None
    restart_rule: RestartRule = RestartRule()
    activate_from: str = "initial"
    start_rule: StartRule = StartRule()

    @property
    def dt(self):
        """Control period h = 1 / rate_hz (s)."""
        return 1.0 / self.rate_hz

    def make_law(self):
        """Make a fresh core controller (O or L) for these settings, scaled if they say so."""
        if self.scaling is None:
            return self._make_law(self.gains, self.model, self.tau_max, self.dt)
        # The law in bis units: the actuator limits, the delay and the model converted.
        u = self.scaling
        tau_max = None if self.tau_max is None else u.force_to_bis(self.tau_max)
        g = self.gains
        gains = g.with_(tau_max=tau_max, loop_delay=g.loop_delay / u.time,
                        actuator_lag=g.actuator_lag / u.time,
                        compensated_lag=g.compensated_lag / u.time,
                        observer_time=g.observer_time / u.time)
        law = self._make_law(gains, u.model_to_bis(self.model), tau_max, self.dt / u.time)
        return ScaledController(law, u, self.dt)

    def _make_law(self, gains, model, tau_max, dt):
        if self.law == "adaptive":
            return AdaptiveController(gains, dt)
        return LinearizingController(model, gains.k_p, gains.lam, dt, tau_max)


def controller_settings(values):
    """:class:`ControllerSettings` from a mapping of controller parameter values."""
    v = checked_values(CONTROLLER_PARAMETERS, values)
    frame_names(v, "frame_id", "body_frame_id")
    tau_max = v["tau_max"]
    if all(math.isinf(x) for x in tau_max):
        tau_max = None
    elif any(math.isinf(x) for x in tau_max):
        raise ParameterError(
            f"tau_max must be finite on every axis or .inf on every axis, got {tau_max}")
    else:
        tau_max = tuple(tau_max)
    with named("gains."):
        given = {name: v[f"gains.{name}"] for name in _GAIN_FIELDS}
        given.update(_vector_gains(v))      # the three-value forms that are set
        for name in _UNSET_BY_ZEROS:
            items = v[f"gains.{name}"]
            if any(items):
                given[name] = tuple(GAIN_RANGES[name].check(f"{name}[{i}]", x)
                                    for i, x in enumerate(items))
        scaling = (None if v["gains.scaling"] == "none" else
                   BisScaling(v["gains.length"], v["gains.mass"]))
        if tau_max is not None:
            given.update(_bounds_from_capacity(given, tau_max, scaling))
        gains = AdaptiveGains(**given, tau_max=tau_max)
    return ControllerSettings(
        mode=v["mode"], law=v["law"], rate_hz=v["rate_hz"], gains=gains,
        model=model_from_values(v), scaling=scaling,
        tau_max=tau_max, frame_id=v["frame_id"], body_frame_id=v["body_frame_id"],
        state_timeout=v["state_timeout"], trigger=v["trigger"],
        achieved_wrench=v["anti_windup.achieved_wrench"],
        restart_rule=RestartRule(v["restart.backward_time"], v["restart.position_jump"]),
        activate_from=v["activate_from"],
        start_rule=StartRule(v["restart.initial_command"], v["restart.blend_time"],
                             v["restart.command_age"], v["restart.moving_speed"]),
        input_limits=InputLimits(v["input_limits.position"], v["input_limits.velocity"],
                                 v["input_limits.acceleration"],
                                 v["input_limits.quaternion_tolerance"]))


def _bounds_from_capacity(given, tau_max, scaling):
    """
    Return the default bounds of z and K_hat where the vessel's capacity is known.

    With ``tau_max`` set and ``k_hat_max`` / ``z_max`` left at .inf: each K_i is bounded
    by the smallest capacity (in the law's units; not below K_i(0)), so that no adaptive
    gain alone asks more than the vessel has, and z by the integral term's knee
    (``integral_knee``), past which it only winds up. Bounds that are given are kept.
    """
    capacity = tau_max if scaling is None else scaling.force_to_bis(tau_max)
    out = {}
    if all(math.isinf(x) for x in np.atleast_1d(given["k_hat_max"])):
        out["k_hat_max"] = max(min(capacity), max(given["k_hat0"]))
    if all(math.isinf(x) for x in np.atleast_1d(given["z_max"])):
        out["z_max"] = given["integral_knee"]
    return out


def _vector_gains(values):
    """Return the gains whose three-value form is set (not all zero), as ``{name: tuple}``."""
    out = {}
    for name, form in _VECTOR_FORMS.items():
        items = values[f"gains.{form}"]
        if any(items):
            bounds = GAIN_RANGES[name]
            out[name] = tuple(bounds.check(f"{form}[{i}]", x) for i, x in enumerate(items))
    return out
