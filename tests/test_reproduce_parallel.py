"""reproduce in worker processes: the same results as serially, and the report's new sections."""

import json

import numpy as np
import pytest

from twmr_drake.analysis.explain import ABLATIONS
from twmr_drake.analysis.headline import HeadlineRun, observation, run_headline
from twmr_drake.analysis.pool import MAX_WORKERS
from twmr_drake.analysis.verdicts import RunTask, run_metrics
from twmr_drake.io.report import VOLATILE_KEYS, reproduce, write_report
from twmr_drake.io.sections import agrees_cell, disagreement_lines

#: fig9 disagrees under the hardware profile (linear k does not fall: calibration.md), so it is
#: explained on the hardware loop; fig7 and fig13 are short.
NAMES = ("fig7", "fig9", "fig13")
PROFILES = ("nominal", "hardware")


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in VOLATILE_KEYS}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for workers in (1, 2):
        d = tmp_path_factory.mktemp(f"workers{workers}")
        summary = reproduce(
            d,
            names=NAMES,
            profiles=PROFILES,
            progress=lambda s: None,
            mcap=False,
            seeds=2,
            workers=workers,
            ablations=True,
            headline=True,
            headline_tasks=("tilt",),
            bar=False,
        )
        out[workers] = (d, summary)
    return out


def test_parallel_results_are_the_serial_ones_bit_for_bit(runs):
    (serial_dir, serial), (parallel_dir, parallel) = runs[1], runs[2]
    assert serial["workers"] == 1 and parallel["workers"] == 2
    a = json.loads((serial_dir / "summary.json").read_text())
    b = json.loads((parallel_dir / "summary.json").read_text())
    assert json.dumps(_strip(a), sort_keys=True) == json.dumps(_strip(b), sort_keys=True)
    for profile in PROFILES:
        for name in NAMES:
            with (
                np.load(serial_dir / profile / f"{name}.npz") as x,
                np.load(parallel_dir / profile / f"{name}.npz") as y,
            ):
                assert x.files == y.files
                for k in x.files:
                    assert np.array_equal(x[k], y[k]), (profile, name, k)
            assert (serial_dir / profile / f"{name}.yaml").read_text() == (
                parallel_dir / profile / f"{name}.yaml"
            ).read_text()
    assert (serial_dir / "report.md").read_text() == (parallel_dir / "report.md").read_text()
    assert serial["headline"]["table"] == parallel["headline"]["table"]


def test_summary_has_fractions_tolerance_and_ablations(runs):
    _, summary = runs[2]
    by = {(e["name"], e["profile"]): e for e in summary["experiments"]}
    nominal, hardware = by[("fig7", "nominal")], by[("fig7", "hardware")]
    assert nominal["verdict"]["runs"] == 1 and nominal["verdict"]["label"] == "yes"
    assert hardware["verdict"]["runs"] == 2 and hardware["verdict"]["seeds"] == [0, 1]
    assert hardware["verdict"]["label"].endswith("/2)")
    for e in summary["experiments"]:
        tight = 1e-7 if e["profile"] == "nominal" else 1e-6
        assert e["verdict"]["tolerance"]["accuracy"] == pytest.approx(tight, rel=1e-12)
        assert isinstance(e["verdict"]["tolerance"]["matches"], bool)
    # fig9 under hardware disagrees and is explained on the hardware loop (linear k, its slow mode)
    fig9 = by[("fig9", "hardware")]
    assert fig9["agrees"] is False and fig9["verdict"]["label"] == "no (0/2)"
    assert [r["ablation"] for r in fig9["ablations"]["rows"]] == list(ABLATIONS)
    assert fig9["slow_mode"]["gains_kind"] == "linear" and "sigma" in fig9["slow_mode"]
    assert "σ = " in fig9["reason"] and "One effect off at a time" in fig9["reason"]
    # an agreeing hardware row is not explained
    assert by[("fig13", "hardware")]["agrees"] and "ablations" not in by[("fig13", "hardware")]


def test_report_md_has_the_new_sections(runs):
    d, summary = runs[2]
    text = (d / "report.md").read_text()
    assert "## Verdicts over seeds" in text and "only 'yes' counts as agreeing" in text
    assert "| experiment | profile | verdict | seed 0 | seed 1 | tol/10 |" in text
    assert "## Ablations: one hardware effect off at a time" in text
    assert "| fig9 | hardware |" in text.split("## Ablations")[1]
    assert "## The headline claim" in text and "### hardware" in text


def test_a_hardware_disagreement_with_the_papers_simulation_is_not_counted():
    """fig7 is the paper's simulation: a hardware profile's disagreement with it is shown, marked
    and listed apart, not counted (a synthetic entry: the shipped profile agrees with fig7)."""
    e = {"name": "fig7", "profile": "hardware", "agrees": False, "reason": "why."}
    e["verdict"] = {"label": "no (0/2)", "agrees": False, "runs": 2}
    assert agrees_cell(e) == "**no (0/2)** (not counted)"
    assert any(
        line.startswith("- fig7 (hardware), not counted: ") for line in disagreement_lines([e])
    )
    nominal = dict(e, profile="nominal")
    assert agrees_cell(nominal) == "**no (0/2)**"


def test_report_md_headline_section_from_a_summary(tmp_path):
    cell = dict(runs=1, falls=0, settled=1, settling_time=2.0, iae_e1=0.5, fell_at=None)
    tasks = {"tilt": {c: dict(cell) for c in ("flc", "linear_k", "linear_2k", "lqr")}}
    tasks["tilt"]["linear_k"] = dict(cell, falls=1, settled=0, settling_time=None, fell_at=3.2)
    claim = {
        "holds": "partly",
        "per_task": {
            "tilt": {
                "vs k": "better",
                "on vs k": "falls",
                "vs 2k": "tie",
                "on vs 2k": "settling time",
            }
        },
        "sentence": "nominal: the claim holds only in part — a sentence.",
    }
    summary = {
        "experiments": [],
        "headline": {"table": {"nominal": tasks}, "claims": {"nominal": claim}, "modes": {}},
    }
    write_report(summary, tmp_path / "report.md")
    text = (tmp_path / "report.md").read_text()
    assert "### nominal" in text
    assert "| task | flc | linear_k | linear_2k | lqr | FLC vs k | FLC vs 2k |" in text
    assert "| tilt | settles 2.0 s | falls at 3.2 s |" in text
    assert "better (falls) | tie (settling time) |" in text
    assert "nominal: the claim holds only in part — a sentence." in text


def test_a_headline_run_taken_from_an_experiment_s_run_is_that_run():
    """The FLC's headline run along reference (15) is fig16's run (shared_experiments): the
    observation kept by fig16's metrics-only run is the one its own headline run gives."""
    seed = 1
    shared = run_metrics(
        RunTask("fig16", "hardware", seed, headline=True),
        observe=lambda result: observation(result, "hardware"),
    )["headline"]
    own = run_headline(HeadlineRun("reference (15)", "flc", "hardware", seed))
    assert {k: own[k] for k in shared} == shared


@pytest.mark.parametrize("workers", [0, -1, MAX_WORKERS + 1, 1.7, True, "2"])
def test_reproduce_refuses_a_bad_worker_count_before_any_work(tmp_path, workers):
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=rf"workers must be an integer in \[1, {MAX_WORKERS}\]"):
        reproduce(out, names=("fig7",), workers=workers, bar=False)
    assert not out.exists()
