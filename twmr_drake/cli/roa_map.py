"""``twmr-drake roa-map``: sampled region-of-attraction maps of the 100 Hz loop (PNG + JSON).

Simulate every point of the theta-thetadot and x-theta slices (and optional random samples) for
each controller; write DIR/roa_map_<controller>_<profile>_<slice>.png, a comparison figure per slice
when several controllers are given, and DIR/roa_map.json with the outcome grids.  The nominal
profile uses the vectorized batch evaluator; a hardware profile runs the Drake diagram per point
(slow: use --grid 9).
"""

from __future__ import annotations

from tqdm.auto import tqdm

from twmr_drake.analysis.roa import certificates
from twmr_drake.cli import args as cli
from twmr_drake.control.registry import CONTROLLER_NAMES, SELECTABLE_CONTROLLER_NAMES
from twmr_drake.hardware.system import load_profile
from twmr_drake.io.roa_plots import write_roa_maps
from twmr_drake.model.serialize import json_text

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add ``roa-map`` to the ``twmr-drake`` sub-parsers."""
    p = cli.add_command(subparsers, "roa-map", run, __doc__)
    help = f"controller(s) ({', '.join(CONTROLLER_NAMES)}) or 'all'"
    p.add_argument("--controller", required=True, metavar="NAME[,NAME...]", help=help)
    help = "points per axis (default 41 for the nominal profile, 9 for a hardware profile)"
    p.add_argument(
        "--grid",
        type=cli.int_argument(minimum=2, maximum=cli.MAX_GRID),
        default=None,
        metavar="N",
        help=help,
    )
    cli.add_out(p, "results/roa_map")
    cli.add_profiles(p)
    help = "simulated seconds per point (default 10)"
    p.add_argument("--duration", type=cli.duration_argument, default=10.0, metavar="S", help=help)
    help = "controller saturation in N*m (e.g. 17.85, the hardware's current limit)"
    p.add_argument(
        "--torque-limit",
        type=cli.float_argument(positive=True),
        default=None,
        metavar="NM",
        help=help,
    )
    p.add_argument("--delay", action="store_true", help="one-sample computation delay")
    help = "also N random initial states in the controller's default box (nominal profile)"
    p.add_argument(
        "--samples",
        type=cli.int_argument(minimum=0, maximum=cli.MAX_MAP_SAMPLES),
        default=0,
        metavar="N",
        help=help,
    )
    help = "seed of the random samples (default 0)"
    p.add_argument("--seed", type=cli.seed_argument, default=0, metavar="S", help=help)
    p.add_argument(
        "--certificate",
        action="append",
        default=None,
        metavar="FILE",
        help="certificate JSON (roa_<controller>.json) to overlay on its controller's maps "
        "(repeatable)",
    )
    cli.add_workers(p, 1, "processes for the batch evaluator (default 1)")
    cli.add_json(p, "print a JSON summary")


def _certificate(path: str) -> dict:
    """A certificate JSON file given with --certificate (checked: shape, finite values, rho > 0)."""
    return certificates.load_certificate_data(path)


def run(args) -> int:
    """Run ``roa-map``: every argument is checked before the output directory is made."""
    names = (
        list(CONTROLLER_NAMES)
        if args.controller.strip() == "all"
        else cli.comma_list(args.controller)
    )
    cli.check_names(names, SELECTABLE_CONTROLLER_NAMES, "unknown controller")
    if args.grid is not None and not 2 <= args.grid <= cli.MAX_GRID:
        raise cli.CliError(f"--grid must be between 2 and {cli.MAX_GRID}, got {args.grid}")
    if (
        args.grid is not None
        and args.grid > cli.MAX_HARDWARE_GRID
        and args.profile
        not in (
            None,
            ["nominal"],
        )
    ):
        raise cli.CliError(
            f"--grid must be at most {cli.MAX_HARDWARE_GRID} under a hardware profile (one Drake "
            f"run per point), got {args.grid}"
        )
    cli.check_options(args, "duration", "torque_limit")
    if args.samples < 0:
        raise cli.CliError(f"--samples must be >= 0, got {args.samples}")
    cli.check_options(args, "workers", minimum=1)
    profiles = list(dict.fromkeys(args.profile or ["nominal"]))
    for prof in profiles:
        if prof != "nominal":
            load_profile(prof)  # a HardwareConfigError reaches main
    certs = {}
    for path in args.certificate or []:
        data = _certificate(path)
        certs[data["controller"]] = data
    out = cli.output_directory(args.out)
    summary = write_roa_maps(
        out,
        names,
        profiles=profiles,
        computation_delay=args.delay,
        certificates=certs,
        progress=None if args.json else tqdm.write,
        **cli.option_values(args, "grid", "duration", "torque_limit", "samples", "seed", "workers"),
    )
    if args.json:
        print(json_text(summary, indent=2))
    else:
        print(f"wrote {summary['files'][-1]}")
    return 0
