"""``twmr-drake run``: simulate your own scenario file and write its figure, arrays, logs and
report row.

Run the typed scenario SCENARIO.yaml (the schema: docs/scenarios.md; examples: examples/) under a
model profile and write DIR/NAME.png, NAME.npz, NAME.yaml (the effective scenario), NAME.mcap,
NAME.dot, optionally NAME.html, and run.md and summary.json (status, fall time, the standard
metrics and the push).

The files are those ``reproduce`` writes per experiment (``twmr_drake.io.outputs``).  NAME is the
scenario's ``name`` made safe for a file name, or ``--name``.
"""

from __future__ import annotations

import argparse
import dataclasses
import re

from twmr_drake.cli import args as cli
from twmr_drake.errors import ScenarioError
from twmr_drake.io.outputs import run_summary, write_run_files, write_run_report
from twmr_drake.scenarios import load_scenario, validate_scenario
from twmr_drake.sim.diagram import make_closed_loop
from twmr_drake.sim.runner import simulate

__all__ = ["register", "run", "file_stem"]

#: What a file stem may hold; anything else in a scenario's name becomes "_".
_STEM_CHARACTERS = "A-Za-z0-9_.-"


def file_stem(name: str) -> str:
    """``name`` made safe for a file name: each run of characters other than letters, digits,
    ``_``, ``.`` and ``-`` becomes one ``_``, leading dots and separators are dropped (no hidden
    file); "scenario" if nothing is left."""
    stem = re.sub(f"[^{_STEM_CHARACTERS}]+", "_", name).lstrip("._-")
    return stem or "scenario"


def _name_argument(text: str) -> str:
    """``--name``: a non-empty file stem as it is (a name that is not one is refused, not
    changed)."""
    if not text or text != file_stem(text):
        raise argparse.ArgumentTypeError(
            f"must be letters, digits, '_', '.' or '-' (not starting with '.', '_' or '-'), "
            f"got {text!r}"
        )
    return text


def register(subparsers) -> None:
    """Add ``run SCENARIO [--profile P] [--seed N] [--duration S] [--name NAME] [--out DIR]
    [--no-mcap] [--html]`` to the ``twmr-drake`` sub-parsers."""
    p = cli.add_command(subparsers, "run", run, __doc__)
    p.add_argument(
        "scenario",
        metavar="SCENARIO.yaml",
        help="a scenario file (the same typed YAML as twmr_drake/scenarios/*.yaml)",
    )
    cli.add_profile(p)
    p.add_argument(
        "--seed",
        type=cli.int_argument(minimum=0),
        default=None,
        metavar="N",
        help="sensor-noise seed, a non-negative integer (default: the scenario's seed)",
    )
    p.add_argument(
        "--duration",
        type=cli.float_argument(positive=True),
        default=None,
        metavar="S",
        help="simulate only the first S seconds, 0 < S <= the scenario's duration (default: all)",
    )
    p.add_argument(
        "--name",
        type=_name_argument,
        default=None,
        metavar="NAME",
        help="the files' name (default: the scenario's name, made safe for a file name)",
    )
    cli.add_out(p, None, "output directory, created if missing (default ./runs/NAME)")
    p.add_argument("--no-mcap", action="store_true", help="do not write DIR/NAME.mcap")
    p.add_argument("--html", action="store_true", help="also write DIR/NAME.html (Meshcat)")


def _load(path: str):
    """The scenario file, loaded and validated; a file that cannot be read is one line too."""
    try:
        return load_scenario(path)  # a ScenarioError names the file and the field
    except (OSError, UnicodeDecodeError) as err:  # e.g. no permission, not text
        reason = getattr(err, "strerror", None) or err
        raise ScenarioError(f"cannot read scenario file {path}: {reason}") from None


def _overrides(scenario, seed: int | None, duration: float | None):
    """The scenario with ``--seed`` and ``--duration`` applied (checked again, the error naming
    the option)."""
    if seed is not None:
        scenario = dataclasses.replace(scenario, seed=seed)
    if duration is not None:
        if duration > scenario.duration:
            raise cli.CliError(
                f"--duration must be at most the scenario's duration {scenario.duration:g} s, "
                f"got {duration:g}"
            )
        try:
            scenario = validate_scenario(dataclasses.replace(scenario, duration=duration))
        except ScenarioError as err:
            raise cli.CliError(f"--duration {duration:g}: {err}") from None
    return scenario


def run(args) -> int:
    """Run ``run``: the options and the scenario are checked before the output directory is
    made."""
    profile = cli.check_profile(args.profile)
    scenario = _overrides(_load(args.scenario), args.seed, args.duration)
    name = args.name or file_stem(scenario.name)
    out = cli.output_directory(args.out if args.out is not None else f"runs/{name}")
    loop = make_closed_loop(scenario, hardware=profile)  # a displacement push is solved here
    result = simulate(loop.scenario, closed_loop=loop)
    files = write_run_files(
        out,
        name,
        result,
        diagram=loop.diagram,
        profile=profile,
        mcap=not args.no_mcap,
        html=args.html,
    )
    summary = run_summary(name, profile, result, files, source=str(args.scenario))
    report = write_run_report(out, summary)
    fell = f" at {result.fell_at:.2f} s" if result.fell_at is not None else ""
    print(
        f"{name} ({profile}, seed {result.scenario.seed}): {result.status}{fell}, "
        f"{result.real_time_factor:.0f}x real time"
    )
    print(f"wrote {', '.join(p.name for p in [*files.values(), *report.values()])} in {out}")
    return 0
