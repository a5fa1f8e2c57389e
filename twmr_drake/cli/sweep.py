"""``twmr-drake sweep``: robustness sweep: success rate per controller over parameter errors x
initial states.

Monte Carlo over parameter errors (YAML: normal/uniform, relative or absolute, seeded) and initial
states; success rate (settled) per controller with Wilson 95% intervals.  Writes DIR/sweep.json,
DIR/sweep.md, DIR/sweep_config.yaml and DIR/sweep.png.
"""

from __future__ import annotations

import importlib.util

from twmr_drake.analysis import sweeps
from twmr_drake.cli import args as cli
from twmr_drake.io.plotting import plot_sweep
from twmr_drake.model.serialize import json_text

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add ``sweep`` to the ``twmr-drake`` sub-parsers."""
    p = cli.add_command(subparsers, "sweep", run, __doc__)
    help = f"sweep config (default {sweeps.DEFAULT_CONFIG_PATH.name})"
    p.add_argument("--config", default=None, metavar="YAML", help=help)
    for flag, type, metavar, what in (
        (
            "--samples",
            cli.int_argument(minimum=1, maximum=sweeps.MAX_SAMPLES),
            "N",
            "samples per controller",
        ),
        ("--seed", cli.seed_argument, "S", "seed"),
        ("--controllers", None, "NAME,...", "subset of controllers"),
    ):
        help = f"{what} (overrides the config)"
        p.add_argument(flag, type=type, default=None, metavar=metavar, help=help)
    help = "local processes (default) or Dask"
    p.add_argument("--backend", choices=("local", "dask"), default="local", help=help)
    help = "Dask scheduler address (tcp://host:8786); default: a LocalCluster on 127.0.0.1"
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help=help)
    cli.add_workers(p, 2, "worker processes (default 2)")
    cli.add_out(p, None, "write sweep.json, sweep.md, sweep_config.yaml and sweep.png here")
    cli.add_json(p, "print the summary as JSON (without per-sample outcomes)")


def run(args) -> int:
    """Run ``sweep``: the config (with the overrides) and --out are checked before the long run."""
    cli.check_options(args, "samples", "workers", minimum=1)
    if args.seed is not None and args.seed < 0:
        raise cli.CliError(f"--seed must be >= 0, got {args.seed}")
    if args.scheduler and args.backend != "dask":
        raise cli.CliError("--scheduler needs --backend dask")
    config = sweeps.load_config(args.config)  # a SweepConfigError reaches main
    if args.samples is not None:
        config.samples = args.samples
    if args.seed is not None:
        config.seed = args.seed
    if args.controllers is not None:
        config.controllers = cli.comma_list(args.controllers)
    config = sweeps.validate_config(config, where="sweep config (with the command-line overrides)")
    out = cli.output_directory(args.out) if args.out else None  # made before the long run
    if args.backend == "dask" and importlib.util.find_spec("distributed") is None:
        raise cli.CliError(
            "--backend dask needs dask[distributed] (pip install 'twmr_drake[dask]')"
        )
    try:
        summary = sweeps.run_sweep(
            config, backend=args.backend, workers=args.workers, scheduler=args.scheduler
        )
    except OSError as err:  # e.g. an unreachable --scheduler
        raise cli.CliError(f"sweep failed: {err}") from None
    if out is not None:
        sweeps.write_sweep(summary, out)
        profile = config.hardware_profile if config.model == "hardware" else config.model
        plot_sweep(summary, out / "sweep.png", profile=profile)
    brief = {k: v for k, v in summary.items() if k not in ("outcomes", "config")}
    if args.json:
        print(json_text(brief, indent=2))
    else:
        print(sweeps.format_table(summary), end="")
        if out is not None:
            print(f"wrote {out}/sweep.json, sweep.md, sweep_config.yaml, sweep.png")
    return 0
