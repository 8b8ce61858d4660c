"""docs/parameters.md is the generator's output, and it names every parameter of every node."""

import os

import pytest

from vessel_control.params.check import NODE_PARAMETERS
from vessel_control.params.experiments import EXPERIMENT_PARAMETERS, EXPERIMENT_SECTION
from vessel_control.params.fleet import CLOCK_NODE, CLOCK_PARAMETERS
from vessel_control.params.reference_page import (format_default, parameter_row,
                                                  parameters_markdown, REGENERATE)
from vessel_control.params.schema import spec

TOP = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PAGE = os.path.join(TOP, "docs", "parameters.md")
#: Every table of parameters there is, taken from where the nodes take them.
TABLES = dict(NODE_PARAMETERS, **{CLOCK_NODE: CLOCK_PARAMETERS,
                                  EXPERIMENT_SECTION: EXPERIMENT_PARAMETERS})


def _sections(text):
    """Return ``{section name: [its lines]}`` of a page whose sections are ``## `name` ``."""
    sections, current = {}, None
    for line in text.splitlines():
        if line.startswith("## `") and line.endswith("`"):
            current = sections.setdefault(line[4:-1], [])
        elif current is not None:
            current.append(line)
    return sections


def test_the_page_is_what_the_generator_writes():
    with open(PAGE, encoding="utf-8") as page:
        written = page.read()
    assert written == parameters_markdown(), (
        f"docs/parameters.md is out of date with the parameter tables; regenerate it: "
        f"{REGENERATE}")


def test_the_page_says_how_to_regenerate_it():
    assert REGENERATE in parameters_markdown().split("## ")[0]


@pytest.mark.parametrize("node", sorted(TABLES))
def test_every_parameter_of_every_node_has_its_row(node):
    sections = _sections(parameters_markdown())
    assert node in sections, f"no table for {node}"
    rows = [line for line in sections[node] if line.startswith("| `")]
    names = [row.split("`")[1] for row in rows]
    assert names == [item.name for item in TABLES[node]]
    for item, row in zip(TABLES[node], rows):
        assert row == parameter_row(item)
        assert f"`{format_default(item.default)}`" in row
        assert row.count(" | ") == 5, f"{item.name}: a cell splits the row: {row}"


def test_a_row_carries_type_default_range_read_only_and_description():
    row = parameter_row(spec("gains.z_max", float("inf"), "bound of |z| <= z_max",
                             low=0.0, low_open=True, allow_inf=True, read_only=True))
    assert row == ("| `gains.z_max` | double | `.inf` | in (0, inf] | yes | "
                   "bound of \\|z\\| &lt;= z_max |")
    choice = parameter_row(spec("mode", "realtime", "how", choices=("realtime", "lockstep")))
    assert choice == "| `mode` | string | `realtime` | one of realtime, lockstep |  | how |"
    array = parameter_row(spec("lam", [1.0, 2.0, 2.0], "diagonal", length=3))
    assert array == "| `lam` | double[] | `[1.0, 2.0, 2.0]` | 3 elements |  | diagonal |"


@pytest.mark.parametrize("value, text", [(25.0, "25.0"), (float("inf"), ".inf"), (True, "true"),
                                         (10, "10"), ("odom", "odom"),
                                         (["none"], "[none]"), ([0.0, 1.5], "[0.0, 1.5]")])
def test_defaults_are_written_as_in_a_parameters_file(value, text):
    assert format_default(value) == text
