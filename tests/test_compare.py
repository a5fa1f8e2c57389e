"""The controller-by-task comparison and the fig11/fig12 experiments."""

import dataclasses
import json
import math

import numpy as np
import pytest

from twmr_drake.analysis.compare import TASKS, comparison_metrics, explain_outcome, task_scenario
from twmr_drake.analysis.experiments import judge
from twmr_drake.cli.app import main
from twmr_drake.control.registry import CONTROLLER_NAMES, controller_config
from twmr_drake.io.comparison import compare
from twmr_drake.io.report import run_experiment
from twmr_drake.scenarios import Ftpc, Fuzzy, Linear, Smc
from twmr_drake.sim.diagram import make_controller
from twmr_drake.sim.runner import simulate


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_every_pair_is_a_valid_scenario_with_a_controller(task, controller):
    s = task_scenario(task, controller)
    system = make_controller(s, 0.0)
    assert system.GetOutputPort("torque").size() == 1
    assert s.name == f"{task}_{controller}"


def test_controller_configs():
    assert controller_config("lqr").gains is None
    np.testing.assert_allclose(controller_config("linear_2k").gains, [-20, -1, -70, -3])
    assert isinstance(controller_config("flc"), Fuzzy) and isinstance(
        controller_config("ftpc"), Ftpc
    )
    assert isinstance(controller_config("smc"), Smc) and isinstance(
        controller_config("linear_k"), Linear
    )
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        controller_config("pid")
    with pytest.raises(ValueError, match="unknown task 'jump'"):
        task_scenario("jump", "lqr")


def test_comparison_metrics_of_the_lqr_tilt():
    r = simulate(task_scenario("tilt", "lqr"))
    k = comparison_metrics(r)
    assert k["settled"] and 0 < k["settling_time"] < 3
    assert k["iae_e3"] > 0 and k["control_effort"] > 0
    # ∫u² dt by the trapezoid rule, independently.
    u2 = r.torque**2
    assert k["control_effort"] == pytest.approx(
        float(np.sum(0.5 * (u2[1:] + u2[:-1]) * np.diff(r.t)))
    )


def test_compare_writes_table_json_and_figures(tmp_path):
    summary = compare(tmp_path, controllers=("lqr", "smc"), tasks=("tilt",), progress=None)
    data = json.loads((tmp_path / "compare.json").read_text())
    assert data["profile"] == "nominal" and data["tasks"] == ["tilt"] and len(summary["rows"]) == 2
    assert [r["controller"] for r in data["rows"]] == ["lqr", "smc"]
    for key in (
        "settled",
        "settling_time",
        "max_abs_x",
        "max_abs_u",
        "steady_state_error",
        "iae_e1",
        "iae_e3",
        "control_effort",
        "status",
    ):
        assert key in data["rows"][0]
    assert (tmp_path / "tilt.png").stat().st_size > 10_000
    assert "| tilt | lqr | settled |" in (tmp_path / "compare.md").read_text()


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["compare", "--controllers", "lqr,pid"], "unknown controller/task pid"),
        (["compare", "--tasks", "fly"], "unknown controller/task fly"),
        (["compare", "--profile", "moon"], "unknown profile moon"),
    ],
)
def test_compare_bad_arguments(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["fig11", "fig11_delta0", "fig12_lqr_surface"])
def test_fig11_fig12_criteria_in_the_nominal_model(name):
    e = run_experiment(name, None, write_files=False)
    assert e["agrees"], e.get("reason")
    assert judge(name, e["metrics"], e["status"], e["fell_at"])


def test_fig12_nominal_settles_before_the_papers_window_after_the_papers_push():
    """docs/comparison-controllers.md: after the 0.15 m push the nominal SMC does not fall and
    settles before the paper's 20-35 s window, the one check it fails."""
    e = run_experiment("fig12", None, write_files=False)
    assert e["status"] == "completed" and e["fell_at"] is None
    assert abs(e["metrics"]["push_displacement"] - 0.15) <= 0.03
    assert e["metrics"]["settling_time"] < 20.0
    assert not e["agrees"] and len(e["failed_checks"]) == 1
    assert "settling_time" in e["failed_checks"][0]


