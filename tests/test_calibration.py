"""The calibration: the fit/validation split, a score that reads only the fit set, a reproducible
search over a validated box (with a categorical estimator variant), the seed-fraction verdicts of
the chosen profile, its CLI checked, the shipped profile inside the box."""

import argparse
import json

import pytest

from twmr_drake.analysis import calibration as cal
from twmr_drake.cli import calibrate
from twmr_drake.cli.args import CliError
from twmr_drake.errors import TwmrError
from twmr_drake.hardware.system import load_profile

# A stand-in experiment set: two experiments cut to a fraction of a second (metrics, verdicts and
# margins are still computed; they disagree, which is fine for a determinism test).
QUICK = dict(experiments=("fig9", "fig13"), durations={"fig9": 0.3, "fig13": 0.3})


def test_same_seed_same_candidates_and_scores():
    a = cal.search(budget=3, seed=7, workers=1, progress=None, **QUICK)
    b = cal.search(budget=3, seed=7, workers=1, progress=None, **QUICK)
    assert len(a["candidates"]) == 3
    assert [c["values"] for c in a["candidates"]] == [c["values"] for c in b["candidates"]]
    assert [c["score"] for c in a["candidates"]] == [c["score"] for c in b["candidates"]]
    assert [c["stage"] for c in a["candidates"]][:2] == ["base", "lhs"]
    assert a["chosen"] == b["chosen"]
    c = cal.search(budget=3, seed=8, workers=1, progress=None, include_base=False, **QUICK)
    assert c["candidates"][0]["values"] != a["candidates"][1]["values"]
    for cand in a["candidates"]:
        assert not cal.outside_box(cand["values"], cal.DEFAULT_BOX)
        assert set(cand["experiments"]) == {"fig9", "fig13"}
        assert cand["score"] == pytest.approx(
            cand["agreeing"] + cal.MARGIN_WEIGHT * cand["mean_margin"]
        )
        for e in cand["experiments"].values():
            assert -1.0 <= e["margin"] <= 1.0
    json.dumps(a, allow_nan=False)  # JSON-ready


def test_polish_is_appended_to_the_same_global_search():
    a = cal.search(budget=4, seed=3, workers=1, polish_fraction=0.0, progress=None, **QUICK)
    b = cal.search(budget=5, seed=3, workers=1, polish_fraction=0.2, progress=None, **QUICK)
    assert [c["stage"] for c in a["candidates"]] == ["base", "lhs", "lhs", "refine"]
    assert [c["stage"] for c in b["candidates"]] == ["base", "lhs", "lhs", "refine", "polish"]
    assert [c["values"] for c in b["candidates"][:4]] == [c["values"] for c in a["candidates"]]
    # the polish moves one parameter of the best candidate
    best = max(b["candidates"][:4], key=lambda c: (c["score"], -c["index"]))["values"]
    moved = [k for k, v in b["candidates"][4]["values"].items() if v != best[k]]
    assert len(moved) == 1


def test_split_is_fixed_before_the_search():
    assert cal.FIT_SET == ("fig8", "fig10", "fig13", "fig15")
    assert cal.VALIDATION_SET == ("fig9", "fig12", "fig16", "fig17")
    assert cal.DEFAULT_EXPERIMENTS == cal.FIT_SET
    groups = [set(cal.FIT_SET), set(cal.VALIDATION_SET), set(cal.NOT_FITTED)]
    assert sum(len(g) for g in groups) == len(set.union(*groups))  # disjoint
    assert not set(cal.NOT_OBSERVATIONS) & set.union(*groups)  # fig7 (a simulation), fig18
    assert set.union(*groups) <= set(cal.simulated_experiments())


def _entry(agrees, margin):
    return {"agrees": agrees, "margin": margin, "failed_checks": [], "status": "completed"}


def test_the_score_ignores_validation_experiments():
    runs = {n: _entry(True, 0.5) for n in cal.FIT_SET}
    runs.update({n: _entry(False, -0.7) for n in cal.VALIDATION_SET})
    score = cal.fit_score(runs, cal.FIT_SET)
    assert score == {
        "agreeing": 4,
        "mean_margin": 0.5,
        "score": pytest.approx(4 + cal.MARGIN_WEIGHT * 0.5),
    }
    perturbed = dict(runs, fig9=_entry(True, 1.0), fig17=_entry(True, 0.9))
    del perturbed["fig12"]
    assert cal.fit_score(perturbed, cal.FIT_SET) == score
    assert cal.fit_score(dict(runs, fig8=_entry(False, -0.1)), cal.FIT_SET)["agreeing"] == 3
    with pytest.raises(ValueError, match="fig8"):
        cal.fit_score({n: runs[n] for n in cal.VALIDATION_SET}, cal.FIT_SET)


