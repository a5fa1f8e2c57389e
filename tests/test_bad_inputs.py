"""The reliability contract: every bad input ends in one clear error, in bounded time.

A command given a bad value exits with status 2 and exactly one line on stderr that names the
option or field (never a traceback, never a Drake abort); a public function raises the specific
:class:`~twmr_drake.errors.TwmrError` subclass naming the field.  The bounds themselves are listed
in docs/limits.md (checked against the constants by ``test_limits_doc_matches_the_constants``).
"""

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from twmr_drake import design_lqr
from twmr_drake.analysis.batch import MAX_BATCH_SAMPLES, BatchLoop
from twmr_drake.analysis.roa.certificates import load_certificate_data
from twmr_drake.analysis.sweeps import load_config_text
from twmr_drake.cli.app import main
from twmr_drake.errors import (
    CertificateError,
    DesignError,
    HardwareConfigError,
    LogReadError,
    ScenarioError,
    SimulationError,
    SweepConfigError,
)
from twmr_drake.hardware.system import PROFILE_DIR, load_profile
from twmr_drake.scenarios import Scenario, Trajectory, load_scenario, load_scenario_text
from twmr_drake.sim import integrator, runner
from twmr_drake.sim.diagram import make_closed_loop
from twmr_drake.sim.runner import simulate

#: Each case's wall-clock bound [s] (the checks run before any simulation).
CASE_SECONDS = 10.0

ROOT = Path(__file__).resolve().parents[1]


