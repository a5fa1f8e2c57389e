"""``twmr-drake calibrate``: fit the hardware profile's free parameters to the fit set of the
paper's observations and judge the choice on the held-out validation set.

The search, the selection over noise seeds and the verdicts are
:mod:`twmr_drake.analysis.calibration`; the command writes DIR/calibration.json and
DIR/calibration.md, and optionally the chosen profile (``--write-profile``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from twmr_drake import files
from twmr_drake.analysis import calibration
from twmr_drake.cli import args as cli
from twmr_drake.errors import OutputError
from twmr_drake.hardware.system import dump_profile, load_profile

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add ``calibrate`` to the ``twmr-drake`` sub-parsers."""
    description = (
        "Latin-hypercube search (plus local refinement) of the hardware profile's free figures "
        "inside a documented plausible box, scored by the number of agreeing fit experiments "
        f"({', '.join(calibration.DEFAULT_EXPERIMENTS)}) plus a margin; the best candidates "
        "re-scored over noise seeds; the chosen profile's verdicts over seeds for the fit set and "
        f"the held-out validation set ({', '.join(calibration.VALIDATION_SET)}); writes "
        "DIR/calibration.json and DIR/calibration.md."
    )
    p = cli.add_command(subparsers, "calibrate", run, __doc__, description)
    help = (
        "number of candidates simulated (default 120; each is the 4 fit experiments, ~4-8 s of CPU)"
    )
    p.add_argument(
        "--budget",
        type=cli.int_argument(minimum=1, maximum=cli.MAX_BUDGET),
        default=120,
        metavar="N",
        help=help,
    )
    help = "candidate-generator seed (default 0)"
    p.add_argument("--seed", type=cli.seed_argument, default=0, metavar="S", help=help)
    cli.add_workers(p, 2, "worker processes (default 2)")
    cli.add_out(p, "calibration")
    p.add_argument(
        "--sensitivity",
        action="store_true",
        help="afterwards, vary each chosen value alone over 5 grid points of its range (4 runs per "
        "parameter) and report the agreement counts as the values' reasons",
    )
    p.add_argument(
        "--skip-base",
        action="store_true",
        help="do not evaluate the base profile's own values (the result then depends on the base "
        "only through the figures that are not searched)",
    )
    p.add_argument("--no-scan", action="store_true", help="skip the one-at-a-time line scan")
    help = (
        "after the choice, also run the validation experiments for every searched candidate "
        "(never used for the choice): does any value of the box reproduce them?"
    )
    p.add_argument("--post-hoc", action="store_true", help=help)
    p.add_argument(
        "--base",
        default="hardware",
        metavar="PROFILE",
        help="profile whose other figures stay fixed and whose own values are candidate 1: a "
        "built-in name or a YAML path (default hardware; calibration.json keeps it as "
        "base_profile)",
    )
    help = "also write the chosen profile as YAML to PATH"
    p.add_argument("--write-profile", default=None, metavar="PATH", help=help)
    for stage, default, share in (
        ("refine", 0.3, "share of the non-polish budget for the Gaussian refinement"),
        ("polish", 0.2, "share of the budget for the final coordinate search"),
    ):
        help = f"{share} (default {default})"
        p.add_argument(f"--{stage}-fraction", type=float, default=default, metavar="F", help=help)
    p.add_argument(
        "--only",
        default=None,
        metavar="NAME,...",
        help="fit these experiments instead (default: "
        f"{','.join(calibration.DEFAULT_EXPERIMENTS)}); a validation experiment named here is "
        "fitted and no longer reported as validation",
    )
    robust = ",".join(map(str, calibration.ROBUST_SEEDS))
    p.add_argument(
        "--robustness-seeds",
        default=robust,
        metavar="S,...",
        help="sensor-noise seeds to re-run the best candidates with before choosing ('' for none: "
        f"choose the best score; default {robust})",
    )
    help = "how many of the best distinct candidates the robustness check re-runs (default 4)"
    p.add_argument(
        "--robust-top",
        type=cli.int_argument(minimum=1, maximum=cli.MAX_ROBUST_TOP),
        default=4,
        metavar="K",
        help=help,
    )
    help = (
        "the chosen profile's verdicts over sensor-noise seeds 0..N-1 for the fit, validation and "
        "not-fitted experiments, plus the default seed at integrator accuracy / 10 (default "
        f"{len(calibration.VERDICT_SEEDS)}; 0: no verdicts)"
    )
    p.add_argument(
        "--verdict-seeds",
        type=cli.int_argument(minimum=0, maximum=cli.MAX_SEEDS),
        default=len(calibration.VERDICT_SEEDS),
        metavar="N",
        help=help,
    )


