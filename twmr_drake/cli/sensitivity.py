"""``twmr-drake sensitivity``: what decides each hardware verdict: OAT flip points and Morris
screening of the hardware profile's free parameters.

Vary the hardware profile's free parameters over their plausible ranges (the calibration box):
each alone over a grid (where does each experiment's verdict flip?) and all together along Morris
trajectories (mu* and sigma of each experiment's margin). Writes DIR/sensitivity.json,
DIR/sensitivity.md and DIR/sensitivity.png.

The study is :mod:`twmr_drake.analysis.sensitivity`.
"""

from __future__ import annotations

import matplotlib

from twmr_drake.analysis.calibration import simulated_experiments, validate_box
from twmr_drake.analysis.sensitivity import (
    DEFAULT_BOX,
    DEFAULT_EXPERIMENTS,
    DEFAULT_POINTS,
    DEFAULT_TRAJECTORIES,
    MAX_POINTS,
    MAX_TRAJECTORIES,
    MAX_WORKERS,
    parameter_names,
    select_parameters,
    study,
    summary,
)
from twmr_drake.cli.args import (
    CliError,
    add_command,
    add_json,
    add_out,
    add_workers,
    check_names,
    comma_list,
    int_argument,
    output_directory,
)
from twmr_drake.hardware.system import load_profile
from twmr_drake.io.sensitivity_plots import write_sensitivity
from twmr_drake.model.serialize import json_text
from twmr_drake.scenarios import MAX_SEED

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add ``sensitivity`` to the ``twmr-drake`` sub-parsers."""
    p = add_command(subparsers, "sensitivity", run, __doc__)
    p.add_argument(
        "--profile",
        default="hardware",
        metavar="PROFILE",
        help="profile perturbed, its values held in the one-at-a-time sweeps: a built-in name or "
        "a YAML path (default hardware)",
    )
    p.add_argument(
        "--params",
        default=None,
        metavar="NAME,...",
        help="parameters varied (default: all of the calibration box: "
        f"{', '.join(parameter_names(DEFAULT_BOX))})",
    )
    p.add_argument(
        "--experiments",
        default=None,
        metavar="NAME,...",
        help=f"experiments judged (default {','.join(DEFAULT_EXPERIMENTS)}; any simulated "
        "experiment)",
    )
    counts = (
        (
            "--points",
            DEFAULT_POINTS,
            "K",
            f"one-at-a-time grid points per parameter, 2-{MAX_POINTS} (default {DEFAULT_POINTS}: "
            "0, 1/4, 1/2, 3/4, 1 of the range, log-spaced where the box says log)",
        ),
        (
            "--trajectories",
            DEFAULT_TRAJECTORIES,
            "R",
            f"Morris trajectories, 0-{MAX_TRAJECTORIES}, each parameters + 1 runs (default "
            f"{DEFAULT_TRAJECTORIES}; 0: no Morris screening)",
        ),
        (
            "--seed",
            0,
            "S",
            "seed of the Morris sample and its bootstrap confidence intervals, >= 0 (default 0)",
        ),
        (
            "--noise-seed",
            0,
            "N",
            "sensor-noise seed of every simulation, >= 0 (default 0, the scenarios' own seed)",
        ),
    )
    for option, default, metavar, help in counts:
        p.add_argument(option, type=int_argument(), default=default, metavar=metavar, help=help)
    help = f"worker processes, 1-{MAX_WORKERS} (default 2; 1: this process)"
    add_workers(p, 2, help, type=int_argument())
    add_out(p, "sensitivity")
    add_json(p, "print a JSON summary (flip points, Morris indices) on stdout instead of the text")


def _bounded(option: str, value: int, low: int, high: int) -> None:
    if not low <= value <= high:
        raise CliError(f"{option} must be in [{low}, {high}], got {value}")


def run(args) -> int:
    """Run ``sensitivity``: every argument (and the profile) is checked before the output directory
    is made and the simulations start."""
    _bounded("--points", args.points, 2, MAX_POINTS)
    _bounded("--trajectories", args.trajectories, 0, MAX_TRAJECTORIES)
    _bounded("--workers", args.workers, 1, MAX_WORKERS)
    _bounded("--seed", args.seed, 0, MAX_SEED)
    _bounded("--noise-seed", args.noise_seed, 0, MAX_SEED)
    box = DEFAULT_BOX
    if args.params is not None:
        names = comma_list(args.params)
        check_names(names, parameter_names(DEFAULT_BOX), "--params: unknown parameter(s)")
        box = select_parameters(names)
    experiments = DEFAULT_EXPERIMENTS
    if args.experiments is not None:
        experiments = tuple(dict.fromkeys(comma_list(args.experiments)))
        unknown = "--experiments: unknown or unsimulated experiment(s)"
        check_names(experiments, simulated_experiments(), unknown)
    profile = load_profile(args.profile)  # a HardwareConfigError reaches main
    validate_box(box, profile)  # a CalibrationError (e.g. a field the profile leaves null) too
    out = output_directory(args.out)
    matplotlib.use("Agg")  # files only
    result = study(
        box,
        profile=profile,
        experiments=experiments,
        points=args.points,
        trajectories=args.trajectories,
        seed=args.seed,
        noise_seed=args.noise_seed,
        workers=args.workers,
    )
    result["profile"] = str(args.profile)
    paths = write_sensitivity(result, out)
    if args.json:
        print(json_text({**summary(result), "files": [str(p) for p in paths]}, indent=2))
        return 0
    flips = sum(
        len(s["experiments"][n]["flips"]) for s in result["oat"].values() for n in experiments
    )
    print(
        f"{result['simulations']} simulations in {result['wall_time_s']:.0f} s: {flips} verdict "
        f"flip(s) in the one-at-a-time sweeps"
        + (
            f"; Morris ranking {', '.join(result['morris']['overall_ranking'][:3])}"
            if result["morris"]
            else ""
        )
    )
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0