def _run_main(argv):
    """(exit status, stderr lines) of ``main(argv)``, whether it returns or raises SystemExit."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code


# ------------------------------------------------------------------------------------ commands
#: (argv, fragment of the one stderr line).  "{tmp}" is the test's temporary directory.
CLI_CASES = [
    # design: the period, the weights, the slope (the discrete Riccati cases also in a subprocess)
    (["design", "--period", "0"], "period must be in [0.0001, 0.2] s"),
    (["design", "--period", "-1"], "period must be in"),
    (["design", "--period", "nan"], "--period: must be finite"),
    (["design", "--period", "inf"], "--period: must be finite"),
    (["design", "--discrete", "--period", "1e12"], "period must be in"),
    (["design", "--period", "abc"], "--period: not a number"),
    (["design", "--discrete", "--period", "2"], "period must be in"),
    (["design", "--r", "0"], "R must be in [1e-06, 1e+06]"),
    (["design", "--r", "1e300"], "R must be in"),
    (["design", "--q", "0", "0", "0", "0"], "not detectable"),
    (["design", "--q", "1e300", "1", "1", "1"], "Q entries must each be 0 or in"),
    (["design", "--discrete", "--q", "0", "0", "1", "0"], "not detectable"),
    (
        ["design", "--discrete", "--q", "1e-6", "0", "1e-6", "0", "--r", "1e6"],
        "not stable in practice",
    ),
    (["design", "--slope-deg", "1e12"], "slope must lie in"),
    # bench
    (["bench", "--repeats", "0"], "--repeats: must be in [1, 20]"),
    (["bench", "--repeats", "1e12"], "--repeats: not an integer"),
    (["bench", "--repeats", "1000"], "--repeats: must be in [1, 20]"),
    (["bench", "--only=--"], "--only: expected one value"),
    (["bench", "--roa", "--samples", "1000000000000"], "--samples: must be in [1, 1000000]"),
    (["bench", "--roa", "--montecarlo-samples", "-1"], "--montecarlo-samples: must be in"),
    (["bench", "--roa", "--workers", "0"], "--workers: must be in [1, 32]"),
    (["bench", "--roa", "--workers", "1000"], "--workers: must be in [1, 32]"),
    # roa
    (["roa", "--controller", "lqr", "--samples", "1"], "--samples: must be in [2, 100000]"),
    (["roa", "--controller", "lqr", "--samples", "10000000"], "--samples: must be in"),
    (["roa", "--controller", "lqr", "--torque-limit", "nan"], "--torque-limit: must be positive"),
    (["roa", "--controller", "lqr", "--torque-limit", "0"], "--torque-limit: must be positive"),
    # roa-map
    (["roa-map", "--controller", "lqr", "--grid", "0"], "--grid: must be in [2, 1001]"),
    (["roa-map", "--controller", "lqr", "--grid", "100000"], "--grid: must be in [2, 1001]"),
    (["roa-map", "--controller", "lqr", "--grid", "1e12"], "--grid: not an integer"),
    (["roa-map", "--controller", "lqr", "--grid=--"], "--grid: expected one value"),
    (
        ["roa-map", "--controller", "lqr", "--grid", "100", "--profile", "hardware"],
        "--grid must be at most 41 under a hardware profile",
    ),
    (["roa-map", "--controller", "lqr", "--duration", "0"], "--duration: must be in (0, 600]"),
    (["roa-map", "--controller", "lqr", "--duration", "1e12"], "--duration: must be in"),
    (["roa-map", "--controller", "lqr", "--duration", "nan"], "--duration: must be in"),
    (["roa-map", "--controller", "lqr", "--samples", "-1"], "--samples: must be in"),
    (["roa-map", "--controller", "lqr", "--samples", "1000000000000"], "--samples: must be in"),
    (["roa-map", "--controller", "lqr", "--seed", "-1"], "--seed: must be in [0, 4294967295]"),
    (["roa-map", "--controller", "lqr", "--seed", "1.7"], "--seed: not an integer"),
    (["roa-map", "--controller", "lqr", "--seed", "abc"], "--seed: not an integer"),
    (["roa-map", "--controller", "lqr", "--workers", "0"], "--workers: must be in"),
    (["roa-map", "--controller", "lqr", "--torque-limit", "-1"], "--torque-limit: must be"),
    (
        ["roa-map", "--controller", "lqr", "--certificate", "{tmp}/nan_rho.json"],
        "rho must be a finite number",
    ),
    # sweep
    (["sweep", "--samples", "0"], "--samples: must be in [1, 100000]"),
    (["sweep", "--samples", "1000000"], "--samples: must be in [1, 100000]"),
    (["sweep", "--samples", "1e12"], "--samples: not an integer"),
    (["sweep", "--seed", "-1"], "--seed: must be in [0, 4294967295]"),
    (["sweep", "--seed", "1.7"], "--seed: not an integer"),
    (["sweep", "--workers", "1000"], "--workers: must be in [1, 32]"),
    (["sweep", "--config", "{tmp}/dup.yaml"], "the key 'samples' is given twice"),
    (["sweep", "--config", "{tmp}/binary.yaml"], "not UTF-8 text"),
    # calibrate
    (["calibrate", "--budget", "0"], "--budget: must be in [1, 5000]"),
    (["calibrate", "--budget", "100000"], "--budget: must be in [1, 5000]"),
    (["calibrate", "--seed", "-1"], "--seed: must be in [0, 4294967295]"),
    (["calibrate", "--verdict-seeds", "1000"], "--verdict-seeds: must be in [0, 100]"),
    (["calibrate", "--robust-top", "0"], "--robust-top: must be in [1, 50]"),
    (["calibrate", "--robustness-seeds", "-1"], "--robustness-seeds must be at most 100"),
    (["calibrate", "--robustness-seeds", "1.7"], "--robustness-seeds must be"),
    (["calibrate", "--refine-fraction", "nan"], "--refine-fraction must be in [0, 1)"),
    (["calibrate", "--polish-fraction", "1.5"], "--polish-fraction must be in [0, 1)"),
    (["calibrate", "--base", "{tmp}/truncated.yaml"], "does not end with a newline"),
    # reproduce
    (["reproduce", "--seeds", "0"], "--seeds: must be in [1, 100]"),
    (["reproduce", "--seeds", "1000"], "--seeds: must be in [1, 100]"),
    (["reproduce", "--workers", "0"], "--workers: must be in [1, 32]"),
    (["reproduce", "--workers", "abc"], "--workers: not an integer"),
    # sensitivity
    (["sensitivity", "--points", "1"], "--points must be in [2, 21]"),
    (["sensitivity", "--points", "1000000"], "--points must be in [2, 21]"),
    (["sensitivity", "--trajectories", "-1"], "--trajectories must be in [0, 50]"),
    (["sensitivity", "--seed", "-1"], "--seed must be in"),
    (["sensitivity", "--workers", "1000"], "--workers must be in [1, 32]"),
    (["sensitivity", "--profile", "{tmp}/missing_section.yaml"], "lacks the section(s)"),
    # animate
    (["animate", "fig18", "--fps", "0"], "--fps: must be in (0, 240]"),
    (["animate", "fig18", "--fps", "1e12"], "--fps: must be in (0, 240]"),
    (["animate", "fig18", "--fps", "nan"], "--fps: must be in (0, 240]"),
    (["animate", "nosuch"], "unknown scenario 'nosuch'"),
]

#: The commands that write an output directory get one inside the temporary directory.
_WITH_OUT = ("roa-map", "sweep", "calibrate", "reproduce", "sensitivity", "animate")


@pytest.fixture
def bad_files(tmp_path):
    """The damaged files the cases read, in ``tmp_path``."""
    hardware = (PROFILE_DIR / "hardware.yaml").read_text()
    (tmp_path / "truncated.yaml").write_text(hardware[: len(hardware) // 2])
    lines = hardware.splitlines(keepends=True)
    (tmp_path / "missing_section.yaml").write_text("".join(lines[:100]))
    (tmp_path / "dup.yaml").write_text("samples: 10\nsamples: 20\n")
    (tmp_path / "binary.yaml").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00")
    cert = {"controller": "lqr", "S": np.eye(4).tolist(), "rho": float("nan")}
    (tmp_path / "nan_rho.json").write_text(json.dumps(cert))
    return tmp_path


@pytest.mark.parametrize("argv, fragment", CLI_CASES, ids=[" ".join(a) for a, _ in CLI_CASES])
def test_command_bad_value_exits_2_with_one_line(argv, fragment, bad_files, capsys):
    argv = [a.replace("{tmp}", str(bad_files)) for a in argv]
    if argv[0] in _WITH_OUT:
        argv += ["--out", str(bad_files / "out")]
    start = time.perf_counter()
    code = _run_main(argv)
    elapsed = time.perf_counter() - start
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert fragment in lines[0]
    assert elapsed < CASE_SECONDS
    assert not (bad_files / "out").exists()  # refused before anything is written


# ---------------------------------------------------------------- cases that used to kill Python
#: Inputs that made Drake's discrete Riccati solver abort the interpreter (no exception, no line).
KILLING_CASES = [
    (["design", "--discrete", "--period", "10"], "period must be in"),
    (["design", "--discrete", "--period", "100"], "period must be in"),
    (["design", "--discrete", "--period", "1e-300"], "period must be in"),
    (["design", "--discrete", "--period", "1e6"], "period must be in"),
    (["design", "--discrete", "--q", "0", "0", "0", "0"], "not detectable"),
    (["design", "--discrete", "--q", "1e-300", "1e-300", "1e-300", "1e-300"], "Q entries"),
]


def test_formerly_killing_design_exits_2_in_a_subprocess():
    """The first case as the command a user runs; a process that aborts has no status 2."""
    argv, fragment = KILLING_CASES[0]
    proc = subprocess.run(
        [sys.executable, "-m", "twmr_drake", *argv], capture_output=True, text=True, timeout=120
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and fragment in lines[0], proc.stderr


_KILLING_SCRIPT = """
import contextlib, io, json, sys
from twmr_drake import design_lqr
from twmr_drake.cli.app import main
from twmr_drake.errors import DesignError
out = []
for argv in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    out.append([code, err.getvalue().strip().splitlines()])
for kw in ({"period": 10.0}, {"q": (0, 0, 1, 0)}, {"q": (0, 0, 0, 0)}):
    try:
        design_lqr(discrete=True, **kw)
        out.append("no error")
    except DesignError as err:
        out.append(str(err))
