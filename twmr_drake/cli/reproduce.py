"""``twmr-drake reproduce``: simulate the paper's experiments and compare with the paper.

Run the paper's experiments; write DIR/NAME.png, NAME.npz, NAME.yaml, report.md and summary.json.
"""

from __future__ import annotations

import os

from twmr_drake.analysis.verdicts import DEFAULT_SEEDS
from twmr_drake.cli import args as cli
from twmr_drake.io.report import PAPER_EXPERIMENTS, reproduce

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add ``reproduce`` to the ``twmr-drake`` sub-parsers."""
    p = cli.add_command(subparsers, "reproduce", run, __doc__)
    cli.add_out(p, "results")
    help = "a comma-separated subset"
    p.add_argument("--only", type=cli.experiment_names, default=None, metavar="NAME,...", help=help)
    cli.add_profiles(p)
    logs = p.add_mutually_exclusive_group()
    logs.add_argument(
        "--mcap", action="store_true", help="also write DIR/NAME.mcap logs (Foxglove, Lichtblick)"
    )
    logs.add_argument("--no-mcap", action="store_true", help="no MCAP logs (the default)")
    p.add_argument(
        "--html", action="store_true", help="also write DIR/NAME.html Meshcat animations"
    )
    p.add_argument(
        "--seeds",
        type=cli.int_argument(minimum=1, maximum=cli.MAX_SEEDS),
        default=DEFAULT_SEEDS,
        metavar="N",
        help=f"sensor-noise seeds per verdict under a noisy profile (default {DEFAULT_SEEDS}: the "
        "scenario's seed writes the files, the others are metrics-only runs)",
    )
    cli.add_workers(
        p,
        None,
        f"worker processes (default one per core, here {os.cpu_count()}; 1: all in this process, "
        "the same results)",
    )
    p.add_argument(
        "--seed",
        type=cli.int_argument(minimum=0),
        default=None,
        metavar="N",
        help="the first sensor-noise seed of every verdict and of the headline table (default: "
        "each scenario's own); the files' scenario YAML records it",
    )
    p.add_argument(
        "--explain",
        action="store_true",
        help="also re-run each disagreeing hardware experiment with one effect off at a time (dry "
        "friction, backlash, speed and current limits) and report which changes the verdict",
    )
    p.add_argument(
        "--headline",
        action="store_true",
        help="also run the headline claim's table (flc, linear_k, linear_2k, lqr in four tasks per "
        "profile, over the seeds under a noisy profile)",
    )
    p.add_argument(
        "--full",
        action="store_true",
        help="the complete report: --explain and --headline (about twice the work of the default)",
    )


def run(args) -> int:
    """Run ``reproduce``: the profiles are checked before the output directory is made."""
    profiles = cli.check_profiles(args.profile)
    out = cli.output_directory(args.out)
    reproduce(
        out,
        names=tuple(args.only or PAPER_EXPERIMENTS),
        profiles=profiles,
        mcap=args.mcap,
        html=args.html,
        seeds=args.seeds,
        seed=args.seed,
        workers=args.workers,
        ablations=args.explain or args.full,
        headline=args.headline or args.full,
    )
    return 0