def test_ftpc_zero_region_leaves_a_steady_state_error_and_none_without():
    with_zone = run_experiment("fig11", None, write_files=False)["metrics"]["steady_state_error"]
    without = run_experiment("fig11_delta0", None, write_files=False)["metrics"][
        "steady_state_error"
    ]
    assert 0.05 < abs(with_zone) < 0.12 and abs(without) < 0.005


def test_slope_task_starts_off_the_slope_equilibrium_and_discriminates():
    # θ_e of (11) independently: arcsin(r sin φ (m_p + m_w) / (m_p l)).
    s = task_scenario("slope", "lqr")
    p = s.plant.params
    phi = math.radians(s.slope_deg)
    theta_e = math.asin(
        p.wheel_radius
        * math.sin(phi)
        * (p.pendulum_mass + p.wheel_mass)
        / (p.pendulum_mass * p.com_distance)
    )
    assert s.initial_state[2] == pytest.approx(theta_e + 0.1)
    rows = [comparison_metrics(simulate(task_scenario("slope", c))) for c in CONTROLLER_NAMES]
    outcomes = {
        (r["status"], None if r["settling_time"] is None else round(r["settling_time"], 2))
        for r in rows
    }
    assert len(outcomes) >= 4  # started at θ_e, all six rows were the same (settled at 0 s)
    assert len({round(r["iae_e3"], 4) for r in rows}) == len(rows)


@pytest.fixture(scope="module")
def tilt_comparison(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    summary = compare(out, tasks=("tilt",), progress=None, bar=False)
    return summary, (out / "compare.md").read_text()


def test_compare_md_has_one_sentence_per_run_from_its_arrays(tilt_comparison):
    summary, md = tilt_comparison
    assert len(summary["rows"]) == len(CONTROLLER_NAMES)
    for row in summary["rows"]:
        sentence = row["explanation"]
        assert f"- **{row['controller']}** {sentence}" in md
        assert sentence.endswith(".") and sentence.count(". ") == 0  # one sentence
        if row["settled"]:
            assert sentence.startswith(f"settled at {row['settling_time']:.2f} s")
        elif row["status"] == "fell":
            assert sentence.startswith(f"fell at {row['fell_at']:.2f} s because ")
        else:
            assert sentence.startswith("did not settle")


def test_the_flc_fall_names_its_range_from_the_data(tilt_comparison):
    summary, _ = tilt_comparison
    (row,) = [r for r in summary["rows"] if r["controller"] == "flc"]
    assert row["status"] == "fell"  # the 0.1 rad tilt's known fall (at about 0.63 s)
    # Independently: the share of samples with |θ̇| beyond m4 while |θ| < 0.2 rad.
    r = simulate(task_scenario("tilt", "flc"))
    m4 = task_scenario("tilt", "flc").controller.ranges[3]
    n = int(np.flatnonzero(np.abs(r.state[:, 2]) > 0.2)[0])
    share = np.mean(np.abs(r.measured[:n, 3]) > m4)
    assert share > 0.5
    assert f"thetadot (e4) left the FLC's range m4 = {m4:.3g} rad/s" in row["explanation"]
    assert f"in {100 * share:.0f} % of the samples" in row["explanation"]
    assert f"passed 0.2 rad at {r.t[n]:.2f} s" in row["explanation"]
    assert row["causes"] and row["evidence"]["torque"] is None  # no torque limit, nominal


def test_a_saturated_fall_names_the_torque_limit():
    s = dataclasses.replace(task_scenario("tilt", "lqr"), torque_limit=0.05, duration=3.0)
    r = simulate(s)
    why = explain_outcome(r)
    assert r.status == "fell" and why["outcome"] == "fell"
    n = int(np.flatnonzero(np.abs(r.state[:, 2]) > 0.2)[0])
    seconds = np.sum(np.abs(r.torque[:n]) >= 0.98 * 0.05) * s.controller_period
    assert f"the torque was at its ±0.05 N·m limit for {seconds:.2f} s" in why["sentence"]
    assert why["causes"][0].startswith("the torque")