def test_search_simulates_only_the_fit_set_and_reports_validation_separately(tmp_path):
    result = cal.search(budget=3, seed=1, workers=1, progress=None, **QUICK)
    assert all(set(c["experiments"]) == {"fig9", "fig13"} for c in result["candidates"])
    cal.select_robust(result, [1], top=2, workers=1, progress=None)
    rob = result["robustness"]
    assert len(rob["candidates"]) == 2 and all(len(r["runs"]) == 1 for r in rob["candidates"])
    assert result["chosen"]["index"] in [r["index"] for r in rob["candidates"]]
    assert result["chosen"]["robust_score"] == max(r["robust_score"] for r in rob["candidates"])
    short = {"fig9": 0.3, "fig13": 0.3, "fig16": 0.3}
    ver = cal.evaluate_chosen(
        result,
        seeds=[0, 1],
        validation=("fig9", "fig16"),  # fig9 is fitted here: reported as fit, not validation
        extras=(),
        durations=short,
        workers=1,
        progress=None,
    )
    exps = ver["experiments"]
    assert {n: v["role"] for n, v in exps.items()} == {
        "fig9": "fit",
        "fig13": "fit",
        "fig16": "validation",
    }
    # the fit set's runs at seeds 0 (search) and 1 (selection) are reused, same durations
    assert exps["fig13"]["reused_seeds"] == [0, 1] and exps["fig16"]["reused_seeds"] == []
    for v in exps.values():
        assert v["runs"] == 2 and [e["seed"] for e in v["per_seed"]] == [0, 1]
        assert v["label"] == cal.verdict_label(v["passes"], 2)
        assert v["tolerance"]["accuracy"] == pytest.approx(1e-6)  # the profile's 1e-5 / 10
    chosen = dict(result["chosen"])
    post = cal.post_hoc(result, ("fig9", "fig16"), durations=short, workers=1, progress=None)
    assert post["names"] == ["fig16"] and len(post["runs"]) == 3  # fig9 is fitted here
    assert post["summary"]["fig16"]["agreeing_candidates"] <= 3
    assert result["chosen"] == chosen  # the post-hoc runs never change the choice
    cal.write_outputs(result, tmp_path)
    data = json.loads((tmp_path / "calibration.json").read_text())
    assert data["box"][0]["name"] == cal.DEFAULT_BOX[0].name and len(data["candidates"]) == 3
    assert "evidence" in data and data["verdicts"]["seeds"] == [0, 1]
    assert data["robustness"]["noise_seeds"] == [1]
    md = (tmp_path / "calibration.md").read_text()
    for text in (
        "parameters fitted against 2 observations",
        "### Fit set (fitted",
        "### Validation set (held out)",
        "Chosen values",
        "Observations not reproduced",
        "Selection",
        "Not fitted (held at the base profile's values",
        "After the choice: the held-out experiments over all searched candidates",
    ):
        assert text in md
    assert "--verdict-seeds 2" in md and "--robust-top 2" in md and "--post-hoc" in md
    assert cal.chosen_profile(result).validate() is not None


def test_verdicts_follow_the_one_rule_of_analysis_verdicts():
    from twmr_drake.analysis import verdicts

    assert cal.verdict_label is verdicts.verdict_label and cal.TIGHTER == verdicts.TIGHTER
    assert cal.VERDICT_SEEDS == (0, 1, 2, 3, 4)
    assert [cal.verdict_label(k, 5) for k in (5, 4, 3, 2, 1, 0)] == [
        "yes (5/5)",
        "yes (4/5)",
        "marginal (3/5)",
        "marginal (2/5)",
        "no (1/5)",
        "no (0/5)",
    ]


def test_latin_hypercube_fills_every_stratum():
    import numpy as np

    box = (
        cal.Parameter("drive_resistance.viscous", 0.0, 1.0),
        cal.Parameter("estimator.crossover_time_constant", 0.1, 10.0, log=True),
        cal.Parameter.categorical("estimator.kind", ("complementary", "kalman")),
    )
    pts = cal.latin_hypercube(box, 10, np.random.default_rng(0))
    lin = sorted(int(p["drive_resistance.viscous"] * 10) for p in pts)
    log = sorted(int((np.log10(p["estimator.crossover_time_constant"]) + 1) / 2 * 10) for p in pts)
    assert lin == list(range(10)) and log == list(range(10))
    kinds = [p["estimator.kind"] for p in pts]
    assert kinds.count("complementary") == kinds.count("kalman") == 5


