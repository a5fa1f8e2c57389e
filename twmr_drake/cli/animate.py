"""``twmr-drake animate``: simulate a built-in scenario and write a Meshcat animation
(DIR/NAME.html).

Simulate the built-in scenario NAME under a model profile (--profile nominal or hardware) and write
DIR/NAME.html: a self-contained Meshcat recording of the robot that plays in any browser.
"""

from __future__ import annotations

from twmr_drake import scenarios
from twmr_drake.cli import args as cli
from twmr_drake.io.animation import DEFAULT_FPS, write_animation_html
from twmr_drake.io.mcap import write_mcap
from twmr_drake.sim.runner import simulate

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add ``animate NAME [--profile P] [--out DIR] [--fps F] [--mcap]`` to the ``twmr-drake``
    sub-parsers."""
    p = cli.add_command(subparsers, "animate", run, __doc__)
    help = "a built-in scenario (twmr_drake.scenarios.builtin_scenario_names())"
    p.add_argument("name", metavar="NAME", help=help)
    cli.add_profile(p)
    cli.add_out(p, ".", "output directory, created if missing (default .)")
    p.add_argument(
        "--fps",
        type=cli.float_argument(maximum=240.0),
        default=DEFAULT_FPS,
        metavar="F",
        help=f"frames per second of the recording (default {DEFAULT_FPS:g})",
    )
    p.add_argument("--mcap", action="store_true", help="also write DIR/NAME.mcap (Foxglove log)")


def run(args) -> int:
    """Run ``animate``; an unknown NAME or profile is refused before the output directory is
    made."""
    names = scenarios.builtin_scenario_names()
    if args.name not in names:
        raise cli.CliError(f"unknown scenario {args.name!r}; known: {', '.join(names) or '(none)'}")
    profile = cli.check_profile(args.profile)
    out = cli.output_directory(args.out)
    scenario = scenarios.builtin_scenario(args.name)  # a ScenarioError reaches main
    # The animation needs no metrics.
    result = simulate(scenario, hardware=profile, compute_metrics=False)
    html = write_animation_html(result, out / f"{args.name}.html", fps=args.fps)
    print(
        f"{html}  ({html.stat().st_size / 1e6:.1f} MB; {profile}, {result.status}, "
        f"{result.t[-1]:g} s)"
    )
    if args.mcap:
        log = write_mcap(out / f"{args.name}.mcap", result, profile=profile)
        print(f"{log}  ({log.stat().st_size / 1e6:.2f} MB)")
    return 0
