"""Turn a bag whose recording was killed into a readable bag (``vessel_control recover``)."""

import sys

from vessel_control.bags.rosbag import recover_bag
from vessel_control.core.errors import ParameterError

__all__ = ["add_arguments", "run_command"]


def add_arguments(parser):
    parser.add_argument("bag", help="the damaged bag folder, or its .mcap / .db3 file")
    parser.add_argument("--out", default=None,
                        help="folder of the recovered bag (default BAG_recovered)")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                        help="storage of the recovered bag (default mcap)")
    parser.set_defaults(func=run_command)


def run_command(args):
    try:
        path, counts = recover_bag(args.bag, args.out, args.storage)
    except (ParameterError, FileNotFoundError) as exc:
        print(f"vessel_control recover: {exc}", file=sys.stderr)
        return 2
    total = sum(counts.values())
    print(f"recovered {total} messages on {len(counts)} topics into {path}")
    for topic, count in sorted(counts.items()):
        print(f"  {topic}: {count}")
    return 0
