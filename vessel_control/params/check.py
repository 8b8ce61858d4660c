"""
Checks of parameter values as ROS will take them, before any node starts.

ROS parameter types are strict (``k_p: 10`` is an integer and a double parameter refuses
it) and a misspelt name is not an error to ROS at all: the node runs with the default.
A controller for thrusters must not, so these checks name every unknown key with the
closest known one, and every number of the wrong type with how to write it; both the
``run`` command (on the whole file) and each node (on its own values) apply them.
"""

from vessel_control.core.errors import ParameterError
from vessel_control.params.allocator import ALLOCATOR_NODE, ALLOCATOR_PARAMETERS
from vessel_control.params.controller import CONTROLLER_NODE, CONTROLLER_PARAMETERS
from vessel_control.params.experiments import EXPERIMENT_PARAMETERS, EXPERIMENT_SECTION
from vessel_control.params.files import node_parameters
from vessel_control.params.generator import GENERATOR_NODE, GENERATOR_PARAMETERS
from vessel_control.params.live import (BRIDGE_NODE, BRIDGE_PARAMETERS, MARKER_PARAMETERS,
                                        MARKERS_NODE)
from vessel_control.params.plant import PLANT_NODE, PLANT_PARAMETERS
from vessel_control.params.schema import suggest

__all__ = ["ALLOW_UNKNOWN", "BUILTIN_PARAMETERS", "NODE_PARAMETERS", "ParameterProblems",
           "check_parameters_file", "parameter_problems"]

#: Parameters every rclpy node declares itself, and the executables' ``executor`` and
#: ``thread_priority``.
BUILTIN_PARAMETERS = ("use_sim_time", "start_type_description_service", "executor",
                      "thread_priority")
#: The parameter that lets a node (or ``run --allow-unknown``) accept keys it does not know.
ALLOW_UNKNOWN = "allow_unknown_parameters"
#: Each node's parameter table, by node name.
NODE_PARAMETERS = {PLANT_NODE: PLANT_PARAMETERS, GENERATOR_NODE: GENERATOR_PARAMETERS,
                   CONTROLLER_NODE: CONTROLLER_PARAMETERS,
                   ALLOCATOR_NODE: ALLOCATOR_PARAMETERS, MARKERS_NODE: MARKER_PARAMETERS,
                   BRIDGE_NODE: BRIDGE_PARAMETERS}


class ParameterProblems(ParameterError):
    """
    Several refused parameters at once: one sentence per problem in ``problems``.

    ``str()`` gives ``<where>: <problem>`` on one line for one problem, and for more
    ``<where>: <n> problems:`` followed by one indented line per problem.
    """

    def __init__(self, problems, where=""):
        self.problems = list(problems)
        self.where = where
        super().__init__(self._text())

    def _text(self):
        head = f"{self.where}: " if self.where else ""
        if len(self.problems) == 1:
            return head + self.problems[0]
        return f"{head}{len(self.problems)} problems:" + "".join(
            f"\n  {problem}" for problem in self.problems)


def _type_problem(spec, value):
    """How to write ``value`` so that ROS takes it for ``spec``, or None if it does."""
    kind = spec.kind
    if kind == "double" and isinstance(value, int) and not isinstance(value, bool):
        return (f"{spec.name} is a double: write {value}.0, not {value} (ROS parameter "
                f"types are strict)")
    if kind == "double_array" and isinstance(value, (list, tuple)):
        ints = [v for v in value if isinstance(v, int) and not isinstance(v, bool)]
        if ints:
            fixed = ", ".join(f"{float(v)!r}" for v in value)
            return (f"{spec.name} is a list of doubles: write [{fixed}] (every element with "
                    f"a decimal point; ROS parameter types are strict)")
    if kind == "integer" and isinstance(value, float):
        return f"{spec.name} is an integer: write {int(value)}, not {value}"
    return None


def parameter_problems(specs, values, allow_unknown=False, check_values=True):
    """
    List what ROS or the node would refuse in ``values``, as sentences.

    Unknown names (with the closest known one) unless ``allow_unknown``, values of the
    wrong ROS type (with how to write them) and values out of their own range or
    choices (``gains.k_p must be in (0, inf), got -10.0``) unless ``check_values`` is
    false, every one of them; what depends on several values together is the builders'
    to check.
    """
    by_name = {spec.name: spec for spec in specs}
    problems = []
    for name, value in values.items():
        if name in BUILTIN_PARAMETERS or name == ALLOW_UNKNOWN:
            continue
        spec = by_name.get(name)
        if spec is None:
            if not allow_unknown:
                problems.append(f"unknown parameter {suggest(name, by_name)}")
            continue
        problem = _type_problem(spec, value)
        if problem is None and check_values:
            try:
                spec.check(value)
            except ParameterError as exc:
                problem = str(exc)
        if problem is not None:
            problems.append(problem)
    return problems


def _section_name(key):
    """Return the node or section a key of a parameters file addresses (``/ns/n`` -> n)."""
    return key if key == "/**" else key.rstrip("/").split("/")[-1]


def _section_problem(key, sections):
    """Say that no node is called ``key``, with the name probably meant and the known ones."""
    name = _section_name(key)
    meant = suggest(name, sections)
    hint = meant[len(name):].strip(" ()") if meant != name else ""
    known = ", ".join(sorted(sections - {"/**"}))
    return (f"{key}: no node of this package is called that"
            f"{f' ({hint})' if hint else ''}; the sections it reads are {known} and /**")


def check_parameters_file(document, path, allow_unknown=False):
    """
    Refuse a loaded parameters file that the three nodes would not run as written.

    Parameters
    ----------
    document : dict
        ``{key: {dotted name: value}}`` as :func:`~vessel_control.params.files.
        load_parameters_file` returns it.
    path : str
        The file's name, for the messages.
    allow_unknown : bool
        Accept sections and keys no node knows (as ``run --allow-unknown`` does); an
        ``allow_unknown_parameters: true`` in a node's section does the same for it.

    Raises
    ------
    ParameterProblems
        Listing every problem, one line each: ``<section>: <problem>``.

    """
    sections = set(NODE_PARAMETERS) | {EXPERIMENT_SECTION, "/**"}
    problems = []
    for key in document:
        if _section_name(key) not in sections and not allow_unknown:
            problems.append(f"{_section_problem(key, sections)}")
    for node, specs in NODE_PARAMETERS.items():
        values = node_parameters(document, node)
        lenient = allow_unknown or values.get(ALLOW_UNKNOWN) is True
        problems += [f"{node}: {problem}"
                     for problem in parameter_problems(specs, values, lenient)]
    problems += [f"{EXPERIMENT_SECTION}: {problem}" for problem in parameter_problems(
        EXPERIMENT_PARAMETERS, document.get(EXPERIMENT_SECTION, {}), allow_unknown)]
    if problems:
        raise ParameterProblems(problems, path)
