"""The sensitivity study: flip points interpolated on the margin, the OAT/Morris bookkeeping on an
analytic evaluator, the command end to end on a tiny budget, bad inputs exit 2 naming the field."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from twmr_drake.analysis import sensitivity as sens
from twmr_drake.analysis.calibration import evaluate_candidate
from twmr_drake.analysis.sensitivity import DEFAULT_BOX
from twmr_drake.cli.app import main
from twmr_drake.errors import CalibrationError
from twmr_drake.files import TEMP_SUFFIX

STICTION = "drive_resistance.stiction"  # [0, 0.15], linear
CROSSOVER = "estimator.crossover_time_constant"  # [0.1, 2], log
GYRO_BIAS = "imu.gyro.bias"  # [-0.5, 0.5], ignored by the analytic evaluator


def analytic(task):
    """An evaluator without simulation: fig9's margin is linear in the stiction (zero at 0.06),
    fig13's in log(crossover) (zero at 0.5 s); the gyro bias changes nothing."""
    _, _, values, spec, _ = task
    margins = {
        "fig9": (values[STICTION] - 0.06) / 0.15,
        "fig13": math.log(values[CROSSOVER] / 0.5) / math.log(20.0),
    }
    return {
        "experiments": {
            n: {"agrees": margins[n] >= 0, "margin": margins[n], "status": "completed"}
            for n, _ in spec
        }
    }


def test_flip_points_interpolate_the_margin_zero_crossing():
    values = [0.0, 1.0, 2.0, 3.0, 4.0]
    verdicts = [True, True, False, False, True]
    margins = [0.5, 0.2, -0.6, -0.1, 0.3]
    flips = sens.flip_points(values, verdicts, margins)
    assert [(f["from"], f["to"]) for f in flips] == [(True, False), (False, True)]
    assert flips[0]["value"] == pytest.approx(1.25)  # 1 + 0.2 / 0.8
    assert flips[1]["value"] == pytest.approx(3.25)  # 3 + 0.1 / 0.4
    assert flips[0]["between"] == [1.0, 2.0] and all(f["interpolated"] for f in flips)
    # log coordinates: halfway between 1 and 100 in log is 10
    (f,) = sens.flip_points([1.0, 100.0], [False, True], [-0.5, 0.5], log=True)
    assert f["value"] == pytest.approx(10.0)
    # a margin of exactly 0 on the failing side: the flip is at that point
    (f,) = sens.flip_points([0.0, 1.0], [False, True], [0.0, 0.4])
    assert f["value"] == 0.0 and f["interpolated"]
    # margins that do not bracket zero: the midpoint, marked
    (f,) = sens.flip_points([0.0, 1.0], [True, False], [0.3, 0.2])
    assert f["value"] == 0.5 and not f["interpolated"]
    assert sens.flip_points(values, [True] * 5, margins) == []
    with pytest.raises(ValueError):
        sens.flip_points([0.0, 1.0], [True], [0.1, 0.2])


def test_oat_values_grid_log_and_base():
    p = next(q for q in DEFAULT_BOX if q.name == CROSSOVER)
    grid, i = sens.oat_values(p, 3)
    assert grid == pytest.approx([0.1, math.sqrt(0.2), 2.0]) and i == -1
    grid, i = sens.oat_values(p, 3, base=1.0)
    assert grid == pytest.approx([0.1, math.sqrt(0.2), 1.0, 2.0]) and i == 2
    grid, i = sens.oat_values(p, 3, base=2.0)
    assert len(grid) == 3 and i == 2
    grid, i = sens.oat_values(p, 3, base=5.0)  # outside the range: not swept
    assert len(grid) == 3 and i == -1