@pytest.mark.parametrize(
    "param, match",
    [
        (cal.Parameter("drive_resistance.viscous", 0.2, 0.1), "drive_resistance.viscous.*low"),
        (
            cal.Parameter("drive_resistance.stiction", 0.0, float("nan")),
            "drive_resistance.stiction.*finite",
        ),
        (
            cal.Parameter("estimator.crossover_time_constant", 0.0, 1.0, log=True),
            "crossover_time_constant.*log",
        ),
        (cal.Parameter("gearbox.no_such_field", 0.0, 1.0), "gearbox.no_such_field"),
        (cal.Parameter("imu.accelerometer.bias[5]", 0.0, 1.0), r"imu.accelerometer.bias\[5\]"),
        (cal.Parameter("drive_resistance.viscous", -1.0, 0.1), "drive_resistance.viscous"),
        (cal.Parameter.categorical("estimator.kind", ("complementary", "fuzzy")), "estimator.kind"),
        (cal.Parameter.categorical("estimator.kind", ("kalman", "kalman")), "estimator.kind"),
    ],
)
def test_bad_box_is_refused_naming_the_parameter(param, match):
    with pytest.raises(ValueError, match=match):
        cal.validate_box((param,), load_profile("hardware"))


def test_duplicate_and_empty_boxes():
    p = cal.DEFAULT_BOX[0]
    with pytest.raises(ValueError, match=p.name):
        cal.validate_box((p, p))
    with pytest.raises(ValueError, match="empty"):
        cal.validate_box(())
    with pytest.raises(ValueError, match="budget"):
        cal.search(budget=0, progress=None, **QUICK)
    with pytest.raises(ValueError, match="fig99"):
        cal.search(budget=1, experiments=("fig99",), progress=None)


def test_default_box_is_valid_and_the_shipped_profile_lies_inside():
    hw = load_profile("hardware")
    cal.validate_box(cal.DEFAULT_BOX, hw)
    values = cal.values_of(hw, cal.DEFAULT_BOX)
    assert cal.outside_box(values, cal.DEFAULT_BOX) == []
    assert len(cal.DEFAULT_BOX) <= 8
    for p in cal.DEFAULT_BOX:
        assert p.reason and (p.unit or p.is_categorical)  # every range is documented
        assert not p.name.startswith("imu.")  # sensor noise and biases are not fitted
    assert cal.outside_box({"estimator.kind": "passthrough"}, cal.DEFAULT_BOX[-1:])


def test_the_shipped_profile_is_the_choice_of_its_shipped_evidence():
    """hardware.yaml cites calibration.md/.json beside it; the evidence's chosen values applied to
    its base profile give the shipped profile exactly; the search scored the fit set only and the
    verdicts report the held-out validation set separately."""
    from twmr_drake.hardware.system import PROFILE_DIR

    text = (PROFILE_DIR / "hardware.yaml").read_text()
    assert "calibration.md" in text and "calibration.json" in text
    data = json.loads((PROFILE_DIR / "calibration.json").read_text())
    assert (PROFILE_DIR / "calibration.md").read_text().startswith("# Calibration")
    assert cal.chosen_profile(data) == load_profile("hardware")
    assert data["experiments"] == list(cal.FIT_SET)
    assert all(set(c["experiments"]) == set(cal.FIT_SET) for c in data["candidates"])
    roles = {n: v["role"] for n, v in data["verdicts"]["experiments"].items()}
    assert [n for n, r in roles.items() if r == "validation"] == list(cal.VALIDATION_SET)
    assert data["verdicts"]["seeds"] == list(cal.VERDICT_SEEDS)
    assert [p["name"] for p in data["box"]] == [p.name for p in cal.DEFAULT_BOX]
    assert cal.command_line(data) in text.replace("\n#       ", " ")


def test_the_shipped_profile_holds_the_fixed_sensor_figures():
    from twmr_drake.hardware.overlay import overlay_value

    hw = load_profile("hardware")
    for path, value, unit, source in cal.FIXED_FIGURES:
        assert overlay_value(hw, path) == value and unit and source


def test_apply_values_sets_nested_fields_and_list_elements():
    hw = load_profile("hardware")
    c = cal.apply_values(
        hw, {"imu.accelerometer.bias[0]": -0.015, "drive_resistance.stiction": 0.07}
    )
    assert (
        c.imu.accelerometer.bias[0] == -0.015
        and c.imu.accelerometer.bias[1] == hw.imu.accelerometer.bias[1]
    )
    assert c.drive_resistance.stiction == 0.07
    assert hw == load_profile("hardware")  # the base is not modified


def _parser():
    parser = argparse.ArgumentParser(prog="twmr-drake")
    sub = parser.add_subparsers(dest="command")
    calibrate.register(sub)
    return parser


