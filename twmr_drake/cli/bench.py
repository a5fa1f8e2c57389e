"""``twmr-drake bench``: real-time factors of the experiment diagrams vs a C++-only reference."""

from __future__ import annotations

from twmr_drake.analysis.batch import roa_bench
from twmr_drake.analysis.bench import run_bench
from twmr_drake.cli import args as cli
from twmr_drake.io.report import PAPER_EXPERIMENTS
from twmr_drake.model.serialize import json_text

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add ``bench`` to the ``twmr-drake`` sub-parsers."""
    p = cli.add_command(subparsers, "bench", run, __doc__)
    p.add_argument(
        "--only",
        type=cli.experiment_names,
        default=None,
        metavar="NAME,...",
        help="a comma-separated subset of the paper's experiments (default: all but fig18)",
    )
    cli.add_profiles(p)
    p.add_argument(
        "--repeats",
        type=cli.int_argument(minimum=1, maximum=cli.MAX_REPEATS),
        default=3,
        metavar="N",
        help="best of N runs (default 3)",
    )
    cli.add_json(p)
    p.add_argument(
        "--floor",
        action="store_true",
        help="also run each hardware diagram with its Python sampled model replayed at no cost "
        "(what that model costs, and the ceiling of speeding it up)",
    )
    p.add_argument(
        "--roa",
        action="store_true",
        help="measure the fast many-loop evaluator against Drake's MonteCarloSimulation instead",
    )
    for flag, default, maximum, what in (
        ("--samples", 20000, cli.MAX_BENCH_SAMPLES, "trajectories for the fast evaluator"),
        (
            "--montecarlo-samples",
            40,
            cli.MAX_MONTECARLO_SAMPLES,
            "trajectories for MonteCarloSimulation",
        ),
    ):
        help = f"--roa: {what}, 1-{maximum} (default {default})"
        count = cli.int_argument(minimum=1, maximum=maximum)
        p.add_argument(flag, type=count, default=default, metavar="N", help=help)
    cli.add_workers(p, 2, "--roa: worker processes of the fast evaluator (default 2)")


def run(args) -> int:
    """Run ``bench`` (or, with ``--roa``, the many-loop evaluator's benchmark)."""
    cli.check_options(args, "repeats", minimum=1)
    if args.roa:
        cli.check_options(args, "samples", "montecarlo_samples", "workers", minimum=1)
        out = {
            "roa": roa_bench(
                samples=args.samples,
                montecarlo_samples=args.montecarlo_samples,
                workers=args.workers,
            )
        }
        if args.json:
            print(json_text(out, indent=2))
        else:
            r = out["roa"]
            print(
                f"fast evaluator: {r['fast_traj_per_s']:.0f} ten-second trajectories/s; "
                f"MonteCarloSimulation: {r['montecarlo_traj_per_s']:.1f}/s; "
                f"ratio {r['ratio']:.0f}x; {r['samples']} samples; "
                f"outcomes agree: {r['outcomes_agree']}"
            )
        return 0
    out = run_bench(
        tuple(args.only or PAPER_EXPERIMENTS),
        profiles=cli.check_profiles(args.profile),
        repeats=args.repeats,
        floor=args.floor,
        progress=(lambda s: None) if args.json else print,
    )
    if args.json:
        print(json_text(out, indent=2))
    return 0