def test_study_bookkeeping_on_an_analytic_evaluator():
    box = sens.select_parameters([GYRO_BIAS, CROSSOVER, STICTION])
    assert [p.name for p in box] == [STICTION, CROSSOVER, GYRO_BIAS]  # the box's order
    kw = dict(
        experiments=("fig9", "fig13"), points=5, trajectories=4, seed=3, workers=1, progress=False
    )
    r = sens.study(box, evaluator=analytic, **kw)
    assert r["experiments"] == ["fig9", "fig13"] and r["noise_seed"] == 0
    # OAT: the profile's value is inserted into each sweep (unless it is a grid point, as the
    # gyro's datasheet-typical 0 is); the flips are where the margins vanish
    profile_values = {p["name"]: p["profile_value"] for p in r["parameters"]}
    for p in box:
        s = r["oat"][p.name]
        on_grid = profile_values[p.name] in sens.oat_values(p, 5)[0]
        assert len(s["values"]) == (5 if on_grid else 6) and s["values"] == sorted(s["values"])
        assert s["values"][s["base_index"]] == profile_values[p.name]
    (f,) = r["oat"][STICTION]["experiments"]["fig9"]["flips"]
    assert (f["from"], f["to"]) == (False, True) and f["value"] == pytest.approx(0.06)
    (f,) = r["oat"][CROSSOVER]["experiments"]["fig13"]["flips"]
    assert (f["from"], f["to"]) == (False, True) and f["value"] == pytest.approx(0.5)
    assert r["oat"][GYRO_BIAS]["experiments"]["fig9"]["flips"] == []
    assert r["oat"][STICTION]["experiments"]["fig13"]["flips"] == []
    # Morris: 4 trajectories of 3 + 1 rows; every (experiment, parameter) has its indices
    m = r["morris"]
    assert np.asarray(m["unit_samples"]).shape == (4 * 4, 3)
    for n in ("fig9", "fig13"):
        assert set(m["experiments"][n]) == {STICTION, GYRO_BIAS, CROSSOVER}
        for e in m["experiments"][n].values():
            assert e["steps"] == 4 and 0 <= e["verdict_changes"] <= 4
            assert e["mu_star"] >= 0 and e["sigma"] >= 0
    # the ignored parameter has mu* = 0 everywhere; a linear margin has sigma 0 and mu* = slope
    assert m["experiments"]["fig9"][GYRO_BIAS]["mu_star"] == 0.0
    assert m["experiments"]["fig13"][GYRO_BIAS]["mu_star"] == 0.0
    assert m["experiments"]["fig9"][STICTION]["mu_star"] == pytest.approx(1.0)  # 0.15/0.15
    assert m["experiments"]["fig9"][STICTION]["sigma"] == pytest.approx(0.0, abs=1e-12)
    assert m["experiments"]["fig13"][CROSSOVER]["mu_star"] == pytest.approx(1.0)  # log range
    assert m["experiments"]["fig9"][CROSSOVER]["mu_star"] == 0.0
    assert m["ranking"]["fig9"][0] == STICTION and m["ranking"]["fig13"][0] == CROSSOVER
    assert m["overall_ranking"][-1] == GYRO_BIAS
    runs = m["runs"]["fig9"]
    assert len(runs["margins"]) == len(runs["verdicts"]) == 16
    assert runs["agreeing"] == sum(runs["verdicts"]) and runs["at_floor"] == 0
    # identical vectors are simulated once: base + 3 x 5 grid points + 16 Morris rows at most
    assert r["configurations"] <= 1 + 15 + 16 and r["simulations"] == 2 * r["configurations"]
    json.dumps(r, allow_nan=False)
    # same arguments, same study
    again = sens.study(box, evaluator=analytic, **kw)
    assert again["morris"]["unit_samples"] == m["unit_samples"]
    assert again["oat"] == r["oat"]
    other = sens.study(box, evaluator=analytic, **{**kw, "seed": 4})
    assert other["morris"]["unit_samples"] != m["unit_samples"]
    # the report names the flips and the ranking
    text = sens.markdown(r)
    assert "N→Y at 0.06" in text and "N→Y at 0.5" in text
    assert "no flip in range (Y)" in text or "no flip in range (N)" in text
    assert "## Morris screening" in text
    none = sens.study(box, evaluator=analytic, **{**kw, "trajectories": 0})
    assert none["morris"] is None and "Morris" not in sens.markdown(none).split("## Where")[1]


def test_study_checks_its_arguments():
    box = sens.select_parameters([STICTION])
    for kw, field in [
        ({"points": 1}, "points"),
        ({"points": sens.MAX_POINTS + 1}, "points"),
        ({"trajectories": -1}, "trajectories"),
        ({"workers": 0}, "workers"),
        ({"experiments": ("fig99",)}, "fig99"),
        ({"experiments": ("fig18",)}, "fig18"),
    ]:
        with pytest.raises(CalibrationError, match=field):
            sens.study(box, evaluator=analytic, progress=False, **kw)
    with pytest.raises(CalibrationError, match="bogus"):
        sens.select_parameters(["bogus"])
    with pytest.raises(CalibrationError, match="drive_resistance.viscous"):
        sens.study(profile="nominal", evaluator=analytic, progress=False)


