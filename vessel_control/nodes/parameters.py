"""
A node's parameters: declared from the package's spec tables and kept valid.

:func:`descriptor` turns a :class:`~vessel_control.params.schema.ParameterSpec` into the
``ParameterDescriptor`` ROS checks types and ranges with; :class:`ValidatedParameters`
declares a node's whole table and builds its settings, at start-up and on every
``set_parameters``; :func:`given_parameters_files` lists the parameters files a node was
given, so that one with no section for it is refused rather than run on defaults.
"""

import ctypes
import math
import sys

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.utilities import get_default_context

from vessel_control.core.errors import VesselControlError
from vessel_control.params.check import ALLOW_UNKNOWN, parameter_problems, ParameterProblems
from vessel_control.params.files import read_yaml_file
from vessel_control.params.sections import params_files_in_args, section_keys, section_problem

__all__ = ["STARTUP_ERRORS", "ValidatedParameters", "descriptor", "given_parameters_files",
           "parameters_file_problems"]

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


class _Allocator(ctypes.Structure):
    """rcutils_allocator_t: allocate, deallocate, reallocate, zero_allocate, state."""

    _fields_ = [("allocate", ctypes.c_void_p),
                ("deallocate", ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)),
                ("reallocate", ctypes.c_void_p), ("zero_allocate", ctypes.c_void_p),
                ("state", ctypes.c_void_p)]


_RCL = []


def _rcl():
    """Return rcl's and rcutils' libraries (already loaded by rclpy), with the signatures used."""
    if not _RCL:
        rcl, rcutils = ctypes.CDLL("librcl.so"), ctypes.CDLL("librcutils.so")
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcl.rcl_arguments_get_param_files_count.restype = ctypes.c_int
        rcl.rcl_arguments_get_param_files_count.argtypes = [ctypes.c_void_p]
        rcl.rcl_arguments_get_param_files.restype = ctypes.c_int
        rcl.rcl_arguments_get_param_files.argtypes = [
            ctypes.c_void_p, _Allocator, ctypes.POINTER(ctypes.POINTER(ctypes.c_void_p))]
        _RCL.extend((rcl, rcutils))
    return _RCL


def _global_parameters_files(context):
    """
    Return the ``--params-file`` arguments a context was initialised with.

    rclpy keeps no copy of them; rcl does, in the context's global arguments (the first
    member of ``rcl_context_t``), and lists them with ``rcl_arguments_get_param_files``.
    Where rcl cannot be reached that way, the default context's are read from
    ``sys.argv``, as ``rclpy.init()`` took them.
    """
    try:
        rcl, rcutils = _rcl()
        with context.handle:
            arguments = context.handle.pointer
            count = rcl.rcl_arguments_get_param_files_count(arguments)
            if count <= 0:
                return []
            allocator = rcutils.rcutils_get_default_allocator()
            names = ctypes.POINTER(ctypes.c_void_p)()
            if rcl.rcl_arguments_get_param_files(arguments, allocator, ctypes.byref(names)):
                raise OSError("rcl_arguments_get_param_files failed")
            files = [ctypes.string_at(names[i]).decode() for i in range(count)]
            for i in range(count):
                allocator.deallocate(names[i], allocator.state)
            allocator.deallocate(ctypes.cast(names, ctypes.c_void_p), allocator.state)
            return files
    except (OSError, AttributeError):
        return params_files_in_args(sys.argv) if context is get_default_context() else []


def given_parameters_files(context, cli_args=None, use_global_arguments=True):
    """
    Return the parameters files a node of ``context`` is given, in order.

    Those of the context (``rclpy.init(args=[..., '--params-file', path])``, the
    command line of an executable) unless ``use_global_arguments`` is false, then the
    node's own (``Node(cli_args=[...])``).
    """
    files = _global_parameters_files(context) if use_global_arguments else []
    return files + params_files_in_args(cli_args)


