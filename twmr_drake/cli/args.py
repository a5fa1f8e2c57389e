"""What the commands share: the user-error type, the parser of a command (:func:`add_command`),
the options several commands have, argparse value types and checks of the parsed values."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from twmr_drake.analysis.experiments import PROFILES
from twmr_drake.analysis.pool import MAX_WORKERS
from twmr_drake.errors import OutputError
from twmr_drake.io.report import PAPER_EXPERIMENTS
from twmr_drake.scenarios import MAX_DURATION, MAX_SEED

__all__ = [
    "CliError",
    "Parser",
    "add_command",
    "add_out",
    "out_argument",
    "add_profile",
    "check_profile",
    "add_profiles",
    "add_json",
    "add_workers",
    "check_names",
    "check_options",
    "option_values",
    "float_argument",
    "finite_float",
    "int_argument",
    "seed_argument",
    "duration_argument",
    "workers_argument",
    "MAX_REPEATS",
    "MAX_BENCH_SAMPLES",
    "MAX_MONTECARLO_SAMPLES",
    "MAX_CHECK_SAMPLES",
    "MAX_MAP_SAMPLES",
    "MAX_GRID",
    "MAX_HARDWARE_GRID",
    "MAX_SEEDS",
    "MAX_BUDGET",
    "MAX_ROBUST_TOP",
    "experiment_names",
    "check_profiles",
    "comma_list",
    "output_directory",
]


# ----------------------------------------------------------------------------- limits
# Upper bounds of the commands' counts that no library function enforces (every bound of the
# package, with its home: docs/limits.md).  Each command's cost grows linearly with its count.
MAX_REPEATS = 20  # bench --repeats
MAX_BENCH_SAMPLES = 1_000_000  # bench --roa --samples (fast evaluator, ~10^4 trajectories/s)
MAX_MONTECARLO_SAMPLES = 2_000  # bench --roa --montecarlo-samples (Drake, ~40 trajectories/s)
MAX_CHECK_SAMPLES = 100_000  # roa --check --samples
MAX_MAP_SAMPLES = 100_000  # roa-map --samples
MAX_GRID = 1001  # roa-map --grid, nominal profile (batch evaluator: 2 * N^2 runs)
MAX_HARDWARE_GRID = 41  # roa-map --grid under a hardware profile (one Drake run per point)
MAX_SEEDS = 100  # reproduce --seeds, calibrate --verdict-seeds and --robustness-seeds
MAX_BUDGET = 5_000  # calibrate --budget (each candidate ~4-8 s of CPU)
MAX_ROBUST_TOP = 50  # calibrate --robust-top


class CliError(Exception):
    """A bad command-line argument (a value argparse cannot check alone): one line, exit status 2.

    Only the command modules raise it; the library raises :class:`twmr_drake.errors.TwmrError`.
    """


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line and exit status 2, never a traceback."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args=None, namespace=None):
        namespace, extras = super().parse_known_args(args, namespace)
        # argparse gives "--opt=--" as [] without calling the option's type: refuse it.
        for action in self._actions:
            value = getattr(namespace, action.dest, None)
            if action.option_strings and action.nargs is None and action.type is not None:
                if isinstance(value, list) and not value:  # a type's own list is never empty
                    self.error(f"argument {action.option_strings[0]}: expected one value")
        return namespace, extras


def add_command(subparsers, name: str, run, doc: str, description: str | None = None) -> Parser:
    """Add the command ``name``, run by ``run(args) -> int``, to the ``twmr-drake`` sub-parsers.

    ``doc`` is the command module's docstring: the first paragraph, after the "``twmr-drake
    NAME``: " it opens with (and without its final period), is the help of ``twmr-drake --help``;
    the second paragraph, if any, is the description of ``twmr-drake NAME --help`` unless
    ``description`` is given.  Returns the command's parser, for its options.
    """
    paragraphs = [" ".join(par.split()) for par in doc.split("\n\n")]
    prefix = f"``twmr-drake {name}``: "
    if not paragraphs[0].startswith(prefix):
        raise ValueError(f"the docstring of {name} must open with {prefix!r}")
    if description is None and len(paragraphs) > 1:
        description = paragraphs[1]
    summary = paragraphs[0][len(prefix) :].removesuffix(".")
    p = subparsers.add_parser(name, help=summary, description=description)
    p.set_defaults(func=run)
    return p


def out_argument(text: str) -> str:
    """An argparse ``type`` for ``--out``: a path that is not empty or only whitespace ("must be
    a directory path, got ''"); an empty one would silently mean the working directory, or (for
    commands whose ``--out`` is optional) no output at all."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must be a directory path, got {text!r}")
    return text


def add_out(p, default: str | None, help: str | None = None) -> None:
    """``--out DIR`` (checked by :func:`out_argument`), by default "output directory (default
    ./DEFAULT)"."""
    help = help or f"output directory (default ./{default})"
    p.add_argument("--out", type=out_argument, default=default, metavar="DIR", help=help)


