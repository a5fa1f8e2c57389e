"""``twmr-drake synthesize``: search the T–S fuzzy controller's rule outputs and ranges.

The search is :func:`twmr_drake.analysis.synthesis.synthesize`; the command writes, in DIR:
``study.journal`` (optuna's journal: a second call with the same DIR resumes), ``trials.csv`` and
``trials.json`` (every trial), ``winner.yaml`` (a scenario whose controller is the winning
``!Fuzzy``, loadable by ``twmr_drake.scenarios.load_scenario``), ``controller.yaml`` (the
``!Fuzzy`` fields alone, the format of ``control/synthesized/*.yaml``) and ``summary.json``.

Then, unless ``--no-validate``, the winner is judged on what the search did not see
(:mod:`twmr_drake.analysis.synthesis_eval`): :func:`~twmr_drake.analysis.synthesis_eval.validate`
re-simulates it in the Drake diagram beside the paper's FLC, the linear k, 2k, the LQR and the FTPC
on held-out states of the search's box (their own random stream), pushes and reference (15), under
the nominal model, the hardware profile (``--noise-seeds`` sensor-noise seeds) and the search's own
loop; :func:`~twmr_drake.analysis.synthesis_eval.certificate_table` certifies the winner's
continuous loop (SOS) beside the paper's FLC and the LQR, without and with the search profile's
torque limit.  The files of :func:`twmr_drake.io.synthesis_plots.write_validation` go to DIR
(``validation.json``, ``validation.md``, ``push_recovery.png``, ``tracking.png``, and the
settled-region slices ``roa_slices_nominal.png`` and ``roa_slices_<profile>.png``) and summary.json
gets the keys ``validation`` (the table's rows, the per-state outcomes, the sentences, the sizes
and costs) and ``certificate`` (the certificate rows).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from twmr_drake.analysis import synthesis, synthesis_eval
from twmr_drake.analysis.pool import spawn_pool
from twmr_drake.cli import args as cli
from twmr_drake.control.registry import SYNTHESIZED_CONTROLLER_NAMES, controller_config
from twmr_drake.io.synthesis_plots import write_validation

__all__ = ["register", "run"]

#: Bounds of the numeric options (one-line errors outside them).
MAX_BUDGET = 100_000
MAX_STATES = 100_000
MAX_SEEDS = 100
MAX_PUSH_TRIALS = 40
#: The profiles of the held-out validation, then the search's own loop (synthesis.SEARCH_PROFILES).
VALIDATION_PROFILES = synthesis_eval.PROFILES
#: Points per axis of the settled-region slices (theta-thetadot, batch evaluator).
SLICE_POINTS = 31
#: The baselines certified beside the winner (when validated beside it).
CERTIFIED_BASELINES = ("flc", "lqr")
#: Keys of a validate() result copied into summary.json (validation.json has all of it).
SUMMARY_KEYS = (
    "controllers",
    "synthesized",
    "profiles",
    "seeds",
    "seed",
    "box",
    "push",
    "tracking_task",
    "rows",
    "outcomes",
    "sentences",
    "wall_time_s",
    "cpu_time_s",
)


def register(subparsers) -> None:
    """Add ``synthesize`` to the ``twmr-drake`` sub-parsers."""
    description = (
        "Seeded optuna (CMA-ES) search of the FLC's rule outputs n1..n8 (or all 16) and ranges "
        "m1..m4, structure unchanged, scored by the batch evaluator on the nominal plant with the "
        "100 Hz hold, the torque limit and the motor's voltage envelope; resumable from DIR. Then "
        "the winner's held-out validation in the Drake diagram beside flc, linear_k, linear_2k, "
        "lqr and ftpc, and its SOS certificate beside flc and lqr (unless --no-validate)."
    )
    p = cli.add_command(subparsers, "synthesize", run, __doc__, description)
    count = cli.int_argument()
    p.add_argument(
        "--objective",
        choices=tuple(synthesis.OBJECTIVES),
        default="roa",
        help="roa: settled fraction of the search states (ties broken by the wheel's speed "
        "headroom); push: largest recovered impulse; "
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
    p.add_argument(
        "--validation-states",
        type=count,
        default=synthesis_eval.DEFAULT_STATES,
        metavar="N",
        help=f"held-out initial states of the validation (default {synthesis_eval.DEFAULT_STATES})",
    )
    p.add_argument(
        "--noise-seeds",
        type=count,
        default=synthesis_eval.DEFAULT_SEEDS,
        metavar="N",
        help=f"sensor-noise seeds of the hardware profile (default {synthesis_eval.DEFAULT_SEEDS})",
    )
    p.add_argument(
        "--push-trials",
        type=count,
        default=synthesis_eval.DEFAULT_PUSH_TRIALS,
        metavar="N",
        help="impulses of each push bisection, both directions each "
        f"(default {synthesis_eval.DEFAULT_PUSH_TRIALS})",
    )
    p.add_argument(
        "--baselines",
        type=cli.comma_list,
        default=list(synthesis_eval.BASELINES),
        metavar="A,B",
        help="the controllers the winner is validated beside (default "
        f"{','.join(synthesis_eval.BASELINES)}); those of {','.join(CERTIFIED_BASELINES)} among "
        "them are certified beside it",
    )
    p.add_argument(
        "--certificate-tol",
        type=cli.float_argument(maximum=1.0),
        default=synthesis_eval.DEFAULT_CERTIFICATE_TOL,
        metavar="R",
        help="relative tolerance of the certificates' level bisection "
        f"(default {synthesis_eval.DEFAULT_CERTIFICATE_TOL})",
    )
    p.add_argument(
        "--controller",
        choices=SYNTHESIZED_CONTROLLER_NAMES,
        default=None,
        help="no search: the validation and certificates of this shipped synthesized controller "
        "(control/synthesized/), under --profile",
    )
    cli.add_out(p, "synthesis")


def _validate_and_certify(result: dict, args, out, *, name: str | None = None) -> dict:
    """The held-out validation and the certificates of the winner (module docstring); writes the
    validation's files in ``out`` and returns the keys for summary.json."""
    name = name or f"flc_synth_{result['objective']}"
    profiles = tuple(dict.fromkeys(VALIDATION_PROFILES + (result["profile"],)))
    jobs = synthesis_eval.certificate_jobs(
        {name: result["winner"]},
        torque_limit=synthesis.search_motor(result["profile"]).torque_limit,
        include=tuple(b for b in CERTIFIED_BASELINES if b in args.baselines),
    )
    wall = time.perf_counter()
    # The certificates (serial SOS solves, the searched law's without a limit the longest) run in
    # their own processes beside the validation's: the two share nothing.
    with spawn_pool(min(args.workers, len(jobs))) as pool:
        futures = synthesis_eval.submit_certificates(pool, jobs, rel_tol=args.certificate_tol)
        validation = synthesis_eval.validate(
            {name: result["winner"]},
            profiles=profiles,
            seeds=args.noise_seeds,
            n_states=args.validation_states,
            seed=args.states_seed,  # the search's seed, the held-out stream: other states
            push_trials=args.push_trials,
            baselines=tuple(args.baselines),
            workers=args.workers,
        )
        # the slices (batch evaluator, this process) while the certificates finish
        slices = {
            p: synthesis_eval.roa_slices(
                {name: result["winner"]}, profile=p, n=SLICE_POINTS, baselines=args.baselines
            )
            for p in ("nominal", result["profile"])
        }
        certificates = [f.result() for f in futures]
    # (the certificates' own solve times are in their rows: solve_time_s)
    cost = {"wall_time_s": time.perf_counter() - wall}
    files = write_validation(validation, out, slices=slices, certificates=certificates)
    rows = [{k: v for k, v in r.items() if k != "certificate"} for r in certificates]
    for r, c in zip(rows, certificates, strict=True):  # the cost of each, from its record
        r["solve_time_s"] = None if c["certificate"] is None else c["certificate"]["solve_time_s"]
    return {
        "validation": {k: validation[k] for k in SUMMARY_KEYS}
        | {"n_states": args.validation_states, "files": [Path(f).name for f in files]},
        "certificate": {"rows": rows, "rel_tol": args.certificate_tol, **cost},
    }


