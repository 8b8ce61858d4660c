"""
Run the benchmarks from a checkout: ``python -m benchmarks COMMAND [options]``.

The benchmarks sit beside the package and are not installed with it; from the top of the
checkout, ``tools/venv-run python -m benchmarks bench`` measures the control step, the
offline loop and the nodes over DDS (:mod:`benchmarks.cli`), ``... stress`` the
realtime ellipse under stress (:mod:`benchmarks.stress`) and ``... faults`` a node
killed and started again (:mod:`benchmarks.faults`), ``... allocation`` the thrust
allocation's QP solvers (:mod:`benchmarks.allocation`), ``... vessels`` the real-vessel
cases against their targets (:mod:`benchmarks.vessels`), ``... sweep`` the sweep and the
offline loop on the batched core against the scalar loop (:mod:`benchmarks.sweep`).
``--help`` after a command gives its options.
"""

import argparse
import sys

from benchmarks import allocation, cli, faults, stress, sweep, vessels
from vessel_control.commands.arguments import PlainHelpFormatter

__all__ = ["COMMANDS", "PROG", "build_parser", "main"]

#: What the commands' texts name them by.
PROG = "python -m benchmarks"
#: The commands: (name, module with add_arguments(parser), one-line summary).
COMMANDS = (
    ("bench", cli, "control step, offline loop, loop over DDS"),
    ("stress", stress,
     "realtime ellipse in 3 processes and 1: quiet, beside CPU hogs, over an impaired link"),
    ("faults", faults, "the nodes as processes, each killed in turn and started again"),
    ("allocation", allocation, "the thrust allocation's QP solvers on six thrusters"),
    ("vessels", vessels, "real-vessel cases against their targets: thrusters, delays, lags"),
    ("sweep", sweep, "the sweep and the offline loop at scale: batched core against scalar"),
)


def build_parser():
    """Return the parser of ``python -m benchmarks`` and its commands."""
    parser = argparse.ArgumentParser(
        prog=PROG, description="Benchmarks of vessel_control, run from its checkout.",
        formatter_class=PlainHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module, summary in COMMANDS:
        module.add_arguments(sub.add_parser(
            name, help=summary, description=module.__doc__.strip().splitlines()[0],
            formatter_class=PlainHelpFormatter))
    return parser


def main(argv=None):
    """Run the command ``argv`` names (``sys.argv[1:]`` by default); return its status."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
