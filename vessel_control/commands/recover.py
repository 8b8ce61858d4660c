"""Turn a bag whose recording was killed into a readable bag (``vessel_control recover``)."""

from pathlib import Path
import sys

from vessel_control.bags.rosbag import recover_bag
from vessel_control.core.errors import ParameterError

__all__ = ["add_arguments", "run_command"]


def add_arguments(parser):
    parser.add_argument("bag", help="the damaged bag folder, its .mcap / .db3 file, or a run "
                                    "folder of 'vessel_control run' (its bag/)")
    parser.add_argument("--out", default=None,
                        help="folder of the recovered bag (default BAG_recovered)")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                        help="storage of the recovered bag (default mcap)")
    parser.add_argument("--force", action="store_true",
                        help="rebuild a bag even if it is intact (a copy in --storage)")
    parser.set_defaults(func=run_command)


def _bag_folder(path):
    """Return the bag of a run folder (``RUN/bag``), or ``path`` itself."""
    path = Path(path)
    if path.is_dir() and not list(path.glob("*.mcap")) + list(path.glob("*.db3")) and (
            path / "bag").is_dir():
        return path / "bag"
    return path


def run_command(args):
    bag = _bag_folder(args.bag)
    folder = bag if bag.is_dir() else bag.parent
    if (folder / "metadata.yaml").exists() and not args.force:
        print(f"vessel_control recover: {folder} is intact (it has its metadata.yaml): "
              f"nothing to recover; it opens as it is (--force rebuilds it anyway)")
        return 0
    try:
        path, counts = recover_bag(bag, args.out, args.storage)
    except (ParameterError, FileNotFoundError) as exc:
        print(f"vessel_control recover: {exc}", file=sys.stderr)
        return 2
    total = sum(counts.values())
    print(f"recovered {total} messages on {len(counts)} topics into {path}")
    for topic, count in sorted(counts.items()):
        print(f"  {topic}: {count}")
    return 0
