"""``twmr-drake synthesize``: search the T–S fuzzy controller's rule outputs and ranges.

The search is :func:`twmr_drake.analysis.synthesis.synthesize`; the command writes, in DIR:
``study.journal`` (optuna's journal: a second call with the same DIR resumes), ``trials.csv`` and
``trials.json`` (every trial), ``winner.yaml`` (a scenario whose controller is the winning
``!Fuzzy``, loadable by ``twmr_drake.scenarios.load_scenario``), ``controller.yaml`` (the
``!Fuzzy`` fields alone, the format of ``control/synthesized/*.yaml``) and ``summary.json``.
"""

from __future__ import annotations

import json

from twmr_drake.analysis import synthesis
from twmr_drake.cli import args as cli

__all__ = ["register", "run"]

#: Bounds of the numeric options (one-line errors outside them).
MAX_BUDGET = 100_000
MAX_STATES = 100_000


def register(subparsers) -> None:
    """Add ``synthesize`` to the ``twmr-drake`` sub-parsers."""
    description = (
        "Seeded optuna (TPE) search of the FLC's rule outputs n1..n8 (or all 16) and ranges "
        "m1..m4, structure unchanged, scored by the batch evaluator on the nominal plant with the "
        "100 Hz hold, the torque limit and the motor's voltage envelope; resumable from DIR."
    )
    p = cli.add_command(subparsers, "synthesize", run, __doc__, description)
    count = cli.int_argument()
    p.add_argument(
        "--objective",
        choices=tuple(synthesis.OBJECTIVES),
        default="roa",
        help="roa: settled fraction of the search states; push: largest recovered impulse; "
        "tracking: time to reach x_d under reference (15) (Drake runs) (default roa)",
    )
    p.add_argument(
        "--profile",
        choices=synthesis.SEARCH_PROFILES,
        default="envelope",
        help="the loop measured: envelope (current + voltage limit), torque_limit (current limit "
        "only), rotor (envelope + reflected rotor inertia) (default envelope)",
    )
    budgets = ", ".join(f"{k} {v}" for k, v in synthesis.DEFAULT_BUDGET.items())
    p.add_argument(
        "--budget", type=count, default=None, metavar="N", help=f"trials in all ({budgets})"
    )
    p.add_argument("--seed", type=count, default=0, metavar="S", help="sampler seed (default 0)")
    p.add_argument(
        "--states",
        type=count,
        default=synthesis.DEFAULT_STATES,
        metavar="N",
        help=f"search states of the roa objective (default {synthesis.DEFAULT_STATES})",
    )
    p.add_argument(
        "--states-seed", type=count, default=0, metavar="S", help="seed of the states (default 0)"
    )
    p.add_argument(
        "--rules",
        choices=synthesis.RULE_MODES,
        default="symmetric",
        help="symmetric: n1..n8 with tau_(17-i) = -tau_i; all16: the 16 rule outputs free",
    )
    cli.add_workers(p, 2, "worker processes for the roa batches (default 2)", type=count)
    cli.add_json(p, "print the summary as one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--no-validate",
        action="store_true",
        help="skip the held-out validation and certificate after the search",
    )
    cli.add_out(p, "synthesis")


def _validate_and_certify(result: dict, args) -> dict:
    """The held-out validation and certificate of the winner (analysis/synthesis_eval.py).

    Connected after merging the evaluation module; until then nothing is run here.
    """
    return {}


def run(args) -> int:
    """Run ``synthesize``: the arguments are checked before the output directory is made."""
    if args.budget is not None and not 1 <= args.budget <= MAX_BUDGET:
        raise cli.CliError(f"--budget must be in 1..{MAX_BUDGET}, got {args.budget}")
    if not 1 <= args.states <= MAX_STATES:
        raise cli.CliError(f"--states must be in 1..{MAX_STATES}, got {args.states}")
    if not 1 <= args.workers <= 64:
        raise cli.CliError(f"--workers must be in 1..64, got {args.workers}")
    out = cli.output_directory(args.out)
    result = synthesis.synthesize(
        args.objective,
        profile=args.profile,
        budget=args.budget,
        seed=args.seed,
        n_states=args.states,
        states_seed=args.states_seed,
        rules=args.rules,
        out=out,
        workers=args.workers,
        progress=not args.no_progress,
    )
    summary = synthesis.write_outputs(result, out, command=_command_line(args))
    if not args.no_validate:
        summary.update(_validate_and_certify(result, args))
        synthesis.write_summary(summary, out)
    if args.json:
        print(json.dumps(summary))
    else:
        base = summary["baselines"]
        print(
            f"{args.objective}: winner {summary['winner_score']:.4g} (trial "
            f"{summary['winner_trial']}), paper FLC {base['flc']:.4g}, FLC from LQR gains "
            f"{base['flc_lqr']:.4g}, LQR {base['lqr']:.4g}; {summary['trials']} trials, "
            f"{summary['loops_per_s']:.0f} loops/s; files in {out}"
        )
    return 0


def _command_line(args) -> str:
    parts = [f"twmr-drake synthesize --objective {args.objective} --profile {args.profile}"]
    if args.budget is not None:
        parts.append(f"--budget {args.budget}")
    parts.append(f"--seed {args.seed} --states {args.states} --states-seed {args.states_seed}")
    parts.append(f"--rules {args.rules}")
    return " ".join(parts)
