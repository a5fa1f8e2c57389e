"""``twmr-drake run``: a user's own scenario file, its files and report row, its errors; the shared
run writer (io/outputs.py); docs/scenarios.md against the dataclasses; the examples/ files."""

import dataclasses
import json
import re
import shlex
import types
import typing
from pathlib import Path

import numpy as np
import pytest
import yaml

from twmr_drake import scenarios
from twmr_drake.cli.app import main
from twmr_drake.cli.run import file_stem
from twmr_drake.io import outputs
from twmr_drake.io.mcap import read_metadata
from twmr_drake.scenarios import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.yaml"))
DOC = ROOT / "docs" / "scenarios.md"

#: The files ``run`` writes per run (without --html; with --no-mcap, no NAME.mcap).
RUN_FILES = ("{}.png", "{}.npz", "{}.yaml", "{}.mcap", "{}.dot", "run.md", "summary.json")

TINY = """\
name: "my tilt: test/1"
description: "linear, flat, from 0.02 rad"
duration: 1.0
initial_state: [0.0, 0.0, 0.02, 0.0]
controller: !Linear {gains: [-10.0, -13.2218, -35.3382, -3.4504]}
reference: !Regulation {position: 0.0}
"""


def run_cli(argv, capsys):
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# ----------------------------------------------------------------------------- the docs
def _documented_tables() -> dict[str, dict[str, str]]:
    """{class name: {field: default cell}} of the ``<!-- fields: NAME -->`` tables."""
    tables, text = {}, DOC.read_text()
    for match in re.finditer(r"<!-- fields: (\w+) -->\n((?:\|.*\n)+)", text):
        rows = [r for r in match.group(2).splitlines()[2:]]  # after the header and the rule
        fields = {}
        for row in rows:
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", row)[1:-1]]
            fields[cells[0].strip("`")] = cells[2]
        tables[match.group(1)] = fields
    return tables


def _dataclasses_of(cls, seen=None) -> dict:
    """Every dataclass a scenario document can hold, by walking the field types from ``cls``."""
    seen = {} if seen is None else seen
    if cls in seen.values():
        return seen
    seen[cls.__name__] = cls
    for hint in typing.get_type_hints(cls).values():
        stack = [hint]
        while stack:
            t = stack.pop()
            args = typing.get_args(t)
            if args:
                stack.extend(args)
            elif dataclasses.is_dataclass(t):
                _dataclasses_of(t, seen)
    return seen


def _documented_as(cls, tables) -> str:
    """The table documenting ``cls``: its own, or that of the first documented base (a reference
    variant whose fields are those of TrajectoryParams)."""
    return next(base.__name__ for base in cls.__mro__ if base.__name__ in tables)


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()


def test_docs_table_every_scenario_field_with_its_default():
    tables = _documented_tables()
    classes = _dataclasses_of(Scenario)
    assert {"Scenario", "PlantConfig", "TwmrParams", "ResistanceModel", "Push"} <= set(classes)
    used = set()
    for cls in classes.values():
        table = tables[_documented_as(cls, tables)]
        used.add(_documented_as(cls, tables))
        assert list(table) == [f.name for f in dataclasses.fields(cls)], cls.__name__
        for f in dataclasses.fields(cls):
            cell, default = table[f.name], _default(f)
            if dataclasses.is_dataclass(default):
                # A sub-config: its own table; a tagged one names its default's tag.
                assert cell == "—" or cell == f"`!{type(default).__name__} {{}}`", f.name
                continue
            assert yaml.safe_load(cell.strip("`")) == default, f"{cls.__name__}.{f.name}: {cell}"
    assert used == set(tables)  # no table of a class that is not in the schema


def test_docs_name_every_tag_of_the_schema():
    text = DOC.read_text()
    hints = typing.get_type_hints(Scenario)
    for key in ("controller", "reference"):
        for variant in typing.get_args(hints[key]):
            assert f"`!{variant.__name__}`" in text, variant.__name__


# ----------------------------------------------------------------------------- examples
def _example_command(path: Path) -> list[str]:
    """The ``twmr-drake run examples/NAME.yaml ...`` line of an example's header comment."""
    (line,) = [
        line for line in path.read_text().splitlines() if line.startswith("#   twmr-drake run ")
    ]
    argv = shlex.split(line[1:])[1:]
    assert argv[:2] == ["run", f"examples/{path.name}"]
    return argv


def test_there_are_three_or_four_examples_each_loading():
    assert 3 <= len(EXAMPLES) <= 4
    kinds = set()
    for path in EXAMPLES:
        s = load_scenario(path)
        assert file_stem(s.name) == path.stem  # its files are named after the example
        kinds.add(type(s.controller).__name__)
        if "--profile" in _example_command(path):
            kinds.add("hardware")
    assert {"Fuzzy", "Linear", "Smc", "hardware"} <= kinds


