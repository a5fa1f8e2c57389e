"""Robustness sweeps: config schema and errors, Wilson intervals, determinism, local vs Dask, the
CLI."""

import json
import math

import numpy as np
import pytest

from twmr_drake.analysis.sweeps import (
    DEFAULT_CONFIG_PATH,
    draw_block,
    dump_config,
    load_config,
    load_config_text,
    run_sweep,
    run_task,
    wilson_interval,
)
from twmr_drake.cli import app as cli
from twmr_drake.errors import SweepConfigError

SMALL = """
seed: 7
samples: 40
block_size: 16
controllers: [lqr, flc]
duration: 3.0
settle: {hold: 0.5}
initial_states: {low: [-0.05, -0.05, -0.06, -0.2], high: [0.05, 0.05, 0.06, 0.2]}
parameters:
  pendulum_mass: {kind: normal, spread: 0.1}
  com_distance: {kind: uniform, spread: 0.2}
  drive_viscous: {kind: uniform, spread: 0.05, relative: false, nominal: 0.05}
"""


def test_wilson_interval_closed_form():
    # 8 of 10 at z = 1.959964: (0.8 + z²/20 ± z sqrt(0.016 + z²/400)) / (1 + z²/10).
    z = 1.959963984540054
    centre = (0.8 + z * z / 20) / (1 + z * z / 10)
    half = z * math.sqrt(0.8 * 0.2 / 10 + z * z / 400) / (1 + z * z / 10)
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(centre - half, abs=1e-12) and hi == pytest.approx(
        centre + half, abs=1e-12
    )
    assert (round(lo, 4), round(hi, 4)) == (0.4902, 0.9433)  # the textbook values
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(0, 20)[1] == pytest.approx(
        z * z / (20 + z * z)
    )
    assert wilson_interval(20, 20)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


def test_default_config_loads_and_round_trips():
    c = load_config()
    assert DEFAULT_CONFIG_PATH.suffix == ".yml"  # not a hardware profile (profiles/*.yaml)
    assert c.model == "nominal" and c.samples >= 100 and set(c.controllers) >= {"lqr", "flc"}
    assert load_config_text(dump_config(c)) == c


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("samplez: 10", "samplez"),
        ("parameters: {pendulum_mas: {spread: 0.1}}", "pendulum_mas"),
        (
            "parameters: {pendulum_mass: {kind: gauss, spread: 0.1}}",
            "parameters.pendulum_mass.kind",
        ),
        ("parameters: {pendulum_mass: {spread: -0.1}}", "parameters.pendulum_mass.spread"),
        (
            "parameters: {wheel_inertia: {kind: uniform, spread: 1.5}}",
            "parameters.wheel_inertia.spread",
        ),
        ("parameters: {drive_viscous: {spread: 0.1}}", "parameters.drive_viscous"),
        (
            "parameters: {backlash_width: {spread: 0.5}}",
            "parameters.backlash_width exists only in the Drake hardware",
        ),
        ("controllers: [lqr, pid]", "controllers: unknown 'pid'"),
        ("samples: 0", "samples must be an integer in [1, 100000]"),
        ("initial_states: {low: [0, 0, 0], high: [0, 0, 0, 0]}", "initial_states.low"),
        ("model: real", "model must be"),
        ("settle: {hold: 20.0}", "settle.hold"),
        ("torque_limit: -1", "torque_limit"),
    ],
)
def test_config_errors_name_the_field(text, fragment):
    with pytest.raises(SweepConfigError) as exc:
        load_config_text(text)
    assert fragment in str(exc.value)


def test_draws_depend_only_on_seed_and_sample_index():
    c = load_config_text(SMALL)
    a = draw_block(c, 1)
    c.samples = 30  # truncating the sweep keeps the draws of the samples that remain
    b = draw_block(c, 1)
    np.testing.assert_array_equal(a["states"][:14], b["states"])
    np.testing.assert_array_equal(a["pendulum_mass"][:14], b["pendulum_mass"])
    c.parameters.com_distance = None  # switching a field off does not shift the others
    d = draw_block(c, 1)
    np.testing.assert_array_equal(d["pendulum_mass"], b["pendulum_mass"])
    assert "com_distance" not in d and "com_distance" in b
    assert np.all(a["drive_viscous"] >= 0) and np.all(a["drive_viscous"] <= 0.1)
    c.seed = 8
    assert not np.array_equal(draw_block(c, 1)["states"], b["states"])


