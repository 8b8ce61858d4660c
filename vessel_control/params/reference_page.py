"""
The parameter reference, ``docs/parameters.md``, generated from the parameter tables.

Every node's table in this folder (:data:`~vessel_control.params.check.NODE_PARAMETERS`,
the fleet clock's :data:`~vessel_control.params.fleet.CLOCK_PARAMETERS`) and the
``experiment`` section of a parameters file become one Markdown table each: name, type,
default, range or choices, read-only, description, as the nodes declare them. The page is
a pure function of the tables (no ROS); regenerate it with::

    tools/venv-run python -m vessel_control.params.reference_page > docs/parameters.md

``test/params/test_parameter_page.py`` fails when the file differs from
:func:`parameters_markdown`.
"""

import math
import sys

from vessel_control.params.allocator import ALLOCATOR_NODE
from vessel_control.params.check import ALLOW_UNKNOWN, NODE_PARAMETERS
from vessel_control.params.controller import CONTROLLER_NODE
from vessel_control.params.experiments import EXPERIMENT_PARAMETERS, EXPERIMENT_SECTION
from vessel_control.params.fleet import CLOCK_NODE, CLOCK_PARAMETERS
from vessel_control.params.generator import GENERATOR_NODE
from vessel_control.params.live import BRIDGE_NODE, MARKERS_NODE
from vessel_control.params.plant import PLANT_NODE

__all__ = ["REGENERATE", "SECTIONS", "format_default", "main", "parameter_row",
           "parameters_markdown"]

#: The command that rewrites the page.
REGENERATE = "tools/venv-run python -m vessel_control.params.reference_page > docs/parameters.md"
#: The tables of the page, in order: (section name, what it is, its specs, the module
#: that holds them).
SECTIONS = (
    (PLANT_NODE, "the vessel simulator: model, disturbance, link, lockstep",
     NODE_PARAMETERS[PLANT_NODE], "vessel_control/params/plant.py"),
    (GENERATOR_NODE, "the reference trajectory and how it is published",
     NODE_PARAMETERS[GENERATOR_NODE], "vessel_control/params/generator.py"),
    (CONTROLLER_NODE, "the managed controller: law O or L, its gains, its fail-safes",
     NODE_PARAMETERS[CONTROLLER_NODE], "vessel_control/params/controller.py"),
    (ALLOCATOR_NODE, "the managed thrust allocator: cmd_wrench to per-thruster commands",
     NODE_PARAMETERS[ALLOCATOR_NODE], "vessel_control/params/allocator.py"),
    (MARKERS_NODE, "the live view's markers of the vessel (RViz, Foxglove)",
     NODE_PARAMETERS[MARKERS_NODE], "vessel_control/params/live.py"),
    (BRIDGE_NODE, "the live view's Foxglove WebSocket server (pip installs)",
     NODE_PARAMETERS[BRIDGE_NODE], "vessel_control/params/live.py"),
    (CLOCK_NODE, "a fleet's one simulated clock in lockstep",
     CLOCK_PARAMETERS, "vessel_control/params/fleet.py"),
    (EXPERIMENT_SECTION, "a section of a parameters file that no node reads: the length of "
     "`vessel_control run` and of an offline experiment, and where I(t) is read",
     EXPERIMENT_PARAMETERS, "vessel_control/params/experiments.py"),
)

_KINDS = {"double": "double", "integer": "integer", "bool": "bool", "string": "string",
          "double_array": "double[]", "string_array": "string[]"}


def _scalar(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    return str(value)


def format_default(value):
    """
    Return a default as it is written in a parameters file.

    Parameters
    ----------
    value : bool, int, float, str or sequence
        A :class:`~vessel_control.params.schema.ParameterSpec` default.

    Returns
    -------
    str
        ``25.0``, ``.inf``, ``true``, ``ellipse`` or ``[1.0, 2.0, 2.0]``.

    """
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_scalar(item) for item in value) + "]"
    return _scalar(value)


def _cell(text):
    """Return ``text`` safe inside a Markdown table cell."""
    return (text.replace("\\", "\\\\").replace("|", "\\|").replace("<", "&lt;")
            .replace("*", "\\*").replace("\n", " "))


def _constraints(item):
    text = item.constraints()
    if text:
        return text
    if item.kind in ("double", "double_array"):
        return "finite"
    return ""


def parameter_row(item):
    """
    Return one spec as a row of its node's table.

    Parameters
    ----------
    item : ParameterSpec
        The parameter.

    Returns
    -------
    str
        ``| `name` | type | `default` | range or choices | read-only | description |``.

    """
    cells = (f"`{item.name}`", _KINDS[item.kind], f"`{format_default(item.default)}`",
             _cell(_constraints(item)), "yes" if item.read_only else "",
             _cell(item.description))
    return "| " + " | ".join(cells) + " |"


def _header():
    return [
        "# Parameters",
        "",
        "<!-- Generated from the parameter tables in vessel_control/params/; do not edit. -->",
        "",
        "Every parameter of every node, as the node declares it (`ros2 param describe "
        "<node> <name>` shows the same). This page is generated from the tables in "
        "`vessel_control/params/`; after changing one, regenerate it with",
        "",
        "    " + REGENERATE,
        "",
        "(`test/params/test_parameter_page.py` fails while it is out of date).",
        "",
        "A parameters file has one section per node, keyed by the node's name "
        "(`plant_simulator:` ... with `ros__parameters:` under it), and nested keys "
        "flatten to the dotted names below (`gains: {k_p: 10.0}` is `gains.k_p`). ROS "
        "parameter types are strict: a double is written with a decimal point (`25.0`, "
        'not `25`), and `.inf` means "no bound" where the range admits it. A name no '
        "node knows, or a number of the wrong type, is refused before anything starts, "
        "naming it. **Read-only** parameters are fixed at start-up; the others may change "
        "while the node runs (`ros2 param set`), and a change the node's settings refuse "
        "is answered `successful: false` with the reason, the old value kept. Ranges are "
        "of each element for arrays; `[a, b)` includes a and excludes b.",
        "",
        "Besides its table, each of the four nodes below takes rclpy's own `use_sim_time` and "
        "`start_type_description_service`, the executable's read-only `executor` (the "
        "executor the process spins on, `events` or `single`, see "
        "[executors.md](executors.md)), the executable's read-only `thread_priority` (0 "
        "or 1 to 99, default 50: the SCHED_FIFO priority of the process's threads while a "
        "node of the loop runs in realtime, never in lockstep; 0 leaves the normal "
        "scheduler; see [executors.md](executors.md#realtime-priority)) and the read-only "
        f"`{ALLOW_UNKNOWN}` (true: names the node does not know are ignored with a "
        "warning instead of refused). The `bag_recorder` declares its parameters in its "
        "node; they are listed in [recording.md](recording.md).",
        "",
    ]


def parameters_markdown():
    """
    Return the whole parameter reference page, ``docs/parameters.md``.

    Returns
    -------
    str
        Markdown: a header, then one section and table per node (and one for the
        ``experiment`` section of a parameters file), ending with a newline.

    """
    lines = _header()
    for name, what, specs, module in SECTIONS:
        lines += [
            f"## `{name}`",
            "",
            f"{what[0].upper()}{what[1:]}. {len(specs)} parameters, from `{module}`.",
            "",
            "| name | type | default | range or choices | read-only | description |",
            "|---|---|---|---|---|---|",
            *(parameter_row(item) for item in specs),
            "",
        ]
    return "\n".join(lines)


def main():
    """Write the page to standard output."""
    sys.stdout.write(parameters_markdown())


if __name__ == "__main__":
    main()
