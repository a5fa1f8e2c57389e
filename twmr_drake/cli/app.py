"""The ``twmr-drake`` command line: thin wrappers over the package's functions.

Each command is a module of this package with ``register(subparsers)`` (adding its parser, whose
``func(args) -> int`` runs it) and ``run(args)``.  :func:`main` turns a library error
(:class:`twmr_drake.errors.TwmrError`) or a bad argument (:class:`~twmr_drake.cli.args.CliError`)
into one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import os
import sys

import matplotlib

from twmr_drake import __version__
from twmr_drake.cli import (
    animate,
    bench,
    calibrate,
    compare,
    design,
    reproduce,
    roa,
    roa_map,
    run,
    sensitivity,
    sweep,
    synthesize,
)
from twmr_drake.cli.args import CliError, Parser
from twmr_drake.errors import TwmrError

__all__ = ["main", "build_parser"]

#: The command modules, in the order of ``twmr-drake --help``.
_COMMAND_MODULES = (
    design,
    reproduce,
    run,
    bench,
    animate,
    compare,
    roa,
    roa_map,
    sweep,
    calibrate,
    sensitivity,
    synthesize,
)


def build_parser() -> Parser:
    """The ``twmr-drake`` parser with every command of :data:`_COMMAND_MODULES`."""
    parser = Parser(
        prog="twmr-drake",
        description="Takagi-Sugeno fuzzy control of an input-coupled two-wheeled robot, on Drake.",
    )
    parser.add_argument(
        "--version",
        action="version",
        version=f"twmr-drake {__version__}",
        help="print the version and exit",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for module in _COMMAND_MODULES:
        module.register(sub)
    return parser


def _one_line(err: Exception) -> str:
    return "; ".join(line.strip() for line in str(err).splitlines() if line.strip()) or repr(err)


def main(argv=None) -> int:
    """Run ``twmr-drake`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    # Files only: the commands draw with Agg, and so do their worker processes (which read
    # MPLBACKEND while the command runs); importing the package never changes a backend.
    matplotlib.use("Agg")
    backend = os.environ.get("MPLBACKEND")
    os.environ["MPLBACKEND"] = "Agg"
    try:
        return _run(argv)
    finally:
        if backend is None:
            os.environ.pop("MPLBACKEND", None)
        else:
            os.environ["MPLBACKEND"] = backend


def _run(argv) -> int:
    """Parse ``argv`` and run its command; typed errors become one line and exit status 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (TwmrError, CliError) as err:
        print(f"twmr-drake {args.command}: error: {_one_line(err)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `twmr-drake roa --json | head`: the reader left
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
