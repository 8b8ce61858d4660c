"""
A node's parameters: declared from the package's spec tables and kept valid.

:func:`descriptor` turns a :class:`~vessel_control.params.schema.ParameterSpec` into the
``ParameterDescriptor`` ROS checks types and ranges with; :class:`ValidatedParameters`
declares a node's whole table and builds its settings, at start-up and on every
``set_parameters``.
"""

import math

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterException

from vessel_control.core.errors import ParameterError, VesselControlError
from vessel_control.params.check import ALLOW_UNKNOWN, parameter_problems

__all__ = ["STARTUP_ERRORS", "ValidatedParameters", "descriptor"]

_TYPES = {
    "double": ParameterType.PARAMETER_DOUBLE,
    "integer": ParameterType.PARAMETER_INTEGER,
    "bool": ParameterType.PARAMETER_BOOL,
    "string": ParameterType.PARAMETER_STRING,
    "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY,
    "string_array": ParameterType.PARAMETER_STRING_ARRAY,
}

#: What a node constructor raises for parameters it refuses.
#: (InvalidParameterTypeException and InvalidParameterValueException are ParameterExceptions.)
STARTUP_ERRORS = (VesselControlError, ParameterException)

_INT_LIMIT = 2 ** 63 - 1


def descriptor(spec):
    """
    Return the ``ParameterDescriptor`` of a parameter spec.

    The spec is a :class:`~vessel_control.params.schema.ParameterSpec`.
    """
    desc = ParameterDescriptor(description=spec.description, type=_TYPES[spec.kind],
                               read_only=spec.read_only,
                               additional_constraints=spec.constraints())
    if spec.kind == "double" and (spec.low is not None or spec.high is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if spec.low is None else float(spec.low),
            to_value=math.inf if spec.high is None else float(spec.high), step=0.0)]
    elif spec.kind == "integer" and (spec.low is not None or spec.high is not None):
        desc.integer_range = [IntegerRange(
            from_value=-_INT_LIMIT if spec.low is None else int(spec.low),
            to_value=_INT_LIMIT if spec.high is None else int(spec.high), step=1)]
    return desc


def _plain(value):
    """Parameter values as Python lists/scalars (rclpy may hand arrays as array.array)."""
    if isinstance(value, (str, bool, int, float)):
        return value
    return list(value)


class ValidatedParameters:
    """
    Declares a node's parameters from specs and keeps them valid.

    At construction every parameter is declared with its descriptor (the ROS layer
    refuses wrong types and out-of-range scalars) and the whole set is built with
    ``build(values)`` from :mod:`vessel_control.params`, which raises a
    ``ParameterError`` naming the parameter. Afterwards every ``set_parameters`` is
    built the same way on the candidate values: a refusal answers
    ``successful=False`` with the reason and keeps the old values; an acceptance
    calls ``apply(settings, changed_names)``.

    ``deferred=True`` (a managed node) declares without building: until :meth:`build`
    succeeds (the node's ``configure``) and after :meth:`release` (its ``cleanup``),
    ``settings`` is None and runtime changes are checked only by ROS (type, range,
    read-only), so that a set refused at ``configure`` can be mended one value at a time.
    """

    def __init__(self, node, specs, build, apply=None, deferred=False):
        self._node = node
        self._specs = specs
        self._build = build
        self._apply = apply
        self._check_overrides()
        node.declare_parameters("", [(spec.name, spec.default, descriptor(spec))
                                     for spec in specs])
        self.values = {spec.name: _plain(node.get_parameter(spec.name).value)
                       for spec in specs}
        self.settings = None if deferred else build(self.values)
        node.add_on_set_parameters_callback(self._on_set)

    def build(self):
        """Build the settings from the values in force (raises ParameterError); return them."""
        self.settings = self._build(self.values)
        return self.settings

    def release(self):
        """Forget the settings: runtime changes are checked by ROS alone until :meth:`build`."""
        self.settings = None

    def _check_overrides(self):
        """
        Refuse misspelt names and numbers of the wrong ROS type before declaring.

        rclpy keeps the values it was given (parameters files, ``-p``) in
        ``_parameter_overrides``; a name no spec declares is most likely a typo, and is
        refused with the closest known name unless ``allow_unknown_parameters`` is true.
        """
        node = self._node
        allow = node.declare_parameter(ALLOW_UNKNOWN, False, ParameterDescriptor(
            description="accept parameters this node does not declare (they are ignored, "
                        "with a warning) instead of refusing to start",
            type=ParameterType.PARAMETER_BOOL, read_only=True)).value
        overrides = getattr(node, "_parameter_overrides", {}) or {}
        values = {name: _plain(parameter.value) for name, parameter in overrides.items()}
        problems = parameter_problems(self._specs, values, allow_unknown=allow)
        if problems:
            raise ParameterError("; ".join(problems))
        unknown = sorted(set(parameter_problems(self._specs, values)) - set(problems))
        if unknown:
            node.get_logger().warning(f"ignoring ({ALLOW_UNKNOWN} is true): "
                                      f"{'; '.join(unknown)}")

    def _on_set(self, parameters):
        ours = {spec.name for spec in self._specs}
        changes = {p.name: _plain(p.value) for p in parameters if p.name in ours}
        if not changes:
            return SetParametersResult(successful=True)
        if self.settings is None:
            self.values.update(changes)     # checked as a whole when it is built
            return SetParametersResult(successful=True)
        candidate = dict(self.values, **changes)
        try:
            settings = self._build(candidate)
        except VesselControlError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.values = candidate
        self.settings = settings
        if self._apply is not None:
            self._apply(settings, set(changes))
        return SetParametersResult(successful=True)
