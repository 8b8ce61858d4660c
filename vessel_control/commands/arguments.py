"""Argument types the commands share (argparse ``type=`` functions) and their help's format."""

import argparse
import math
import re

__all__ = ["PlainHelpFormatter", "checked_type", "plain_text", "positive_float",
           "positive_int"]

#: A Sphinx role: ``:func:`name```, ``:class:`~module.Name```, ``:mod:`text <target>```.
_ROLE = re.compile(r":[a-z]+:`(?:([^`<]*?)\s*<[^`>]*>|(~)?([^`]*))`")
_LITERAL = re.compile(r"``(.+?)``")
_INTERPRETED = re.compile(r"(?<![\w`])`([^`]+)`(?![\w`])")


def _role(match):
    text, short, target = match.groups()
    if text is not None:
        return text
    return target.rsplit(".", 1)[-1] if short else target


def plain_text(text):
    """
    Rewrite the reStructuredText of a docstring as the plain text a terminal shows.

    ``literal`` becomes 'literal' (as help texts quote commands), a role such as
    :func:`~package.module.name` its name (the last part with ``~``, the text of
    ``text <target>``) and `interpreted` text its words.

    Parameters
    ----------
    text : str or None
        A help text, description or epilog; None is returned as it is.

    Returns
    -------
    str or None

    """
    if not text:
        return text
    text = _ROLE.sub(_role, text)
    text = _LITERAL.sub(r"'\1'", text)
    return _INTERPRETED.sub(r"\1", text)


class PlainHelpFormatter(argparse.HelpFormatter):
    """
    argparse's help formatter, showing docstring markup as plain text (:func:`plain_text`).

    Descriptions come from module docstrings, written for Sphinx; ``--help`` prints them
    without the double backticks and roles a terminal would show raw.
    """

    def _fill_text(self, text, width, indent):
        return super()._fill_text(plain_text(text), width, indent)

    def _split_lines(self, text, width):
        return super()._split_lines(plain_text(text), width)


def positive_float(text):
    """Parse a finite number > 0 (an argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def positive_int(text):
    """Parse an integer >= 1 (an argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def checked_type(parse, *names):
    """
    Return an argparse type of ``parse(text, *names)``, its ``VesselControlError`` the message.

    ``names`` are passed on, as the name a message gives the value
    (``checked_type(vessel_count, "the number of vessels")``).
    """
    from vessel_control.core.errors import VesselControlError

    def parsed(text):
        try:
            return parse(text, *names)
        except VesselControlError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parsed.__name__ = getattr(parse, "__name__", "value")
    return parsed