@pytest.mark.parametrize(
    "argv",
    [
        ["calibrate", "--budget", "0"],
        ["calibrate", "--budget", "-3"],
        ["calibrate", "--workers", "0"],
        ["calibrate", "--only", "fig18"],
        ["calibrate", "--only", "fig99"],
        ["calibrate", "--robust-top", "0"],
        ["calibrate", "--verdict-seeds", "-1"],
        ["calibrate", "--robustness-seeds", "a,b"],
        ["calibrate", "--base", "no_such_profile"],
    ],
)
def test_cli_rejects_bad_arguments(argv, tmp_path):
    if argv[1] in ("--budget", "--workers", "--robust-top", "--verdict-seeds"):
        with pytest.raises(SystemExit):  # out of its range: refused by the option's type
            _parser().parse_args(argv + ["--out", str(tmp_path)])
        return
    args = _parser().parse_args(argv + ["--out", str(tmp_path)])
    with pytest.raises((CliError, TwmrError)):  # a bad argument, or the library's own error
        args.func(args)


def test_cli_bad_budget_exits_2_through_main(tmp_path, capsys, monkeypatch):
    from twmr_drake.cli import app as cli

    if calibrate not in cli._COMMAND_MODULES:
        monkeypatch.setattr(cli, "_COMMAND_MODULES", cli._COMMAND_MODULES + (calibrate,))
    with pytest.raises(SystemExit) as exc:
        cli.main(["calibrate", "--budget", "0", "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "--budget" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:  # not an integer: argparse's own error, also status 2
        cli.main(["calibrate", "--budget", "many"])
    assert exc.value.code == 2


def test_line_scan_moves_one_parameter_over_its_grid():
    box = (
        cal.Parameter("drive_resistance.viscous", 0.0, 0.1, "N*m*s/rad", "test"),
        cal.Parameter("estimator.crossover_time_constant", 0.1, 1.0, "s", "test", log=True),
    )
    r = cal.search(
        box,
        budget=2 * cal.SCAN_POINTS * len(box) + 1,
        seed=5,
        workers=1,
        progress=None,
        polish_fraction=0.0,
        **QUICK,
    )
    scanned = [c for c in r["candidates"] if c["stage"] == "scan"]
    assert len(scanned) == cal.SCAN_POINTS * len(box) and r["scan"]
    first = scanned[
        : cal.SCAN_POINTS
    ]  # the viscous scan: the other parameter held, the grid points taken
    assert len({c["values"]["estimator.crossover_time_constant"] for c in first}) == 1
    grid = {0.0, 0.025, 0.05, 0.075, 0.1}
    assert {round(c["values"]["drive_resistance.viscous"], 12) for c in first} < grid
    assert "--polish-fraction 0" in cal.command_line(r)


def test_polish_and_scan_try_the_other_choice_of_a_categorical_parameter():
    box = (
        cal.Parameter.categorical("estimator.kind", ("complementary", "kalman"), "test"),
        cal.Parameter("drive_resistance.viscous", 0.0, 0.1, "N*m*s/rad", "test"),
    )
    r = cal.search(
        box, budget=4, seed=5, workers=1, progress=None, scan=False, include_base=False, **QUICK
    )
    assert [c["stage"] for c in r["candidates"]] == ["lhs", "lhs", "refine", "polish"]
    best = max(r["candidates"][:3], key=lambda c: (c["score"], -c["index"]))["values"]
    polished = r["candidates"][3]["values"]  # the first polish round: the kind's other choice
    assert polished["estimator.kind"] != best["estimator.kind"]
    assert polished["drive_resistance.viscous"] == best["drive_resistance.viscous"]
    pts = cal._scan_points(box[0], cal._to_unit(box[0], "kalman"))
    assert [cal._from_unit(box[0], u) for u in pts] == ["complementary"]
    assert "one of complementary, kalman" in cal.value_reasons(r)["estimator.kind"]


def test_sensitivity_varies_one_value_at_a_time(tmp_path):
    box = (cal.Parameter("drive_resistance.stiction", 0.0, 0.1, "N*m", "test"),)
    r = cal.search(box, budget=2, seed=2, workers=1, progress=None, **QUICK)
    runs = cal.sensitivity(r, workers=1, progress=None)
    assert len(runs) == cal.SCAN_POINTS + 1 - (
        r["chosen"]["values"]["drive_resistance.stiction"] in (0.0, 0.025, 0.05, 0.075, 0.1)
    )
    assert all(run["stage"] == "sensitivity" for run in runs)
    reasons = cal.value_reasons(r)
    assert "with only this value changed" in reasons["drive_resistance.stiction"]
    assert cal.command_line(r).endswith("--sensitivity")


def test_two_worker_processes_give_the_same_result():
    one = cal.search(budget=3, seed=11, workers=1, progress=None, **QUICK)
    two = cal.search(budget=3, seed=11, workers=2, progress=None, **QUICK)
    assert [(c["values"], c["score"]) for c in one["candidates"]] == [
        (c["values"], c["score"]) for c in two["candidates"]
    ]