#: A short run of every example: the examples' pushes start by 3 s and last 0.1 s.
SHORT = 3.5


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs_and_its_arrays_agree_with_the_summary(path, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)  # the command as written names examples/NAME.yaml
    out = tmp_path / "out"
    argv = _example_command(path) + ["--duration", SHORT, "--out", out]
    code, stdout, err = run_cli(argv, capsys)
    assert code == 0, err
    name = path.stem
    assert sorted(p.name for p in out.iterdir() if p.suffix != ".svg") == sorted(
        f.format(name) for f in RUN_FILES
    )
    assert not [p for p in out.iterdir() if ".tmp" in p.name]
    summary = json.loads((out / "summary.json").read_text())
    source = load_scenario(path)
    seed = int(argv[argv.index("--seed") + 1]) if "--seed" in argv else source.seed
    profile = argv[argv.index("--profile") + 1] if "--profile" in argv else "nominal"
    assert (summary["name"], summary["profile"], summary["seed"]) == (name, profile, seed)
    assert summary["duration"] == SHORT and summary["status"] in stdout

    z = np.load(out / f"{name}.npz")
    assert sorted(z.files) == sorted(outputs.RUN_ARRAYS)
    t, x, theta, u = z["t"], z["state"][:, 0], z["state"][:, 2], z["torque"]
    assert len(t) == len(z["state"]) == len(z["reference"]) == len(u)
    k = summary["metrics"]
    assert k["duration"] == pytest.approx(t[-1]) and k["max_abs_x"] == pytest.approx(
        np.abs(x).max()
    )
    assert k["max_abs_theta"] == pytest.approx(np.abs(theta).max())
    assert k["max_abs_u"] == pytest.approx(np.abs(u).max())
    if summary["status"] == "completed":
        assert t[-1] == pytest.approx(SHORT) and summary["fell_at"] is None
    else:
        assert t[-1] == pytest.approx(summary["fell_at"]) and t[-1] < SHORT

    effective = load_scenario(out / f"{name}.yaml")
    assert effective.duration == SHORT and effective.seed == seed
    if source.push is not None:
        x0 = x[np.searchsorted(t, source.push.start)]
        window = (t >= source.push.start) & (t <= source.push.start + source.push.window)
        assert k["push_displacement"] == pytest.approx(np.abs(x[window] - x0).max())
        assert effective.push.force is not None
        assert summary["push"]["force"] == effective.push.force
        if source.push.displacement is not None:  # solved: the record is in the YAML
            assert effective.push.displacement is None
            assert effective.push.resolved.displacement == source.push.displacement
            assert f"solved for {source.push.displacement:.4g} m" in (out / "run.md").read_text()
    meta = read_metadata(out / f"{name}.mcap")["run"]
    assert (meta["profile"], meta["seed"]) == (profile, str(seed))
    row = (out / "run.md").read_text().splitlines()[-1]
    assert row.startswith(f"| {name} | {profile} | {seed} | {summary['status']} |")


def test_effective_yaml_runs_the_same_run_again(tmp_path, capsys):
    """A displacement push's NAME.yaml carries its solved force: running it again gives the same
    arrays without solving anything."""
    path = ROOT / "examples" / "lqr_slope_push.yaml"
    code, _, err = run_cli(["run", path, "--duration", SHORT, "--out", tmp_path / "a"], capsys)
    assert code == 0, err
    again = tmp_path / "a" / "lqr_slope_push.yaml"
    code, _, err = run_cli(["run", again, "--out", tmp_path / "b", "--no-mcap"], capsys)
    assert code == 0, err
    a, b = (np.load(tmp_path / d / "lqr_slope_push.npz") for d in "ab")
    np.testing.assert_array_equal(a["state"], b["state"])
    assert not (tmp_path / "b" / "lqr_slope_push.mcap").exists()
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["push"]["resolved"]["trials"]


