"""The ``vessel_control`` command and its subcommands."""

import argparse
import importlib
import sys

from vessel_control.commands.arguments import PlainHelpFormatter

__all__ = ["COMMANDS", "build_parser", "main"]

#: Subcommands: (name, module with add_arguments(parser), one-line summary).
COMMANDS = (
    ("run", "vessel_control.commands.run",
     "run a scenario: the three nodes over topics, recorded to a bag"),
    ("reproduce", "vessel_control.commands.reproduce",
     "reproduce the paper's two experiments (figures, metrics)"),
    ("analyze", "vessel_control.commands.analyze",
     "metrics and figures from recorded runs; compare several"),
    ("recover", "vessel_control.commands.recover",
     "make a readable bag of one whose recording was killed"),
    ("tune", "vessel_control.commands.tune",
     "per-axis gains of controller O for a vessel, rate, delay and actuator lag"),
    ("sweep", "vessel_control.commands.sweep",
     "robustness sweep: O against L over mismatch, disturbances, timing"),
    ("view", "vessel_control.commands.view",
     "draw a frame of the live view (the markers) from a recorded run"),
)


def build_parser():
    parser = argparse.ArgumentParser(
        prog="vessel_control", formatter_class=PlainHelpFormatter,
        description="Adaptive trajectory tracking of a surface vessel: reproduction, "
                    "scenarios, analysis.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module, summary in COMMANDS:
        commands = importlib.import_module(module)
        commands.add_arguments(sub.add_parser(
            name, help=summary, description=commands.__doc__.strip().splitlines()[0],
            formatter_class=PlainHelpFormatter))
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