def run(args) -> int:
    """Run ``synthesize``: the arguments are checked before the output directory is made."""
    if args.budget is not None and not 1 <= args.budget <= MAX_BUDGET:
        raise cli.CliError(f"--budget must be in 1..{MAX_BUDGET}, got {args.budget}")
    if not 1 <= args.states <= MAX_STATES:
        raise cli.CliError(f"--states must be in 1..{MAX_STATES}, got {args.states}")
    if not 1 <= args.workers <= 64:
        raise cli.CliError(f"--workers must be in 1..64, got {args.workers}")
    for option, value, low, high in (
        ("--validation-states", args.validation_states, 1, MAX_STATES),
        ("--noise-seeds", args.noise_seeds, 1, MAX_SEEDS),
        ("--push-trials", args.push_trials, 2, MAX_PUSH_TRIALS),
    ):
        if not low <= value <= high:
            raise cli.CliError(f"{option} must be in {low}..{high}, got {value}")
    cli.check_names(args.baselines, synthesis_eval.BASELINES, "--baselines: unknown controller")
    if args.controller is not None and args.no_validate:
        raise cli.CliError("--controller validates a shipped controller: drop --no-validate")
    out = cli.output_directory(args.out)
    if args.controller is not None:
        return _validate_shipped(args, out)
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
        summary.update(_validate_and_certify(result, args, out))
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
        _print_evidence(summary)
    return 0


