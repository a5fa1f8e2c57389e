import json
import subprocess
import sys

import numpy as np
import pytest

from twmr_drake.cli.app import main


def test_design_table(capsys):
    assert main(["design"]) == 0
    out = capsys.readouterr().out
    assert "k1 = -10.0000  k2 = -13.2218  k3 = -35.3382  k4 = -3.4504" in out
    assert "theta_e = 0.0000 rad" in out


def test_design_json(capsys):
    assert (
        main(
            ["design", "--json", "--slope-deg", "4.3", "--q", "100", "0.1", "900", "1", "--r", "1"]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    for key in (
        "slope_rad",
        "theta_e",
        "tau_s",
        "A",
        "B",
        "K",
        "open_loop_poles",
        "closed_loop_poles",
    ):
        assert key in out
    assert out["theta_e"] == pytest.approx(0.0910, abs=5e-5) and out["tau_s"] == pytest.approx(
        0.1854, abs=5e-5
    )
    assert np.array(out["A"]).shape == (4, 4) and len(out["B"]) == 4 and len(out["K"]) == 4


def test_design_discrete_json(capsys):
    assert main(["design", "--json", "--discrete"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["discrete"] is True and out["closed_loop_zoh_max_abs"] < 1


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["design", "--slope-deg", "abc"], "not a number"),
        (["design", "--slope-deg", "nan"], "must be finite"),
        (["design", "--q", "1", "2"], "expected 4 arguments"),
        (["design", "--bogus"], "unrecognized arguments"),
        ([], "required"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(capsys, argv, fragment):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["design", "--slope-deg", "70"], "no equilibrium"),
        (["design", "--r", "-1"], "R must be positive"),
        (["design", "--q", "1", "-1", "1", "1"], "Q entries"),
    ],
)
def test_bad_values_exit_2_with_one_line(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_module_entry_point_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "twmr_drake", "design", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["K"][0] == pytest.approx(-10.0, abs=1e-4)


def test_version(capsys):
    import twmr_drake

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"twmr-drake {twmr_drake.__version__}"
    assert twmr_drake.__version__ != "0+unknown"  # the installed distribution's version


def test_library_error_is_one_line_and_exit_2(capsys, monkeypatch):
    from twmr_drake.cli import design
    from twmr_drake.errors import TwmrError

    def fails(**kwargs):
        raise TwmrError("weight must be in [0, 1], got 2\n(a second line)")

    monkeypatch.setattr(design, "design_lqr", fails)
    assert main(["design"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("twmr-drake design: error: weight must be in [0, 1], got 2")
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_other_exceptions_are_not_swallowed(monkeypatch):
    from twmr_drake.cli import design

    def fails(**kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(design, "design_lqr", fails)
    with pytest.raises(RuntimeError, match="a bug"):
        main(["design"])


def test_every_option_has_help():
    import argparse

    from twmr_drake.cli.app import build_parser

    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    missing = [
        f"{name} {action.option_strings or action.dest}"
        for name, parser in sub.choices.items()
        for action in parser._actions
        if not action.help
    ]
    assert set(sub.choices) == {
        "design",
        "reproduce",
        "run",
        "bench",
        "animate",
        "compare",
        "roa",
        "roa-map",
        "sweep",
        "calibrate",
        "sensitivity",
        "synthesize",
    }
    assert missing == []


def test_add_command_reads_help_and_description_from_the_docstring():
    import argparse

    from twmr_drake.cli import args as cli

    doc = """``twmr-drake demo``: a demo
    command.

    What it does,
    on two lines.

    Module notes, not printed.
    """
    sub = cli.Parser(prog="twmr-drake").add_subparsers(dest="command")
    p = cli.add_command(sub, "demo", lambda args: 0, doc)
    assert p.description == "What it does, on two lines."
    assert [a.help for a in sub._choices_actions] == ["a demo command"]
    assert p.parse_args([]).func(argparse.Namespace()) == 0
    q = cli.add_command(sub, "demo2", None, "``twmr-drake demo2``: x.", description="given")
    assert q.description == "given" and sub._choices_actions[-1].help == "x"
    with pytest.raises(ValueError, match="must open with"):
        cli.add_command(sub, "other", None, doc)


def test_shared_options_and_checks():
    from twmr_drake.cli import args as cli

    p = cli.Parser(prog="x")
    cli.add_out(p, "results/x")
    cli.add_profiles(p)
    cli.add_json(p)
    cli.add_workers(p, 2, "worker processes (default 2)")
    helps = {a.dest: a.help for a in p._actions}
    assert helps["out"] == "output directory (default ./results/x)"
    args = p.parse_args(["--profile", "hardware", "--profile", "hardware", "--workers", "0"])
    assert args.out == "results/x" and args.json is False and args.profile == ["hardware"] * 2
    assert cli.check_profiles(args.profile) == ("hardware",)
    assert cli.option_values(args, "out", "workers") == {"out": "results/x", "workers": 0}
    with pytest.raises(cli.CliError, match=r"^--workers must be at least 1, got 0$"):
        cli.check_options(args, "workers", minimum=1)
    args.workers, args.duration, args.limit = 1, -1.0, None
    cli.check_options(args, "workers", minimum=1)
    cli.check_options(args, "limit")  # None is not checked
    with pytest.raises(cli.CliError, match=r"^--duration must be positive, got -1.0$"):
        cli.check_options(args, "limit", "duration")
    assert cli.check_names(["a"], ("a", "b")) == ["a"]
    with pytest.raises(cli.CliError, match=r"^unknown thing c, d; known: a, b$"):
        cli.check_names(["a", "c", "d"], ("a", "b"), "unknown thing")
    with pytest.raises(cli.CliError, match=r"\(none given\)"):
        cli.check_names([], ("a", "b"))


def _commands_with_out() -> list[str]:
    import argparse

    from twmr_drake.cli.app import build_parser

    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return [
        name
        for name, parser in sub.choices.items()
        if any("--out" in a.option_strings for a in parser._actions)
    ]


def test_these_commands_have_out():
    assert set(_commands_with_out()) == {
        "reproduce",
        "run",
        "animate",
        "compare",
        "roa",
        "roa-map",
        "sweep",
        "calibrate",
        "sensitivity",
        "synthesize",
    }


@pytest.mark.parametrize("value", ["", "  ", "\t"])
@pytest.mark.parametrize("command", _commands_with_out())
def test_empty_out_is_refused_by_every_command(capsys, command, value):
    # argparse checks --out as it reads it, before the command's other (required) arguments.
    with pytest.raises(SystemExit) as exc:
        main([command, "--out", value])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert f"argument --out: must be a directory path, got {value!r}" in err


@pytest.mark.parametrize("value", ["", "   "])
def test_output_directory_refuses_an_empty_path(value, tmp_path, monkeypatch):
    from twmr_drake.cli import args as cli
    from twmr_drake.errors import OutputError

    monkeypatch.chdir(tmp_path)
    with pytest.raises(OutputError, match=r"^--out must be a directory path, got "):
        cli.output_directory(value)
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def tiny_animation(monkeypatch):
    """animate's built-in scenarios reduced to one, 'tiny' (a 0.5 s regulation run)."""
    import twmr_drake.scenarios as scenarios

    monkeypatch.setattr(scenarios, "builtin_scenario_names", lambda: ["tiny"])
    monkeypatch.setattr(
        scenarios,
        "builtin_scenario",
        lambda name: scenarios.Scenario(
            name=name, duration=0.5, initial_state=[0.0, 0.0, 0.02, 0.0], seed=3
        ),
    )


@pytest.mark.parametrize("profile", ["nominal", "hardware"])
def test_animate_profile(tmp_path, capsys, tiny_animation, profile):
    from twmr_drake.io.mcap import read_mcap, read_metadata

    out = tmp_path / "anim"
    assert main(["animate", "tiny", "--profile", profile, "--out", str(out), "--mcap"]) == 0
    assert f"{profile}, completed" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["tiny.html", "tiny.mcap"]
    meta = read_metadata(out / "tiny.mcap")["run"]
    assert (meta["profile"], meta["seed"]) == (profile, "3")
    # Only the hardware profile's sensors are logged: the run used the profile asked for.
    sensors = read_mcap(out / "tiny.mcap").get("/twmr/sensors", {}).get("log_time", [])
    assert (len(sensors) > 0) == (profile == "hardware")


def test_animate_unknown_profile_makes_no_directory(tmp_path, capsys, tiny_animation):
    assert main(["animate", "tiny", "--profile", "hardwarez", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "unknown profile hardwarez; known: nominal, hardware" in err
    assert not (tmp_path / "x").exists()
