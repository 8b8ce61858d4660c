"""The vessel_control command line: plain-text help for every subcommand."""

import re

import pytest

from vessel_control.commands import cli
from vessel_control.commands.arguments import plain_text

#: reStructuredText a help text must not show: literals, roles, interpreted text.
MARKUP = re.compile(r"``|:[a-z]+:`|`[^`']+`")


@pytest.mark.parametrize("command", [[]] + [[name] for name, _, _ in cli.COMMANDS],
                         ids=["vessel_control"] + [name for name, _, _ in cli.COMMANDS])
def test_every_help_is_plain_text(command, capsys):
    with pytest.raises(SystemExit) as stopped:
        cli.main([*command, "--help"])
    assert stopped.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: vessel_control")
    assert "``" not in text
    assert not MARKUP.search(text), MARKUP.search(text).group(0)


@pytest.mark.parametrize("markup, plain", [
    ("a bag (``vessel_control recover``).", "a bag ('vessel_control recover')."),
    ("see :func:`~vessel_control.commands.scenario.run_scenario`", "see run_scenario"),
    ("see :class:`vessel_control.bags.run_record.RunRecord`",
     "see vessel_control.bags.run_record.RunRecord"),
    (":mod:`the recorder <vessel_control.nodes.recorder>` and `x`", "the recorder and x"),
    ("no markup: 'run --vessels N', 95 %", "no markup: 'run --vessels N', 95 %"),
])
def test_plain_text_rewrites_restructured_text(markup, plain):
    assert plain_text(markup) == plain