def test_one_real_simulation_per_vector():
    """The default evaluator on a real (short) run: verdicts and margins as the calibration's."""
    box = sens.select_parameters([STICTION])
    r = sens.study(
        box,
        experiments=("fig13",),
        durations={"fig13": 0.5},
        points=2,
        trajectories=0,
        workers=1,
        progress=False,
    )
    assert r["durations"] == {"fig13": 0.5} and r["configurations"] == 3  # 0, profile, 0.15
    s = r["oat"][STICTION]["experiments"]["fig13"]
    assert len(s["verdicts"]) == 3 and all(-1 <= x <= 1 for x in s["margins"])
    assert s["statuses"] == ["completed"] * 3
    run = evaluate_candidate((0, r["base_profile"], {STICTION: 0.15}, (("fig13", 0.5),), 0))[
        "experiments"
    ]["fig13"]
    assert (s["verdicts"][-1], s["margins"][-1]) == (run["agrees"], run["margin"])


def test_cli_end_to_end_writes_the_three_files(tmp_path, capsys):
    out = tmp_path / "out"
    argv = [
        "sensitivity",
        "--params",
        STICTION,
        "--experiments",
        "fig9",
        "--points",
        "2",
        "--trajectories",
        "1",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    assert main(argv + ["--json"]) == 0
    captured = capsys.readouterr()
    assert "sensitivity:" not in captured.err  # no progress bar when not a terminal
    summary = json.loads(captured.out)
    assert summary["experiments"] == ["fig9"] and summary["noise_seed"] == 0
    assert set(summary["flips"]) == {STICTION} and summary["morris"]["trajectories"] == 1
    assert [p.split("/")[-1] for p in summary["files"]] == [
        "sensitivity.json",
        "sensitivity.md",
        "sensitivity.png",
    ]
    data = json.loads((out / "sensitivity.json").read_text())
    assert data["oat"][STICTION]["values"][0] == 0.0 and data["base_profile"]
    md = (out / "sensitivity.md").read_text()
    assert "| parameter | range | profile | fig9 |" in md and f"`{STICTION}`" in md
    assert (out / "sensitivity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(f".*{TEMP_SUFFIX}"))  # atomic writes leave no temporary files


@pytest.mark.parametrize(
    "extra, field",
    [
        (["--params", "bogus"], "--params: unknown parameter(s) bogus"),
        (["--params", ","], "--params"),
        (["--experiments", "fig99"], "--experiments: unknown or unsimulated experiment(s) fig99"),
        (["--experiments", "fig18"], "--experiments"),
        (["--points", "1"], "--points must be in [2, 21]"),
        (["--points", "22"], "--points must be in [2, 21]"),
        (["--trajectories", "51"], "--trajectories must be in [0, 50]"),
        (["--workers", "0"], "--workers must be in [1, 32]"),
        (["--workers", "33"], "--workers must be in [1, 32]"),
        (["--seed", "-1"], "--seed must be in"),
        (["--profile", "nominal"], "drive_resistance.viscous"),
        (["--profile", "no_such_profile"], "no_such_profile"),
    ],
)
def test_bad_inputs_exit_2_naming_the_field(tmp_path, capsys, extra, field):
    out = tmp_path / "never"
    assert main(["sensitivity", "--out", str(out)] + extra) == 2
    err = capsys.readouterr().err
    assert field in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()  # checked before anything is made


def test_bad_integer_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sensitivity", "--points", "five"])
    assert exc.value.code == 2 and "not an integer" in capsys.readouterr().err


def test_importing_the_modules_selects_no_matplotlib_backend():
    code = (
        "import sys, matplotlib\n"
        "import twmr_drake.analysis.sensitivity, twmr_drake.io.sensitivity_plots\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
        "print(matplotlib.rcParams._get_backend_or_none())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=None
    )
    assert out.stdout.strip() == "None"