def add_profile(p) -> None:
    """``--profile P``, one profile (default nominal); :func:`check_profile` reads it."""
    help = f"model profile: {', '.join(PROFILES)} (default nominal)"
    p.add_argument("--profile", default="nominal", metavar="P", help=help)


def check_profile(profile) -> str:
    """A ``--profile`` value of :func:`add_profile`: a known profile ("unknown profile X; known:
    ...")."""
    return check_profiles([profile])[0]


def add_profiles(p) -> None:
    """``--profile P``, repeatable; :func:`check_profiles` reads it."""
    help = "model profile (repeatable; default nominal)"
    p.add_argument("--profile", action="append", default=None, metavar="P", help=help)


def add_json(p, help: str = "print one JSON object") -> None:
    """``--json``: print JSON instead of text."""
    p.add_argument("--json", action="store_true", help=help)


def add_workers(p, default: int, help: str, type=None) -> None:
    """``--workers W``: worker processes, an integer in [1, MAX_WORKERS] (``type``, default
    :func:`workers_argument`)."""
    type = type or workers_argument
    p.add_argument("--workers", type=type, default=default, metavar="W", help=help)


def check_names(names, known, unknown: str = "unknown", error=None) -> list:
    """``names`` if there is one and each is in ``known``; otherwise ``error`` (default
    :class:`CliError`) "UNKNOWN A, B; known: ...", naming the unknown ones or "(none given)"."""
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise (error or CliError)(
            f"{unknown} {', '.join(bad) or '(none given)'}; known: {', '.join(known)}"
        )
    return names


def check_options(args, *names: str, minimum: int | None = None) -> None:
    """A :class:`CliError` for the first option ``NAME`` (an ``args`` attribute; ``None`` is not
    checked) that is below ``minimum`` ("--NAME must be at least MINIMUM, got V") or, without a
    ``minimum``, not positive ("--NAME must be positive, got V")."""
    for name in names:
        value = getattr(args, name)
        if value is not None and (value < minimum if minimum is not None else not value > 0):
            rule = "positive" if minimum is None else f"at least {minimum}"
            raise CliError(f"--{name.replace('_', '-')} must be {rule}, got {value}")


def option_values(args, *names: str) -> dict:
    """``{name: args.name}``: options passed on by name to the function a command runs."""
    return {name: getattr(args, name) for name in names}


def float_argument(*, positive: bool = False, maximum: float | None = None):
    """An argparse ``type`` for a finite float (optionally > 0, optionally ≤ ``maximum``).

    The error names the rule: "not a number", "must be finite", "must be positive and finite",
    "must be in (0, M]".
    """

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if maximum is not None and not (math.isfinite(value) and 0 < value <= maximum):
            raise argparse.ArgumentTypeError(f"must be in (0, {maximum:g}]: {text!r}")
        if positive and not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"must be positive and finite: {text!r}")
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
        return value

    return parse


#: Any finite float.
finite_float = float_argument()


def int_argument(*, minimum: int | None = None, maximum: int | None = None):
    """An argparse ``type`` for an integer (optionally ≥ ``minimum``, ≤ ``maximum``): "not an
    integer: 'x'", "must be >= M: 'x'", "must be in [M, N]: 'x'"."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if (
            maximum is not None
            and not (minimum is None or minimum <= value)
            or (maximum is not None and value > maximum)
        ):
            raise argparse.ArgumentTypeError(f"must be in [{minimum}, {maximum}]: {text!r}")
        if minimum is not None and value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}: {text!r}")
        return value

    return parse


#: A seed option: an integer in [0, MAX_SEED] (twmr_drake.scenarios.MAX_SEED).
seed_argument = int_argument(minimum=0, maximum=MAX_SEED)

#: A --workers option: an integer in [1, MAX_WORKERS] (twmr_drake.analysis.pool.MAX_WORKERS).
workers_argument = int_argument(minimum=1, maximum=MAX_WORKERS)

#: A simulated duration [s] in (0, MAX_DURATION] (twmr_drake.scenarios.MAX_DURATION).
duration_argument = float_argument(maximum=MAX_DURATION)


def comma_list(text: str) -> list[str]:
    """The non-empty, stripped items of a comma-separated list."""
    return [item.strip() for item in text.split(",") if item.strip()]


def experiment_names(text: str) -> list[str]:
    """An argparse ``type``: a comma-separated subset of the paper's experiments."""
    names = comma_list(text)
    return check_names(
        names, PAPER_EXPERIMENTS, "unknown experiment(s)", argparse.ArgumentTypeError
    )


def check_profiles(profiles) -> tuple:
    """``--profile`` values (repeatable; default nominal), without repeats, each a known profile."""
    return check_names(tuple(dict.fromkeys(profiles or ["nominal"])), PROFILES, "unknown profile")


def output_directory(path) -> Path:
    """``--out``: create the directory (and parents); an :class:`~twmr_drake.errors.OutputError` if
    the path is empty, is a file or cannot be made."""
    if not str(path).strip():
        raise OutputError(f"--out must be a directory path, got {str(path)!r}")
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot create --out {out}: {err.strerror or err}") from None
    return out
