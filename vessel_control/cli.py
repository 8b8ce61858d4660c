"""The ``vessel_control`` command and its subcommands."""

import argparse
import sys


def build_parser():
    parser = argparse.ArgumentParser(
        prog="vessel_control",
        description="Adaptive trajectory tracking of a surface vessel: reproduction, "
                    "scenarios, analysis.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    from vessel_control import reproduce
    reproduce.add_arguments(sub.add_parser(
        "reproduce", help="reproduce the paper's two experiments (figures, metrics)",
        description=reproduce.__doc__.strip().splitlines()[0]))
    from vessel_control import recover
    recover.add_arguments(sub.add_parser(
        "recover", help="make a readable bag of one whose recording was killed",
        description=recover.__doc__.strip().splitlines()[0]))
    from vessel_control import scenario
    scenario.add_arguments(sub.add_parser(
        "run", help="run a scenario: the three nodes over topics, print and save metrics",
        description=scenario.__doc__.strip().splitlines()[0]))
    from vessel_control import analysis
    analysis.add_arguments(sub.add_parser(
        "analyze", help="metrics and figures from recorded runs; compare several",
        description=analysis.__doc__.strip().splitlines()[0]))
    from vessel_control import bench
    bench.add_arguments(sub.add_parser(
        "bench", help="benchmarks: control step, offline loop (writes docs/benchmarks.md)",
        description=bench.__doc__.strip().splitlines()[0]))
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
