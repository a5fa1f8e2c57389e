"""``twmr-drake bench``: real-time factors of the experiment diagrams vs a C++-only reference.

With ``--reproduce``: the wall time of ``twmr-drake reproduce`` serially and on the worker
processes, measured in the same run, and whether both give the same results.
"""

from __future__ import annotations

from twmr_drake.analysis.batch import roa_bench
from twmr_drake.analysis.bench import run_bench, search_throughput
from twmr_drake.cli import args as cli
from twmr_drake.io.report import PAPER_EXPERIMENTS, bench_reproduce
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
    p.add_argument(
        "--search",
        action="store_true",
        help="measure the fuzzy-controller search's throughput instead: ten-second closed loops "
        "per second of the batch evaluator and its ratio to MonteCarloSimulation",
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
        help = f"--roa/--search: {what}, 1-{maximum} (default {default})"
        count = cli.int_argument(minimum=1, maximum=maximum)
        p.add_argument(flag, type=count, default=default, metavar="N", help=help)
    p.add_argument(
        "--reproduce",
        action="store_true",
        help="measure reproduce's default report (of --only, under --profile; default both "
        "profiles) with 1 worker and with --workers, one after the other",
    )
    cli.add_workers(
        p,
        None,
        "--roa/--search: worker processes of the fast evaluator (default 2); --reproduce: the "
        "parallel run's (default one per core)",
        type=cli.int_argument(minimum=1, maximum=cli.MAX_WORKERS),
    )


def run(args) -> int:
    """Run ``bench`` (or, with ``--roa``, the many-loop evaluator's benchmark)."""
    cli.check_options(args, "repeats", minimum=1)
    if args.reproduce:
        out = {
            "reproduce": bench_reproduce(
                tuple(args.only or PAPER_EXPERIMENTS),
                profiles=cli.check_profiles(args.profile or ["nominal", "hardware"]),
                workers=args.workers,
                progress=(lambda s: None) if args.json else print,
            )
        }
        if args.json:
            print(json_text(out, indent=2))
        return 0
    if args.search:
        return _search(args)
    if args.roa:
        cli.check_options(args, "samples", "montecarlo_samples", minimum=1)
        out = {
            "roa": roa_bench(
                samples=args.samples,
                montecarlo_samples=args.montecarlo_samples,
                workers=2 if args.workers is None else args.workers,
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


def _search(args) -> int:
    """``bench --search``: the search evaluator's throughput (analysis/bench.py)."""
    cli.check_options(args, "samples", "montecarlo_samples", minimum=1)
    r = search_throughput(
        samples=args.samples,
        montecarlo_samples=args.montecarlo_samples,
        workers=2 if args.workers is None else args.workers,
    )
    if args.json:
        print(json_text({"search": r}, indent=2))
        return 0
    met = {True: "met", False: "NOT met"}
    print(
        f"search evaluator: {r['loops_per_s']:.0f} ten-second loops/s "
        f"(target >= {r['target_loops_per_s']:.0f}: {met[r['loops_met']]}; "
        f"{r['fell_fraction']:.0%} fell); MonteCarloSimulation {r['montecarlo_per_s']:.1f}/s; "
        f"ratio {r['ratio']:.0f}x (target >= {r['target_ratio']:.0f}x: {met[r['ratio_met']]}); "
        f"outcomes agree: {r['outcomes_agree']:.0%}"
    )
    print(
        f"the search's own loop (drive envelope, {r['envelope_samples']} states): "
        f"{r['envelope_loops_per_s']:.0f} ten-second loops/s "
        f"({r['envelope_fell_fraction']:.0%} fell)"
    )
    return 0