@pytest.fixture(scope="module")
def small_in_process():
    return run_sweep(load_config_text(SMALL), workers=1)


def test_sweep_is_deterministic_and_seeded(small_in_process):
    c = load_config_text(SMALL)
    a = small_in_process
    b = run_sweep(c, workers=1)
    assert a["results"] == b["results"] and a["outcomes"] == b["outcomes"]
    r = a["results"]["flc"]
    assert r["n"] == 40 and r["settled"] + r["not_settled"] + r["fell"] == 40
    assert r["ci95"][0] <= r["success_rate"] <= r["ci95"][1]
    assert (r["ci95"][0], r["ci95"][1]) == wilson_interval(r["settled"], 40)
    c.seed = 8
    other = run_sweep(c, workers=1)
    assert other["outcomes"] != a["outcomes"]
    # Each task's numbers are those of its block, whoever runs it.
    task = run_task(dump_config(load_config_text(SMALL)), "flc", 2)
    assert task["outcome"].tolist() == a["outcomes"]["flc"][32:40]


def test_dask_backend_equals_local_processes(small_in_process):
    pytest.importorskip("distributed")
    c = load_config_text(SMALL)
    local = run_sweep(c, backend="local", workers=2)
    dask = run_sweep(c, backend="dask", workers=2)  # a LocalCluster on 127.0.0.1, worker processes
    assert dask["backend"] == "dask" and local["backend"] == "local"
    assert dask["results"] == local["results"] and dask["outcomes"] == local["outcomes"]
    assert local["outcomes"] == small_in_process["outcomes"]  # processes or not, the same numbers


@pytest.mark.parametrize("progress, shown", [(None, False), (True, True), (False, False)])
def test_progress_bar_only_on_a_terminal(capsys, progress, shown):
    c = load_config_text(SMALL)
    c.samples, c.controllers = 4, ["lqr"]
    run_sweep(c, workers=1, progress=progress)  # capsys's stderr is no terminal: None is quiet
    err = capsys.readouterr().err
    assert ("sweep (local)" in err) == shown and (err == "") == (not shown)


def test_sweep_command_writes_results(tmp_path, capsys):
    cfg = tmp_path / "small.yaml"
    cfg.write_text(SMALL)
    assert (
        cli.main(
            [
                "sweep",
                "--config",
                str(cfg),
                "--samples",
                "16",
                "--controllers",
                "lqr",
                "--workers",
                "1",
                "--out",
                str(tmp_path / "o"),
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["samples"] == 16 and set(out["results"]) == {"lqr"} and "outcomes" not in out
    saved = json.loads((tmp_path / "o" / "sweep.json").read_text())
    assert saved["results"] == out["results"] and len(saved["outcomes"]["lqr"]) == 16
    assert "| lqr |" in (tmp_path / "o" / "sweep.md").read_text()
    assert load_config_text((tmp_path / "o" / "sweep_config.yaml").read_text()).samples == 16
    assert (tmp_path / "o" / "sweep.png").stat().st_size > 5_000


@pytest.mark.parametrize(
    "argv, fragment, code",
    [
        (["sweep", "--samples", "x"], "not an integer", None),
        (["sweep", "--backend", "ray"], "invalid choice", None),
        (["sweep", "--samples", "0"], "--samples", None),
        (["sweep", "--workers", "0"], "--workers", None),
        (["sweep", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --backend dask", 2),
        (["sweep", "--config", "/nonexistent.yaml"], "not found", 2),
        (["sweep", "--controllers", "lqr,pid"], "unknown 'pid'", 2),
    ],
)
def test_sweep_bad_arguments_exit_2(capsys, argv, fragment, code):
    if code is None:
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 2
    else:
        assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