def run(args) -> int:
    """Run ``calibrate``: every argument (and the base profile) is checked before the output
    directory is made."""
    cli.check_options(args, "budget", "robust_top", "workers", minimum=1)
    for name in ("seed", "verdict_seeds"):
        if getattr(args, name) < 0:
            flag = "--" + name.replace("_", "-")
            raise cli.CliError(f"{flag} must be non-negative, got {getattr(args, name)}")
    for name in ("refine_fraction", "polish_fraction"):
        if not (0.0 <= getattr(args, name) < 1.0):
            flag = "--" + name.replace("_", "-")
            raise cli.CliError(f"{flag} must be in [0, 1), got {getattr(args, name)}")
    try:
        seeds = [cli.seed_argument(s) for s in str(args.robustness_seeds).split(",") if s.strip()]
        if len(seeds) > cli.MAX_SEEDS:
            raise ValueError
    except (ValueError, argparse.ArgumentTypeError):
        raise cli.CliError(
            f"--robustness-seeds must be at most {cli.MAX_SEEDS} comma-separated integers in [0, "
            f"{cli.MAX_SEED}], got {args.robustness_seeds!r}"
        ) from None
    experiments = calibration.DEFAULT_EXPERIMENTS
    if args.only is not None:
        unknown = "--only: unknown or unsimulated experiment(s)"
        experiments = cli.check_names(
            tuple(cli.comma_list(args.only)), calibration.simulated_experiments(), unknown
        )
    base = load_profile(args.base)  # a HardwareConfigError reaches main
    out = cli.output_directory(args.out)
    result = calibration.search(
        **cli.option_values(
            args, "budget", "seed", "workers", "refine_fraction", "polish_fraction"
        ),
        experiments=experiments,
        base=base,
        include_base=not args.skip_base,
        scan=not args.no_scan,
    )
    result["base_label"] = str(args.base)
    timing = {"search": result["wall_time_s"]}
    if seeds:
        calibration.select_robust(result, seeds, top=args.robust_top, workers=args.workers)
        timing["selection"] = result["robustness"]["wall_time_s"]
    if args.verdict_seeds:
        verdict_seeds = range(args.verdict_seeds)
        calibration.evaluate_chosen(result, seeds=verdict_seeds, workers=args.workers)
        timing["verdicts"] = result["verdicts"]["wall_time_s"]
    if args.post_hoc:
        calibration.post_hoc(result, workers=args.workers)
    if args.sensitivity:
        before = result["wall_time_s"]
        calibration.sensitivity(result, workers=args.workers)
        timing["sensitivity"] = result["wall_time_s"] - before
    result["timing"] = {**timing, **result.get("timing", {})}
    calibration.write_outputs(result, out)
    c = result["chosen"]
    print(
        f"chosen candidate #{c['index'] + 1}: agrees {c['agreeing']}/{len(result['experiments'])} "
        f"fit experiments, score {c['score']:.3f}"
    )
    for name, v in c["values"].items():
        print(f"  {name} = {v if isinstance(v, str) else format(v, '.6g')}")
    for name, v in (result.get("verdicts") or {}).get("experiments", {}).items():
        print(f"  {v['role']:>10} {name}: {v['label']}")
    if args.write_profile:
        path = Path(args.write_profile)
        try:
            files.write_text(
                path,
                f"# Chosen by {calibration.command_line(result)} (see {out / 'calibration.md'})\n"
                + dump_profile(calibration.chosen_profile(result)),
            )
        except OutputError as err:
            raise OutputError(f"--write-profile: {err}") from None
        print(f"wrote {path}")
    print(
        f"wrote {out / 'calibration.json'} and {out / 'calibration.md'} "
        f"({result['wall_time_s']:.0f} s)"
    )
    return 0