def _section_keys(path):
    """Return the section keys of a parameters file (rcl has read it already), or None."""
    try:
        return section_keys(read_yaml_file(path))
    except (OSError, VesselControlError):
        return None


def parameters_file_problems(files, node_name, default_name=None):
    """
    Say, for each of ``files`` that has no section for the node, that it has none.

    ``node_name`` is the node's fully qualified name, ``default_name`` its name before
    remapping; see :func:`vessel_control.params.sections.section_problem`.
    """
    problems = []
    for path in files:
        keys = _section_keys(path)
        problem = None if keys is None else section_problem(path, keys, node_name, default_name)
        if problem is not None:
            problems.append(problem)
    return problems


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

    ``files`` are the parameters files the node was given (:func:`given_parameters_files`):
    one with no section for the node is refused (a node would otherwise run on its
    defaults, unbounded thrust included) at construction, or, deferred, at every
    :meth:`build`, until the node is started again with a file that names it.
    """

    def __init__(self, node, specs, build, apply=None, deferred=False, files=()):
        self._node = node
        self._specs = specs
        self._build = build
        self._apply = apply
        #: Why the node's parameters files give it nothing, one sentence per file.
        self.file_problems = parameters_file_problems(
            files, node.get_fully_qualified_name(), getattr(node, "NODE_NAME", None))
        if self.file_problems:
            if not deferred:
                raise ParameterProblems(self.file_problems)
            node.get_logger().error(f"configure will refuse: {'; '.join(self.file_problems)}")
        self._check_overrides(check_values=not deferred)
        node.declare_parameters("", [(spec.name, spec.default, descriptor(spec))
                                     for spec in specs])
        self.values = {spec.name: _plain(node.get_parameter(spec.name).value)
                       for spec in specs}
        self.settings = None if deferred else self.build()
        node.add_on_set_parameters_callback(self._on_set)

    def build(self):
        """Build the settings from the values in force (raises ParameterError); return them."""
        if self.file_problems:
            raise ParameterProblems(self.file_problems)
        problems = parameter_problems(self._specs, self.values, allow_unknown=True)
        if problems:
            raise ParameterProblems(problems)      # every value out of range, not the first
        self.settings = self._build(self.values)
        return self.settings

    def release(self):
        """Forget the settings: runtime changes are checked by ROS alone until :meth:`build`."""
        self.settings = None

    def _check_overrides(self, check_values=True):
        """
        Refuse misspelt names, numbers of the wrong ROS type and values out of range.

        rclpy keeps the values it was given (parameters files, ``-p``) in
        ``_parameter_overrides``; a name no spec declares is most likely a typo, and is
        refused with the closest known name unless ``allow_unknown_parameters`` is true.
        Every problem is named at once (ROS itself would name the first it declares).
        A managed node leaves to ``configure`` what ROS would take (``check_values``
        false: choices, arrays, a value that depends on others), so that a refused set
        can be mended first; refusing to start, it names them too.
        """
        node = self._node
        allow = node.declare_parameter(ALLOW_UNKNOWN, False, ParameterDescriptor(
            description="accept parameters this node does not declare (they are ignored, "
                        "with a warning) instead of refusing to start",
            type=ParameterType.PARAMETER_BOOL, read_only=True)).value
        overrides = getattr(node, "_parameter_overrides", {}) or {}
        values = {name: _plain(parameter.value) for name, parameter in overrides.items()}
        problems = parameter_problems(self._specs, values, allow_unknown=allow)
        # What ROS refuses at declare time anyway: names, types, the ranges of scalars.
        scalars = [spec for spec in self._specs if spec.kind in ("double", "integer")]
        refused_now = check_values or parameter_problems(
            self._specs, values, allow_unknown=allow, check_values=False) or \
            parameter_problems(scalars, {name: value for name, value in values.items()
                                         if name in {spec.name for spec in scalars}})
        if problems and refused_now:
            raise ParameterProblems(problems)      # all of them, since it refuses anyway
        unknown = sorted(set(parameter_problems(self._specs, values, check_values=False))
                         - set(problems))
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