# ----------------------------------------------------------------------------- options
def test_name_default_out_seed_and_html(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tiny.yaml").write_text(TINY)
    code, out, err = run_cli(["run", "tiny.yaml", "--seed", "7", "--no-mcap", "--html"], capsys)
    assert code == 0, err
    stem = "my_tilt_test_1"  # "my tilt: test/1" made safe for a file name
    d = tmp_path / "runs" / stem
    assert sorted(p.name for p in d.iterdir() if p.suffix != ".svg") == sorted(
        [f"{stem}.{ext}" for ext in ("png", "npz", "yaml", "dot", "html")]
        + ["run.md", "summary.json"]
    )
    assert load_scenario(d / f"{stem}.yaml").seed == 7
    code, _, err = run_cli(
        ["run", "tiny.yaml", "--name", "mine", "--out", "o", "--no-mcap"], capsys
    )
    assert code == 0, err
    assert (tmp_path / "o" / "mine.npz").exists()
    assert (
        json.loads((tmp_path / "o" / "summary.json").read_text())["scenario"] == "my tilt: test/1"
    )


@pytest.mark.parametrize(
    "name, stem",
    [
        ("fig7", "fig7"),
        ("a b/c", "a_b_c"),
        ("../up", "up"),
        (".hidden", "hidden"),
        ("///", "scenario"),
    ],
)
def test_file_stem(name, stem):
    assert file_stem(name) == stem


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "text, fragment",
    [
        (None, "scenario file not found: {path}"),
        ("name: x\nbogus: 1\n", "cannot load scenario {path}: bogus: unknown key"),
        ("controller: {gains: [1, 2, 3, 4]}\n", "cannot load scenario {path}: 'controller' needs"),
        ("duration: -1.0\n", "{path} 'scenario': duration must be in (0, 600] s, got -1.0"),
        ("push: {start: 1.0}\n", "push needs push.force [N] or push.displacement [m]"),
        ("duration: [1\n", "cannot load scenario {path}"),
    ],
)
def test_bad_file_is_one_line_naming_the_file(tmp_path, capsys, text, fragment):
    path = tmp_path / "s.yaml"
    if text is not None:
        path.write_text(text)
    code, _, err = run_cli(["run", path, "--out", tmp_path / "out"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("twmr-drake run: error: ") and fragment.format(path=path) in err
    assert not (tmp_path / "out").exists()  # refused before the output directory is made


def test_unreadable_file_is_one_line(tmp_path, capsys, monkeypatch):
    path = tmp_path / "s.yaml"
    path.write_text(TINY)

    def denied(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_text", denied)
    code, _, err = run_cli(["run", path], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert f"cannot read scenario {path}: Permission denied" in err


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["--seed", "-1"], "argument --seed: must be >= 0: '-1'"),
        (["--seed", "1.5"], "argument --seed: not an integer: '1.5'"),
        (["--duration", "0"], "argument --duration: must be positive and finite: '0'"),
        (["--name", "../x"], "argument --name: must be letters, digits"),
        (["--out", " "], "argument --out: must be a directory path, got ' '"),
    ],
)
def test_bad_option_values_exit_2_with_one_line(tmp_path, capsys, extra, fragment):
    (tmp_path / "s.yaml").write_text(TINY)
    with pytest.raises(SystemExit) as exc:
        main(["run", str(tmp_path / "s.yaml"), *extra])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and fragment in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["--duration", "1.5"], "--duration must be at most the scenario's duration 1 s, got 1.5"),
        (["--duration", "0.001"], "--duration 0.001: "),  # shorter than one controller period
        (["--profile", "hardwarez"], "unknown profile hardwarez; known: nominal, hardware"),
    ],
)
def test_bad_overrides_exit_2_naming_the_option(tmp_path, capsys, extra, fragment):
    (tmp_path / "s.yaml").write_text(TINY)
    code, _, err = run_cli(["run", tmp_path / "s.yaml", "--out", tmp_path / "out", *extra], capsys)
    assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_duration_that_cuts_the_push_names_duration(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(TINY + "push: {start: 0.8, force: 1.0, duration: 0.1}\n")
    code, _, err = run_cli(["run", tmp_path / "s.yaml", "--duration", "0.85"], capsys)
    assert code == 2 and "--duration 0.85: " in err and "ends after the run's duration" in err


# ----------------------------------------------------------------------------- io/outputs.py
def test_run_summary_and_markdown_row():
    push = scenarios.Push(start=1.0, force=2.5, duration=0.1)
    result = types.SimpleNamespace(
        scenario=Scenario(name="s", duration=2.0, push=push, seed=4),
        status="fell",
        fell_at=1.25,
        metrics={"max_abs_x": 0.5, "settling_time": None, "zero_crossings_x": 3},
        wall_time=0.5,
        real_time_factor=2.5,
    )
    files = {"png": Path("/somewhere/s.png")}
    summary = outputs.run_summary("s", "hardware", result, files, source="in.yaml")
    assert summary["files"] == {"png": "s.png"} and summary["push"]["force"] == 2.5
    text = outputs.run_markdown(summary)
    header, rule, row = text.strip().splitlines()[-3:]
    assert header == (
        "| run | profile | seed | status | fell_at [s] | max_abs_x | settling_time | "
        "zero_crossings_x | push |"
    )
    assert rule == "|" + "---|" * 9
    assert row == "| s | hardware | 4 | fell | 1.25 | 0.5 | — | 3 | 2.5 N from 1 s for 0.1 s |"


def test_run_writes_what_reproduce_writes_for_the_same_scenario(tmp_path, capsys):
    """One writer (io/outputs.py): a built-in scenario through ``run`` and through reproduce's
    run_experiment gives the same files with the same arrays and effective scenario."""
    from twmr_drake.io.report import run_experiment

    (tmp_path / "a").mkdir()
    run_experiment("fig7", tmp_path / "a", mcap=False)
    path = Path(scenarios.__file__).parent / "fig7.yaml"
    code, _, err = run_cli(["run", path, "--no-mcap", "--out", tmp_path / "b"], capsys)
    assert code == 0, err
    a, b = (sorted(p.name for p in (tmp_path / d).iterdir()) for d in "ab")
    assert sorted(set(b) - set(a)) == ["run.md", "summary.json"] and set(a) <= set(b)
    za, zb = (np.load(tmp_path / d / "fig7.npz") for d in "ab")
    for key in outputs.RUN_ARRAYS:
        np.testing.assert_array_equal(za[key], zb[key])
    assert (tmp_path / "a" / "fig7.yaml").read_text() == (tmp_path / "b" / "fig7.yaml").read_text()
