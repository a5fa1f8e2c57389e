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
    p.add_argument("--no-mcap", action="store_true", help="do not write DIR/NAME.mcap logs")
    p.add_argument(
        "--html", action="store_true", help="also write DIR/NAME.html Meshcat animations"
    )
    p.add_argument(
        "--seeds",
        type=cli.int_argument(minimum=1),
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
        type=cli.int_argument(minimum=1),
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
        "--no-explain",
        action="store_true",
        help="skip the one-effect-off re-runs of each disagreeing hardware experiment (dry "
        "friction, backlash, speed and current limits) that show which effect changes the verdict",
    )
    p.add_argument(
        "--no-headline",
        action="store_true",
        help="skip the headline claim's table (flc, linear_k, linear_2k, lqr in four tasks per "
        "profile, over the seeds under a noisy profile)",
    )


def run(args) -> int:
    """Run ``reproduce``: the profiles are checked before the output directory is made."""
    profiles = cli.check_profiles(args.profile)
    out = cli.output_directory(args.out)
    reproduce(
        out,
        names=tuple(args.only or PAPER_EXPERIMENTS),
        profiles=profiles,
        mcap=not args.no_mcap,
        html=args.html,
        seeds=args.seeds,
        seed=args.seed,
        workers=args.workers,
        ablations=not args.no_explain,
        headline=not args.no_headline,
    )
    return 0
