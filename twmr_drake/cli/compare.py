"""``twmr-drake compare``: every controller in every task: metrics table and overlays."""

from __future__ import annotations

from twmr_drake.analysis.compare import TASKS
from twmr_drake.analysis.experiments import PROFILES
from twmr_drake.cli import args as cli
from twmr_drake.control.registry import CONTROLLER_NAMES, SELECTABLE_CONTROLLER_NAMES
from twmr_drake.io.comparison import compare

__all__ = ["register", "run"]


def _and(names) -> str:
    return f"{', '.join(names[:-1])} and {names[-1]}"


def register(subparsers) -> None:
    """Add ``compare`` to the ``twmr-drake`` sub-parsers."""
    description = (
        f"Run {_and(CONTROLLER_NAMES)} in the tasks {_and(TASKS)}; write compare.md (the metrics "
        "and one sentence per run on why it ended as it did), compare.json and TASK.png (the "
        "runs and their references)."
    )
    p = cli.add_command(subparsers, "compare", run, __doc__, description)
    p.add_argument(
        "--profile", default="nominal", metavar="P", help="model profile (default nominal)"
    )
    cli.add_out(p, "results/compare")
    for flag, metavar, known in (
        ("--controllers", "NAME,...", CONTROLLER_NAMES),
        ("--tasks", "TASK,...", TASKS),
    ):
        help = f"a comma-separated subset of {', '.join(known)} (default all)"
        p.add_argument(flag, default=",".join(known), metavar=metavar, help=help)


def run(args) -> int:
    """Run ``compare``: names and profile are checked before the output directory is made."""
    if args.profile not in PROFILES:
        raise cli.CliError(f"unknown profile {args.profile}; known: {', '.join(PROFILES)}")
    controllers = cli.comma_list(args.controllers)
    tasks = cli.comma_list(args.tasks)
    bad = [c for c in controllers if c not in SELECTABLE_CONTROLLER_NAMES] + [
        t for t in tasks if t not in TASKS
    ]
    if bad or not controllers or not tasks:
        raise cli.CliError(
            f"unknown controller/task {', '.join(bad) or '(none given)'}; controllers: "
            f"{', '.join(SELECTABLE_CONTROLLER_NAMES)}; tasks: {', '.join(TASKS)}"
        )
    out = cli.output_directory(args.out)
    compare(out, profile=args.profile, controllers=controllers, tasks=tasks)
    return 0