def _print_evidence(summary: dict) -> None:
    """The validation's sentences and the certificate rows, one line each."""
    for sentence in summary.get("validation", {}).get("sentences", []):
        print(f"  {sentence}")
    for r in summary.get("certificate", {}).get("rows", []):
        limit = "no limit" if r["torque_limit"] is None else f"|u| <= {r['torque_limit']:g}"
        what = (
            f"rho {r['rho']:.4g}, |theta| <= {r['theta_range']:.3f} rad"
            if r["rho"] is not None
            else r["reason"]
        )
        print(f"  certificate {r['controller']} ({limit}): {what}")


def _validate_shipped(args, out) -> int:
    """``--controller NAME``: no search; the validation and certificates of a shipped synthesized
    controller, whose name says its objective (``flc_synth_<objective>``), under the search
    profile ``--profile``."""
    name = args.controller
    result = {
        "objective": name.removeprefix("flc_synth_"),
        "profile": args.profile,
        "winner": controller_config(name),
    }
    summary = {"controller": name, "profile": args.profile, "command": _command_line(args)}
    summary.update(_validate_and_certify(result, args, out, name=name))
    synthesis.write_summary(summary, out)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{name}: validation and certificates in {out}")
        _print_evidence(summary)
    return 0


def _command_line(args) -> str:
    if args.controller is not None:
        return (
            f"twmr-drake synthesize --controller {args.controller} --profile {args.profile} "
            f"--states-seed {args.states_seed} --validation-states {args.validation_states} "
            f"--noise-seeds {args.noise_seeds} --push-trials {args.push_trials} "
            f"--certificate-tol {args.certificate_tol:g} --baselines {','.join(args.baselines)}"
        )
    parts = [f"twmr-drake synthesize --objective {args.objective} --profile {args.profile}"]
    if args.budget is not None:
        parts.append(f"--budget {args.budget}")
    parts.append(f"--seed {args.seed} --states {args.states} --states-seed {args.states_seed}")
    parts.append(f"--rules {args.rules}")
    if args.no_validate:
        parts.append("--no-validate")
    else:
        parts.append(
            f"--validation-states {args.validation_states} --noise-seeds {args.noise_seeds} "
            f"--push-trials {args.push_trials} --certificate-tol {args.certificate_tol:g} "
            f"--baselines {','.join(args.baselines)}"
        )
    return " ".join(parts)
