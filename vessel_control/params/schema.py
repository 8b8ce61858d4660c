"""
What a parameter is: :class:`ParameterSpec` and the checks of a set of values.

ROS parameters are flat: ``gains.k_p``, ``disturbance.paper.scale`` and so on (the nested
mappings of a parameters YAML file flatten to dotted names). Each node's module in this
folder lists its parameters as specs (name, default, description, range, read-only flag)
and turns a mapping ``{name: value}`` into validated core objects; the nodes declare
their parameters from the same specs and call the same builder at start-up and on every
runtime change, so a value is accepted or refused in one place, with or without ROS.
Every :class:`~vessel_control.core.errors.ParameterError` raised here starts with the
full parameter name. No rclpy.
"""

from contextlib import contextmanager
from dataclasses import dataclass
import difflib
from typing import Any

import numpy as np

from vessel_control.core.errors import ParameterError
from vessel_control.core.safety.single_publisher import MULTIPLE_PUBLISHER_ACTIONS
from vessel_control.core.validate import Range
from vessel_control.core.vessel.model import PAPER_D, PAPER_M, VesselModel

__all__ = ["MODES", "MODE_SPEC", "MODEL_SPECS", "MULTIPLE_PUBLISHERS_SPEC", "ParameterSpec",
           "checked_values", "frame_names", "model_from_values", "named", "spec", "suggest"]

#: realtime: wall-clock timers; lockstep: one step per exchanged message on the plant's clock.
MODES = ("realtime", "lockstep")


@dataclass(frozen=True)
class ParameterSpec:
    """
    One ROS parameter: its name, default (which fixes its type) and constraints.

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

    @property
    def bounds(self):
        """Return the admissible interval of the value (of each element, for arrays)."""
        return Range(self.low, self.high, self.low_open, self.high_open, self.allow_inf)

    def range_text(self):
        """Return the bounds as an interval, e.g. ``(0, inf)``, or '' when unbounded."""
        if self.low is None and self.high is None:
            return ""
        return self.bounds.text()

    def constraints(self):
        """Return a human-readable summary of the constraints, for the descriptor."""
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
            return self.bounds.check(self.name, _number(self.name, value))
        if kind == "integer":
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ParameterError(f"{self.name} must be an integer, got {value!r}")
            self.bounds.check(self.name, int(value))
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
            return self._check_strings(value)
        return self._check_doubles(value)

    def _check_strings(self, value):
        items = list(value) if isinstance(value, (list, tuple)) else None
        if not items or not all(isinstance(v, str) for v in items):
            raise ParameterError(f"{self.name} must be a non-empty list of strings, got {value!r}")
        for item in items:
            if self.choices and item not in self.choices:
                raise ParameterError(
                    f"{self.name} entries must be among {', '.join(self.choices)}, got {item!r}")
        return items

    def _check_doubles(self, value):
        try:
            items = [_number(f"{self.name}[{i}]", v) for i, v in enumerate(value)]
        except TypeError as exc:
            raise ParameterError(f"{self.name} must be a list of numbers, got {value!r}") from exc
        if self.length is not None and len(items) != self.length:
            raise ParameterError(f"{self.name} must have {self.length} elements, got {len(items)}")
        if self.multiple_of is not None and (not items or len(items) % self.multiple_of):
            raise ParameterError(
                f"{self.name} must have a non-zero multiple of {self.multiple_of} elements, "
                f"got {len(items)}")
        bounds = self.bounds
        for i, item in enumerate(items):
            bounds.check(f"{self.name}[{i}]", item)
        return items


def _number(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    return float(value)


def spec(name, default, description, bounds=None, **kwargs):
    """Make a :class:`ParameterSpec`, its range taken from a core :class:`Range` if given."""
    if bounds is not None:
        kwargs = dict(bounds.as_kwargs(), **kwargs)
    return ParameterSpec(name, default, description, **kwargs)


def _flat(matrix):
    return [float(v) for v in np.asarray(matrix, dtype=float).ravel()]


MODE_SPEC = spec("mode", "realtime",
                 "realtime: steps on a wall-clock timer; lockstep: one step per exchanged "
                 "message, driven by the plant's /clock", choices=MODES, read_only=True)
#: What the plant and the controller do while a topic they watch (cmd_wrench; odom for the
#: controller) has more than one publisher (core.publishers).
MULTIPLE_PUBLISHERS_SPEC = spec(
    "multiple_publishers", "warn",
    "while cmd_wrench (and, for the controller, odom) has more than one publisher: warn "
    "(log and /diagnostics, naming the nodes) or refuse (the same, and the plant applies "
    "zero thrust, the controller sends no command, until one remains)",
    choices=MULTIPLE_PUBLISHER_ACTIONS)
MODEL_SPECS = (
    spec("model.M", _flat(PAPER_M),
         "inertia matrix M of (1) including added mass, 9 elements row by row "
         "(kg, kg m, kg m^2), symmetric positive definite", length=9),
    spec("model.D", _flat(PAPER_D),
         "linear damping matrix D of (1), 9 elements row by row, positive definite",
         length=9),
)


def checked_values(specs, values):
    """
    Defaults overlaid with ``values``, each checked against its spec.

    Raises
    ------
    ParameterError
        Naming the first unknown parameter (with the closest known name) or the first
        invalid one.

    """
    by_name = {item.name: item for item in specs}
    unknown = sorted(set(values) - set(by_name))
    if unknown:
        raise ParameterError("unknown parameter(s): " + "; ".join(
            suggest(name, by_name) for name in unknown))
    return {item.name: item.check(values.get(item.name, item.default)) for item in specs}


def suggest(name, known):
    """``name``, with the closest of ``known`` as a suggestion when there is one."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f"{name} (did you mean {close[0]}?)" if close else name


@contextmanager
def named(prefix):
    """Re-raise a core ParameterError with the ROS parameter prefix in front."""
    try:
        yield
    except ParameterError as exc:
        raise ParameterError(f"{prefix}{exc}") from exc


def model_from_values(values):
    """Build the :class:`VesselModel` of checked ``model.M`` and ``model.D`` values."""
    with named("model."):
        return VesselModel(np.reshape(values["model.M"], (3, 3)),
                           np.reshape(values["model.D"], (3, 3)))


def frame_names(values, earth, body):
    """Check that the two frame parameters are non-empty and differ."""
    for name in (earth, body):
        if not values[name].strip():
            raise ParameterError(f"{name} must not be empty")
    if values[earth] == values[body]:
        raise ParameterError(f"{earth} and {body} must differ, both are {values[earth]!r}")
