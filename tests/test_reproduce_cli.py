"""``twmr-drake reproduce`` and ``twmr-drake bench`` through ``twmr_drake.cli.app``."""

import dataclasses
import json

import numpy as np
import pytest

from twmr_drake.analysis.experiments import EXPERIMENTS, judge
from twmr_drake.cli.app import main
from twmr_drake.errors import ScenarioError
from twmr_drake.io.report import reproduce
from twmr_drake.scenarios import builtin_scenario, load_scenario

ONLY = ["fig7", "fig9", "fig18"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _strict_json(text):
    def refuse(token):
        raise ValueError(f"non-standard JSON constant {token}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    code = main(["reproduce", "--out", str(out), "--only", ",".join(ONLY)])
    return code, out


def run_cli(argv, capsys):
    """(exit status, stdout, stderr) of main(argv), whether it returns or raises SystemExit."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# ------------------------------------------------------------------------------------ reproduce
def test_reproduce_returns_0_and_writes_every_file(reproduced):
    code, out = reproduced
    assert code == 0
    for name in ONLY:
        for ext in ("png", "npz", "yaml"):
            assert (out / f"{name}.{ext}").is_file(), f"{name}.{ext}"
        assert (out / f"{name}.png").read_bytes()[:8] == PNG_MAGIC
    assert (out / "report.md").is_file() and (out / "summary.json").is_file()


@pytest.mark.parametrize("name, duration", [("fig7", 10.0), ("fig9", 30.0)])
def test_npz_arrays_have_consistent_shapes(reproduced, name, duration):
    _, out = reproduced
    with np.load(out / f"{name}.npz") as data:
        arrays = {k: data[k] for k in data.files}
    assert set(arrays) == {"t", "state", "reference", "torque"}
    n = int(round(duration / 0.01)) + 1
    assert arrays["t"].shape == (n,)
    assert arrays["state"].shape == (n, 4)
    assert arrays["reference"].shape == (n, 4)
    assert arrays["torque"].shape == (n,)
    np.testing.assert_allclose(arrays["t"], np.arange(n) * 0.01, atol=1e-9)
    np.testing.assert_allclose(arrays["state"][0], builtin_scenario(name).initial_state)
    for a in arrays.values():
        assert np.all(np.isfinite(a))


def test_fig7_npz_matches_its_summary_metrics(reproduced):
    _, out = reproduced
    summary = _strict_json((out / "summary.json").read_text())
    entry = next(e for e in summary["experiments"] if e["name"] == "fig7")
    with np.load(out / "fig7.npz") as data:
        assert np.max(np.abs(data["torque"])) == pytest.approx(
            entry["metrics"]["max_abs_u"], rel=1e-12
        )
        assert np.max(np.abs(data["state"][:, 0])) == pytest.approx(
            entry["metrics"]["max_abs_x"], rel=1e-12
        )


def test_fig18_npz_holds_the_gain_curves(reproduced):
    _, out = reproduced
    with np.load(out / "fig18.npz") as data:
        assert set(data.files) == {"errors", "gains", "fixed_gains"}
        assert data["errors"].shape == data["gains"].shape and data["errors"].shape[0] == 4
        np.testing.assert_allclose(data["gains"][:, 0], 2 * data["fixed_gains"], rtol=1e-9)


@pytest.mark.parametrize("name", ONLY)
def test_yaml_is_the_effective_scenario(reproduced, name):
    _, out = reproduced
    assert load_scenario(out / f"{name}.yaml") == builtin_scenario(name)


def test_summary_json(reproduced):
    _, out = reproduced
    summary = _strict_json((out / "summary.json").read_text())
    assert summary["profile"] == "nominal"
    exps = summary["experiments"]
    assert [e["name"] for e in exps] == ONLY
    for e in exps:
        assert {"name", "status", "fell_at", "metrics", "paper", "criterion", "agrees"} <= set(e)
        assert e["status"] in ("completed", "fell")
        assert (e["fell_at"] is None) == (e["status"] == "completed")
        assert isinstance(e["metrics"], dict) and isinstance(e["agrees"], bool)
        assert e["paper"] == EXPERIMENTS[e["name"]].paper
        assert e["criterion"] == EXPERIMENTS[e["name"]].criterion
        assert e["agrees"] == judge(e["name"], e["metrics"], e["status"], e["fell_at"])
        if not e["agrees"]:
            assert e["reason"]
    fig7 = exps[0]
    assert (
        fig7["status"] == "completed"
        and fig7["agrees"] is True
        and fig7["metrics"]["settling_time"] <= 3.0
    )
    fig18 = exps[2]
    assert fig18["agrees"] is True and fig18["metrics"]["origin_is_2k"] is True


def test_report_has_a_row_per_experiment(reproduced):
    _, out = reproduced
    text = (out / "report.md").read_text()
    summary = _strict_json((out / "summary.json").read_text())
    lines = text.splitlines()
    for e in summary["experiments"]:
        rows = [ln for ln in lines if ln.startswith(f"| {e['name']} |")]
        assert len(rows) == 1, e["name"]
        cells = [c.strip() for c in rows[0].strip("|").split(" | ")]
        assert cells[-1] == ("yes" if e["agrees"] else "**no**")
        assert e["paper"].replace("|", r"\|") in rows[0]  # its pipes escaped, one cell
        if not e["agrees"]:
            assert f"**{e['name']}**" in text.split("## Disagreements")[1]
    header = [ln for ln in lines if ln.startswith("| experiment |")]
    assert len(header) == 1


# ------------------------------------------------------------------------------ bad arguments
@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["reproduce", "--only", "fig7,fig99"], "unknown experiment(s) fig99"),
        (["reproduce", "--only", ","], "(none given)"),
        (["reproduce", "--profile", "hardwarez"], "unknown profile hardwarez"),
        (["reproduce", "--bogus"], "unrecognized arguments"),
        (["reproduce", "--seed", "-1"], "argument --seed: must be >= 0: '-1'"),
        (["reproduce", "--seed", "1.5"], "argument --seed: not an integer: '1.5'"),
        (["bench", "--only", "fig1"], "unknown experiment(s) fig1"),
        (["bench", "--only", "fig7", "--repeats", "0"], "--repeats: must be in [1, 20]"),
        (["bench", "--repeats", "two"], "--repeats: not an integer"),
        (["bench", "--profile", "hardwarez", "--only", "fig7"], "unknown profile hardwarez"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, argv, fragment):
    if argv[0] == "reproduce":
        argv = argv + ["--out", str(tmp_path / "out")]
    code, out, err = run_cli(argv, capsys)
    assert code == 2
    assert fragment in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and out == ""
    assert not any((tmp_path / "out").glob("*"))  # nothing written


def test_out_pointing_at_a_file(tmp_path, capsys):
    target = tmp_path / "results.txt"
    target.write_text("keep me")
    code, out, err = run_cli(["reproduce", "--out", str(target), "--only", "fig18"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "exists and is not a directory" in err and str(target) in err
    assert target.read_text() == "keep me"
    code, out, err = run_cli(["reproduce", "--out", str(target / "sub"), "--only", "fig18"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "cannot create --out" in err


def test_bad_profile_creates_no_output_directory(tmp_path, capsys):
    out = tmp_path / "fresh"
    code, _, err = run_cli(["reproduce", "--out", str(out), "--profile", "hardwarez"], capsys)
    assert code == 2 and "unknown profile" in err
    assert not out.exists()


# ------------------------------------------------------------------------------------- bench
def test_bench_json(capsys):
    code, out, err = run_cli(["bench", "--only", "fig7", "--repeats", "1", "--json"], capsys)
    assert code == 0
    data = _strict_json(out)  # only the JSON object on stdout
    assert set(data) == {"reference_rtf", "references", "experiments"}
    assert isinstance(data["reference_rtf"], float) and data["reference_rtf"] > 0
    assert data["references"] == {
        "1e-06": data["reference_rtf"]
    }  # the nominal profile's accuracy only
    assert isinstance(data["experiments"], list) and len(data["experiments"]) == 1
    row = data["experiments"][0]
    assert set(row) == {"name", "profile", "rtf", "accuracy", "ratio_to_reference"}
    assert row["name"] == "fig7" and row["profile"] == "nominal" and row["accuracy"] == 1e-6
    assert isinstance(row["rtf"], float) and isinstance(row["ratio_to_reference"], float)
    assert row["ratio_to_reference"] == pytest.approx(row["rtf"] / data["reference_rtf"])


def test_bench_hardware_floor_replays_the_same_run(capsys):
    """--floor: the hardware run with its Python model replayed follows the recorded trajectory
    (checked inside) and is at least as fast; each ratio is to the reference at the row's own
    accuracy."""
    code, out, _ = run_cli(
        [
            "bench",
            "--only",
            "fig13",
            "--profile",
            "hardware",
            "--repeats",
            "1",
            "--floor",
            "--json",
        ],
        capsys,
    )
    assert code == 0
    data = _strict_json(out)
    assert set(data["references"]) == {"1e-05", "1e-06"}
    (row,) = data["experiments"]
    assert row["profile"] == "hardware" and row["accuracy"] == 1e-5
    assert row["ratio_to_reference"] == pytest.approx(row["rtf"] / data["references"]["1e-05"])
    assert row["floor_rtf"] > 0 and 0.0 <= row["model_share"] < 1.0


def test_bench_skips_fig18(capsys):
    code, out, _ = run_cli(["bench", "--only", "fig18", "--repeats", "1", "--json"], capsys)
    assert code == 0
    assert _strict_json(out)["experiments"] == []


def test_reproduce_seed_is_the_first_noise_seed_and_the_yaml_records_it(tmp_path, capsys):
    out = tmp_path / "seeded"
    argv = ["reproduce", "--out", str(out), "--only", "fig7", "--profile", "hardware"]
    argv += ["--seed", "7", "--seeds", "2", "--no-mcap"]
    code, _, err = run_cli(argv, capsys)
    assert code == 0, err
    assert load_scenario(out / "fig7.yaml").seed == 7
    assert load_scenario(out / "fig7.yaml") == dataclasses.replace(builtin_scenario("fig7"), seed=7)
    summary = _strict_json((out / "summary.json").read_text())
    (e,) = summary["experiments"]
    assert summary["seed"] == 7 and e["verdict"]["seeds"] == [7, 8]
    assert [r["seed"] for r in e["seed_runs"]] == [8] and e["tolerance_run"]["seed"] == 7
    assert summary["headline"] is None and "ablations" not in e


def test_reproduce_seed_checked_in_the_library():
    with pytest.raises(ScenarioError, match="seed: must be a non-negative integer, got -2"):
        reproduce("unused", seed=-2)


def test_bench_reproduce_times_serial_and_parallel_in_one_run(capsys):
    argv = ["bench", "--reproduce", "--only", "fig13", "--profile", "nominal", "--json"]
    code, out, err = run_cli(argv + ["--workers", "2"], capsys)
    assert code == 0, err
    r = _strict_json(out)["reproduce"]
    assert r["names"] == ["fig13"] and r["profiles"] == ["nominal"] and r["workers"] == 2
    assert r["serial_wall_s"] > 0 and r["parallel_wall_s"] > 0
    assert r["speedup"] == pytest.approx(r["serial_wall_s"] / r["parallel_wall_s"])
    assert r["same_results"] is True and r["tasks"] > 1