print(json.dumps(out))
"""


def test_formerly_killing_inputs_exit_2_in_one_subprocess():
    """Every formerly killing input, CLI and API, in one fresh process (one pydrake import)."""
    argvs = [argv for argv, _ in KILLING_CASES]
    proc = subprocess.run(
        [sys.executable, "-c", _KILLING_SCRIPT, json.dumps(argvs)],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr  # an abort inside Drake would end it with SIGABRT
    results = json.loads(proc.stdout)
    for (code, lines), (argv, fragment) in zip(results, KILLING_CASES):
        assert code == 2 and len(lines) == 1 and fragment in lines[0], (argv, lines)
    api = results[len(KILLING_CASES) :]
    assert "period must be in" in api[0] and all("not detectable" in m for m in api[1:])


# ------------------------------------------------------------------------------- the public API
def _scenario_file(tmp_path, text: str, name="s.yaml", binary: bytes | None = None) -> Path:
    path = tmp_path / name
    if binary is not None:
        path.write_bytes(binary)
    else:
        path.write_text(text)
    return path


def _fig18():
    return load_scenario(ROOT / "twmr_drake" / "scenarios" / "fig18.yaml")


#: (id, call(tmp_path), error class, regex naming the field).
API_CASES = [
    # design_lqr
    ("design period 10", lambda t: design_lqr(discrete=True, period=10.0), DesignError, "period"),
    ("design period nan", lambda t: design_lqr(period=float("nan")), DesignError, "period"),
    ("design period str", lambda t: design_lqr(period="abc"), DesignError, "period"),
    ("design r huge", lambda t: design_lqr(r=1e300), DesignError, r"R must be in"),
    ("design r str", lambda t: design_lqr(r="x"), DesignError, r"R must be a number"),
    ("design q nan", lambda t: design_lqr(q=(np.nan, 1, 1, 1)), DesignError, "Q entries"),
    ("design q 3", lambda t: design_lqr(q=(1, 1, 1)), DesignError, "Q must have 4"),
    (
        "design q undetectable",
        lambda t: design_lqr(discrete=True, q=(0, 0, 1, 0)),
        DesignError,
        "not detectable",
    ),
    (
        "design weights apart",
        lambda t: design_lqr(q=(1e-6, 0, 1e-6, 0), r=1e6, discrete=True),
        DesignError,
        "not stable in practice",
    ),
    ("design slope", lambda t: design_lqr(slope=2.0), DesignError, "slope"),
    # scenario text: types, duplicates, tags, shapes
    ("seed 1.7", lambda t: load_scenario_text("seed: 1.7"), ScenarioError, r"seed: must be an int"),
    ("seed -1", lambda t: load_scenario_text("seed: -1"), ScenarioError, r"seed must be an int"),
    ("seed abc", lambda t: load_scenario_text("seed: abc"), ScenarioError, r"seed: must be an int"),
    (
        "seed huge",
        lambda t: load_scenario_text("seed: 99999999999"),
        ScenarioError,
        r"seed must be an integer in \[0, 4294967295\]",
    ),
    (
        "duplicate key",
        lambda t: load_scenario_text("duration: 1\nduration: 2"),
        ScenarioError,
        r"duration: the key 'duration' is given twice",
    ),
    (
        "duplicate nested key",
        lambda t: load_scenario_text("push: {start: 1, start: 2, force: 1}"),
        ScenarioError,
        r"push.start: the key 'start' is given twice",
    ),
    ("duration str", lambda t: load_scenario_text("duration: abc"), ScenarioError, r"duration:"),
    (
        "duration huge",
        lambda t: load_scenario_text("duration: 1e9"),
        ScenarioError,
        r"duration must be in \(0, 600\]",
    ),
    ("duration null", lambda t: load_scenario_text("duration: null"), ScenarioError, "duration"),
    (
        "initial_state short",
        lambda t: load_scenario_text("initial_state: [0, 0, 0]"),
        ScenarioError,
        "initial_state must be 4",
    ),
    (
        "initial_state str",
        lambda t: load_scenario_text("initial_state: [0, 0, a, 0]"),
        ScenarioError,
        r"initial_state\[2\]: must be a number",
    ),
    (
        "initial_state speed",
        lambda t: load_scenario_text("initial_state: [0, 1e12, 0, 0]"),
        ScenarioError,
        r"initial_state\[1\] must be in \[-10, 10\]",
    ),
    (
        "initial_state rate",
        lambda t: load_scenario_text("initial_state: [0, 0, 0, 1e12]"),
        ScenarioError,
        r"initial_state\[3\] must be in \[-50, 50\]",
    ),
    (
        "initial_state mapping",
        lambda t: load_scenario_text("initial_state: {x: 1}"),
        ScenarioError,
        "initial_state: must be a list",
    ),
    (
        "unknown tag",
        lambda t: load_scenario_text("controller: !Foo {}"),
        ScenarioError,
        r"controller: unknown tag !Foo",
    ),
    (
        "gains str",
        lambda t: load_scenario_text("controller: !Fuzzy {gains: [a, b, c, d]}"),
        ScenarioError,
        r"controller.gains\[0\]: must be a number",
    ),
    (
        "gains short",
        lambda t: load_scenario_text("controller: !Linear {gains: [1, 2]}"),
        ScenarioError,
        "controller.gains must be 4",
    ),
    (
        "smc surface int",
        lambda t: load_scenario_text("controller: !Smc {surface: 3}"),
        ScenarioError,
        "controller.surface: must be a string",
    ),
    (
        "params list",
        lambda t: load_scenario_text("plant: {params: [1, 2]}"),
        ScenarioError,
        "plant.params: must be a mapping",
    ),
    (
        "unknown param",
        lambda t: load_scenario_text("plant: {params: {m_w: 1}}"),
        ScenarioError,
        r"plant.params.m_w: unknown key",
    ),
    ("top list", lambda t: load_scenario_text("[1, 2]"), ScenarioError, "must be a mapping"),
    ("empty", lambda t: load_scenario_text(""), ScenarioError, "the document is empty"),
    (
        "two documents",
        lambda t: load_scenario_text("duration: 1\n---\nduration: 2\n"),
        ScenarioError,
        "2 YAML documents",
    ),
    ("bad YAML", lambda t: load_scenario_text("a: [1, 2"), ScenarioError, "not valid YAML"),
    (
        "period tiny",
        lambda t: load_scenario_text("controller_period: 1e-9"),
        ScenarioError,
        r"controller_period must be in \[0.0001, 0.2\]",
    ),
    (
        "push force huge",
        lambda t: load_scenario_text("push: {start: 1, force: 1e9}"),
        ScenarioError,
        r"push.force must be in",
    ),
    (
        "push str",
        lambda t: load_scenario_text("push: {start: 1, force: abc}"),
        ScenarioError,
        "push.force: must be a number",
    ),
    (
        "fall nan",
        lambda t: load_scenario_text("fall_angle_deg: .nan"),
        ScenarioError,
        "fall_angle_deg",
    ),
    (
        "LQR weights",
        lambda t: make_closed_loop(load_scenario_text("controller: !Linear {r: 1e-300}")),
        ScenarioError,
        "R must be in",
    ),
    # scenario files
    (
        "file binary",
        lambda t: load_scenario(_scenario_file(t, "", binary=b"\xff\xfe\x00\x01")),
        ScenarioError,
        "not UTF-8 text",
    ),
    (
        "file NUL",
        lambda t: load_scenario(_scenario_file(t, "duration: 1\x00")),
        ScenarioError,
        "NUL",
    ),
    ("file missing", lambda t: load_scenario(t / "none.yaml"), ScenarioError, "not found"),
    (
        "file duplicate",
        lambda t: load_scenario(_scenario_file(t, "seed: 1\nseed: 2\n")),
        ScenarioError,
        r"s.yaml: seed: the key 'seed' is given twice \(line 2\)",
    ),
    # scenarios built in Python, simulate and make_closed_loop
    ("simulate seed 1.7", lambda t: simulate(_fig18(), seed=1.7), ScenarioError, "seed"),
    ("simulate seed -1", lambda t: simulate(_fig18(), seed=-1), ScenarioError, "seed"),
    (
        "simulate duration str",
        lambda t: simulate(Scenario(duration="abc")),
        ScenarioError,
        "duration must be in",
    ),
    (
        "simulate initial None",
        lambda t: simulate(Scenario(initial_state=None)),
        ScenarioError,
        "initial_state must be 4",
    ),
    (
        "simulate controller None",
        lambda t: simulate(Scenario(controller=None)),
        ScenarioError,
        "controller must not be null",
    ),
    (
        "simulate controller str",
        lambda t: simulate(Scenario(controller="lqr")),
        ScenarioError,
        r"controller must be Linear or Fuzzy or Ftpc or Smc",
    ),
    (
        "simulate gains str",
        lambda t: simulate(Scenario(plant=None)),
        ScenarioError,
        "plant must be PlantConfig",
    ),
    ("simulate accuracy nan", lambda t: simulate(_fig18(), accuracy=np.nan), ScenarioError, "accu"),
    ("simulate accuracy 0", lambda t: simulate(_fig18(), accuracy=0.0), ScenarioError, "accuracy"),
    (
        "simulate accuracy str",
        lambda t: simulate(_fig18(), accuracy="x"),
        ScenarioError,
        "accuracy",
    ),
    ("loop not a scenario", lambda t: make_closed_loop("fig7"), ScenarioError, "must be a Scen"),
    (
        "loop hardware int",
        lambda t: make_closed_loop(Scenario(duration=0.1), hardware=3),
        HardwareConfigError,
        "hardware must be",
    ),
    ("loop seed abc", lambda t: make_closed_loop(Scenario(), seed="abc"), ScenarioError, "seed"),
    # the batch evaluator
    (
        "batch trajectory",
        lambda t: BatchLoop(Scenario(reference=Trajectory(), duration=16.0)),
        ScenarioError,
        "Regulation",
    ),
    ("batch substeps", lambda t: BatchLoop(Scenario(), substeps=0), ScenarioError, "substeps"),
    (
        "batch shape",
        lambda t: BatchLoop(Scenario(duration=0.1)).simulate([[0, 0, 0]]),
        ScenarioError,
        "initial_states",
    ),
    (
        "batch nan",
        lambda t: BatchLoop(Scenario(duration=0.1)).simulate([[0, 0, np.nan, 0]]),
        ScenarioError,
        "initial_states must be finite",
    ),
    (
        "batch size",
        lambda t: BatchLoop(Scenario(duration=0.1)).simulate(np.zeros((MAX_BATCH_SAMPLES + 1, 4))),
        ScenarioError,
        "between 1 and 2000000",
    ),
    # sweep configs
    (
        "sweep samples",
        lambda t: load_config_text("samples: 1000000000"),
        SweepConfigError,
        r"samples must be an integer in \[1, 100000\]",
    ),
    ("sweep seed", lambda t: load_config_text("seed: -1"), SweepConfigError, "seed must be"),
    (
        "sweep duplicate",
        lambda t: load_config_text("seed: 1\nseed: 2"),
        SweepConfigError,
        "given twice",
    ),
    (
        "sweep duration",
        lambda t: load_config_text("duration: 1e6"),
        SweepConfigError,
        r"duration must be in \(0, 600\]",
    ),
]


@pytest.mark.parametrize("case", API_CASES, ids=[c[0] for c in API_CASES])
def test_api_bad_input_raises_its_error(case, tmp_path):
    _, call, error, match = case
    start = time.perf_counter()
    with pytest.raises(error, match=match) as info:
        call(tmp_path)
    assert len(str(info.value).splitlines()) == 1
    assert time.perf_counter() - start < CASE_SECONDS


# ---------------------------------------------------------------------------------- profiles
def _profile_text() -> str:
    return (PROFILE_DIR / "hardware.yaml").read_text()


PROFILE_CASES = {
    "truncated mid-line": (lambda: _profile_text()[: len(_profile_text()) // 2], "newline"),
    "truncated at a line": (
        lambda: "".join(_profile_text().splitlines(keepends=True)[:100]),
        r"lacks the section\(s\) gearbox, drive_resistance, rolling_resistance",
    ),
    "only two keys": (lambda: "sensing: true\nactuation: true\n", r"lacks the section\(s\)"),
    "duplicate key": (
        lambda: _profile_text() + "sensing: false\n",
        r"sensing: the key 'sensing' is given twice",
    ),
    "bool as word": (
        lambda: _profile_text().replace("sensing: true", "sensing: maybe"),
        "sensing: must be true or false",
    ),
    "nan voltage": (
        lambda: _profile_text().replace("zero_g_voltage: ", "zero_g_voltage: .nan #", 1),
        r"zero_g_voltage must be finite",
    ),
    "huge gear ratio": (
        lambda: _profile_text().replace("gear_ratio: 132.0", "gear_ratio: 1.0e+300", 1),
        r"gear_ratio must be finite, 0 or of magnitude in \[1e-12, 1e\+06\]",
    ),
    "number as string": (
        lambda: _profile_text().replace("integrator_accuracy: 1.0e-5", "integrator_accuracy: x"),
        "integrator_accuracy: must be a number",
    ),
}


@pytest.mark.parametrize("case", list(PROFILE_CASES), ids=list(PROFILE_CASES))
def test_bad_profile_file_is_refused(case, tmp_path):
    text, match = PROFILE_CASES[case]
    path = tmp_path / "p.yaml"
    path.write_text(text())
    with pytest.raises(HardwareConfigError, match=match):
        load_profile(path)


def test_stiff_drive_train_is_refused_not_run_for_hours():
    from twmr_drake.hardware.overlay import apply_overlay

    profile = apply_overlay(load_profile("hardware"), {"drive_resistance.regularization": 1e-12})
    with pytest.raises(HardwareConfigError, match="RK4 substeps per sample, more than 10000"):
        make_closed_loop(_fig18(), hardware=profile)


def test_binary_profile_is_refused(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(HardwareConfigError, match="not UTF-8 text"):
        load_profile(path)


def test_shipped_profiles_are_complete():
    for name in ("nominal", "hardware"):
        load_profile(name)


# ------------------------------------------------------------------------------ certificates
_GOOD_CERT = {"controller": "lqr", "S": np.eye(4).tolist(), "rho": 0.5}

CERTIFICATE_CASES = {
    "S wrong shape": ({"S": np.eye(3).tolist()}, r"S must be a 2x2 or 4x4"),
    "S ragged": ({"S": [[1, 0], [0]]}, r"S must be numbers"),
    "S not symmetric": ({"S": [[1, 1], [0, 1]]}, "S must be symmetric"),
    "S not positive": ({"S": (-np.eye(4)).tolist()}, "S must be positive definite"),
    "S nan": ({"S": [[float("nan"), 0], [0, 1]]}, "S must be finite"),
    "rho nan": ({"rho": float("nan")}, "rho must be a finite number"),
    "rho negative": ({"rho": -1.0}, r"rho must be > 0"),
    "rho zero": ({"rho": 0.0}, r"rho must be > 0"),
    "rho string": ({"rho": "1"}, "rho must be a finite number"),
    "unknown controller": ({"controller": "pid"}, "controller must be one of"),
    "equilibrium short": ({"equilibrium": [0, 0]}, r"equilibrium must have shape \(4,\)"),
}


@pytest.mark.parametrize("case", list(CERTIFICATE_CASES), ids=list(CERTIFICATE_CASES))
def test_bad_certificate_file_is_refused(case, tmp_path):
    change, match = CERTIFICATE_CASES[case]
    path = tmp_path / "roa_lqr.json"
    path.write_text(json.dumps({**_GOOD_CERT, **change}))
    with pytest.raises(CertificateError, match=match):
        load_certificate_data(path)


def test_truncated_certificate_is_refused(tmp_path):
    path = tmp_path / "roa_lqr.json"
    text = json.dumps(_GOOD_CERT)
    path.write_text(text[: len(text) // 2])
    with pytest.raises(CertificateError, match="not JSON"):
        load_certificate_data(path)
    path.write_text(json.dumps(_GOOD_CERT))
    assert load_certificate_data(path)["rho"] == 0.5  # the good one is read


# ------------------------------------------------------------------------------------ MCAP logs
# read_mcap's contract is being completed on the "foxglove" branch: these cases pass here already
# (LogReadError); the coordinator re-checks them after the merge.
@pytest.fixture(scope="module")
def mcap_bytes(tmp_path_factory):
    from twmr_drake.io.mcap import write_mcap

    path = tmp_path_factory.mktemp("mcap") / "fig18.mcap"
    write_mcap(path, simulate(_fig18(), compute_metrics=False))
    return path.read_bytes()


@pytest.mark.parametrize(
    "damage",
    [
        lambda b: b"hello world" * 10,
        lambda b: b[: len(b) // 2],
        lambda b: b"",
    ],
    ids=["garbage", "truncated", "empty"],
)
def test_damaged_mcap_raises_log_read_error(damage, mcap_bytes, tmp_path):
    from twmr_drake.io.mcap import read_mcap

    path = tmp_path / "bad.mcap"
    path.write_bytes(damage(mcap_bytes))
    with pytest.raises(LogReadError, match="MCAP"):
        read_mcap(path)


# ------------------------------------------------------------------------------- simulation guard
def test_step_budget_ends_a_run_with_a_simulation_error(monkeypatch):
    """A run whose integrator exceeds its step budget ends with SimulationError, not a hang."""

    def tight(loop, accuracy=None, context=None):
        return integrator.make_simulator(loop, accuracy, context, max_steps_per_second=0.0)

    monkeypatch.setattr(integrator, "MAX_STEPS_BASE", 10)
    monkeypatch.setattr(runner, "make_simulator", tight)
    with pytest.raises(SimulationError, match=r"budget of 10 \+ 0 per simulated s"):
        simulate(_fig18())


def test_wall_clock_budget_ends_a_run_with_a_simulation_error(monkeypatch):
    def no_time(loop, accuracy=None, context=None):
        return integrator.make_simulator(loop, accuracy, context, max_wall_time=0.0)

    monkeypatch.setattr(runner, "make_simulator", no_time)
    with pytest.raises(SimulationError, match="wall-clock budget of 0 s"):
        simulate(_fig18())


# ------------------------------------------------------------------------------------ the limits
def test_limits_doc_matches_the_constants():
    """docs/limits.md's table rows ``| `module.NAME` | value | ...`` hold the constants' values."""
    import ast
    import importlib

    text = (ROOT / "docs" / "limits.md").read_text()
    rows = re.findall(r"^\| `(twmr_drake[\w.]+)\.([A-Z_]+)` \| ([^|]+) \|", text, flags=re.M)
    assert len(rows) >= 20
    for module, name, value in rows:
        actual = getattr(importlib.import_module(module), name)
        stated = ast.literal_eval(value.strip().strip("`").replace("_", ""))
        assert np.allclose(actual, stated, rtol=1e-12), (module, name, actual, stated)
