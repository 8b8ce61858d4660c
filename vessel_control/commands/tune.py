"""Tune controller O for a vessel, a control rate, a loop delay and an actuator lag."""

import math
import shlex
import sys

from vessel_control.core.errors import ParameterError
from vessel_control.params.tuning_file import tune_vessel, tuning_document, TUNING_SCALINGS
from vessel_control.params.vessels import load_vessel, PRESETS

__all__ = ["add_arguments", "run_command"]


def add_arguments(parser):
    parser.add_argument("--vessel", default="paper",
                        help=f"a vessel preset ({', '.join(PRESETS)}) or a description file "
                             f"(default paper)")
    parser.add_argument("--rate", type=float, default=10.0,
                        help="control rate (Hz, default 10)")
    parser.add_argument("--delay", type=float, default=0.0,
                        help="loop delay beyond the sample-and-hold (s): odometry age plus "
                             "command transport (default 0)")
    parser.add_argument("--lag", type=float, default=0.0,
                        help="time constant of the actuators' first-order lag (s, default 0)")
    parser.add_argument("--capacity", type=float, nargs=3, metavar=("X", "Y", "N"),
                        default=None,
                        help="per-axis capacity (N, N, N m; default the vessel's tau_max)")
    parser.add_argument("--phase-margin", type=float, default=30.0,
                        help="phase margin of the surface loop near the reference (degrees, "
                             "default 30)")
    parser.add_argument("--braking-share", type=float, default=0.5, metavar="F",
                        help="share of the least deceleration the capacity gives each axis "
                             "that the surface may ask for far from the reference, in (0, 1] "
                             "(default 0.5; docs/tuning.md, braking)")
    parser.add_argument("--observer-ratio", type=float, default=5.0, metavar="R",
                        help="with a --delay, the disturbance observer's filter is 1 / (R "
                             "bandwidth); 0: no observer (default 5; docs/tuning.md, "
                             "observer)")
    parser.add_argument("--scaling", choices=TUNING_SCALINGS, default="auto",
                        help="the law's units: bis for an SI vessel (auto) or its own")
    parser.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime",
                        help="the controller's mode in the file (default realtime)")
    parser.add_argument("--out", default=None,
                        help="the parameters file to write (default: print it); an existing "
                             "file is not overwritten")
    parser.set_defaults(func=run_command)


def run_command(args):
    try:
        vessel = load_vessel(args.vessel)
        result = tune_vessel(vessel, args.rate, args.delay, args.lag, args.capacity,
                             args.scaling, phase_margin=math.radians(args.phase_margin),
                             braking_share=args.braking_share,
                             observer_ratio=args.observer_ratio)
    except ParameterError as exc:
        print(f"vessel_control tune: {exc}", file=sys.stderr)
        return 2
    command = "vessel_control tune " + " ".join(shlex.quote(a) for a in sys.argv[2:]) \
        if len(sys.argv) > 1 and sys.argv[1] == "tune" else None
    text = tuning_document(result, args.mode, command)
    if args.out is None:
        sys.stdout.write(text)
        return 0
    try:
        with open(args.out, "x", encoding="utf-8") as stream:
            stream.write(text)
    except FileExistsError:
        print(f"vessel_control tune: {args.out} exists; give another --out (it is not "
              f"overwritten)", file=sys.stderr)
        return 2
    t = result.tuning
    print(f"wrote {args.out}: crossover {min(t.margins.crossover) / result.time_unit:.3g} "
          f"rad/s, phase margin {math.degrees(t.phase_margin):.1f} deg, delay margin "
          f"{result.seconds(t.delay_margin):.3g} s")
    return 0
