"""
A fleet's parameters: the lockstep clock node's, and what each vessel changes in the file.

Every vessel of a fleet runs the same parameters file; :func:`vessel_overrides` gives
what differs for one vessel (frames prefixed, start pose and reference
translated, the plant on the fleet's clock), and :func:`any_namespace_document` makes the
file's ``plant_simulator:`` sections reach the nodes in a namespace too (ROS matches a
bare node name only outside any namespace).
"""

from dataclasses import dataclass

from vessel_control.core.errors import ParameterError
from vessel_control.core.fleet import prefixed_frame
from vessel_control.core.validate import POSITIVE, POSITIVE_OR_INF
from vessel_control.params.controller import CONTROLLER_NODE, CONTROLLER_PARAMETERS
from vessel_control.params.files import node_parameters
from vessel_control.params.generator import GENERATOR_NODE, GENERATOR_PARAMETERS
from vessel_control.params.plant import LOCKSTEP_ON_TIMEOUT, PLANT_NODE, PLANT_PARAMETERS
from vessel_control.params.schema import checked_values, spec

__all__ = ["CLOCK_NODE", "CLOCK_PARAMETERS", "ClockSettings", "FRAME_PARAMETERS",
           "any_namespace_document", "clock_settings", "vessel_overrides"]

CLOCK_NODE = "lockstep_clock"

CLOCK_PARAMETERS = (
    spec("vessels", ["vessel1"],
         "namespaces of the fleet's vessels; the clock waits for each one's command",
         read_only=True),
    spec("command_topic", "cmd_wrench",
         "each vessel's command topic, relative to its namespace", read_only=True),
    spec("rate_hz", 100.0, "step rate (Hz) of the clock: the plants' rate_hz", POSITIVE,
         read_only=True),
    spec("lockstep.on_timeout", "wait",
         "when some vessels' commands do not come: wait (the default: deterministic; says "
         "every few seconds for whom it waits) or hold (after lockstep.timeout, advance the "
         "clock without them, counted in lockstep_timeouts and on /diagnostics)",
         choices=LOCKSTEP_ON_TIMEOUT),
    spec("lockstep.timeout", 1.0,
         "with lockstep.on_timeout hold: wall-clock seconds to wait for every vessel's "
         "command before advancing the clock without the missing ones (.inf: never); unused "
         "with wait", POSITIVE_OR_INF),
)


@dataclass(frozen=True)
class ClockSettings:
    """Everything the lockstep clock node needs, validated."""

    vessels: tuple
    command_topic: str
    rate_hz: float
    lockstep_timeout: float
    on_timeout: str = "wait"

    @property
    def period_ns(self):
        """Step period in nanoseconds (float), as the plants compute it."""
        return 1e9 / self.rate_hz


def clock_settings(values):
    """:class:`ClockSettings` from a mapping of lockstep clock parameter values."""
    v = checked_values(CLOCK_PARAMETERS, values)
    vessels = [name.strip("/") for name in v["vessels"]]
    if not all(vessels) or len(set(vessels)) != len(vessels):
        raise ParameterError(f"vessels must be distinct, non-empty namespaces, got "
                             f"{v['vessels']}")
    topic = v["command_topic"].strip()
    if not topic or topic.startswith("/"):
        raise ParameterError(f"command_topic must be a relative topic name, got "
                             f"{v['command_topic']!r}")
    return ClockSettings(vessels=tuple(vessels), command_topic=topic, rate_hz=v["rate_hz"],
                         lockstep_timeout=v["lockstep.timeout"],
                         on_timeout=v["lockstep.on_timeout"])


#: The frame parameters of each node, prefixed in a fleet.
FRAME_PARAMETERS = {PLANT_NODE: ("frame_id", "child_frame_id"),
                    GENERATOR_NODE: ("frame_id", "child_frame_id"),
                    CONTROLLER_NODE: ("frame_id", "body_frame_id")}
_SPECS = {PLANT_NODE: PLANT_PARAMETERS, GENERATOR_NODE: GENERATOR_PARAMETERS,
          CONTROLLER_NODE: CONTROLLER_PARAMETERS}


def _value(document, node, name):
    """Return the value the file gives ``node``'s parameter ``name``, else its default."""
    values = node_parameters(document, node)
    if name in values:
        return values[name]
    return next(item.default for item in _SPECS[node] if item.name == name)


def vessel_overrides(document, prefix="", offset=(0.0, 0.0), shared_clock=False):
    """
    Return ``{node name: {parameter: value}}`` for one vessel of a fleet.

    Parameters
    ----------
    document : dict
        The parameters file, as :func:`~vessel_control.params.files.load_parameters_file`
        reads it.
    prefix : str
        The prefix of the vessel's frames (``vessel2/``: ``vessel2/odom``; ``""`` for
        none), :func:`~vessel_control.core.fleet.frame_prefix` of its namespace.
    offset : sequence of 2 float
        Translation (m) of the plant's ``initial.eta`` and of the generator's reference.
    shared_clock : bool
        Put the plant on the fleet's clock (``lockstep.clock: shared``).

    """
    out = {node: {name: prefixed_frame(prefix, _value(document, node, name))
                  for name in names}
           for node, names in FRAME_PARAMETERS.items()}
    dx, dy = (float(v) for v in offset)
    if dx or dy:
        x, y, psi = (float(v) for v in _value(document, PLANT_NODE, "initial.eta"))
        out[PLANT_NODE]["initial.eta"] = [x + dx, y + dy, psi]
        gx, gy = (float(v) for v in _value(document, GENERATOR_NODE, "offset"))
        out[GENERATOR_NODE]["offset"] = [gx + dx, gy + dy]
    if shared_clock:
        out[PLANT_NODE]["lockstep.clock"] = "shared"
    return out


def any_namespace_document(raw):
    """
    Return a raw parameters document whose bare node keys match in any namespace.

    ``plant_simulator:`` becomes ``/**/plant_simulator:``; ``/**`` and keys with a
    namespace stay. ``raw`` is the YAML as loaded (nested), not flattened.
    """
    return {(key if str(key).startswith("/") else f"/**/{key}"): body
            for key, body in raw.items()}
