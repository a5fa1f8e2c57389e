"""Robust verdicts: the fraction labels, the 4/5 rule, seeds and the tolerance check."""

import pytest

from twmr_drake.analysis import verdicts as V
from twmr_drake.analysis.experiments import scenario_for
from twmr_drake.sim.diagram import make_closed_loop


@pytest.mark.parametrize(
    "passes, runs, label, agrees",
    [
        (5, 5, "yes (5/5)", True),
        (4, 5, "yes (4/5)", True),
        (3, 5, "marginal (3/5)", False),
        (2, 5, "marginal (2/5)", False),
        (1, 5, "no (1/5)", False),
        (0, 5, "no (0/5)", False),
        (8, 10, "yes (8/10)", True),
        (7, 10, "marginal (7/10)", False),
        (2, 10, "no (2/10)", False),
        (1, 1, "yes", True),
        (0, 1, "no", False),
    ],
)
def test_labels_and_the_four_of_five_rule(passes, runs, label, agrees):
    assert V.verdict_label(passes, runs) == label
    assert V.agrees(passes, runs) is agrees
    assert (V.verdict_class(passes, runs) == "yes") is agrees


def test_the_rule_has_one_home():
    assert V.AGREE_AT == pytest.approx(4 / 5) and V.DISAGREE_AT == pytest.approx(1 / 5)
    assert V.DEFAULT_SEEDS >= 5 and V.TIGHTER == 10.0


@pytest.mark.parametrize("passes, runs", [(-1, 5), (6, 5), (0, 0)])
def test_impossible_counts_are_refused(passes, runs):
    with pytest.raises(ValueError):
        V.verdict_class(passes, runs)


def test_seeds_start_at_the_scenarios_own():
    assert V.seeds_for(0, 5) == [0, 1, 2, 3, 4]
    assert V.seeds_for(7, 2) == [7, 8]
    with pytest.raises(ValueError):
        V.seeds_for(0, 0)


def test_noise_and_accuracy_of_the_profiles():
    assert not V.is_noisy("nominal") and V.is_noisy("hardware")
    assert V.default_accuracy("nominal") == 1e-6 and V.default_accuracy("hardware") == 1e-5


def test_robust_verdict_counts_runs_and_compares_the_tight_run():
    runs = [
        {"seed": s, "agrees": ok, "margin": m} for s, ok, m in [(0, True, 0.3), (1, False, -0.1)]
    ]
    runs += [{"seed": s, "agrees": True, "margin": 0.2} for s in (2, 3, 4)]
    v = V.robust_verdict(runs, {"accuracy": 1e-6, "agrees": False, "margin": -0.05})
    assert v["label"] == "yes (4/5)" and v["agrees"] is True and v["seeds"] == [0, 1, 2, 3, 4]
    assert v["per_seed"] == [True, False, True, True, True]
    assert v["tolerance"] == {"accuracy": 1e-6, "agrees": False, "matches": False, "margin": -0.05}
    one = V.robust_verdict([{"seed": 0, "agrees": False, "margin": -1.0}])
    assert one["label"] == "no" and "tolerance" not in one


def test_run_metrics_is_plain_data_and_judged():
    r = V.run_metrics(V.RunTask("fig7", "nominal", 0))
    assert r["agrees"] is True and r["margin"] > 0 and r["failed_checks"] == []
    assert r["status"] == "completed" and isinstance(r["metrics"]["settling_time"], float)


def test_profile_overlay_switches_one_effect_off():
    config = V.profile_config("hardware", (("gearbox.backlash", False),))
    assert config.gearbox.backlash is False
    assert V.profile_config("hardware").gearbox.backlash is True


def test_a_tolerance_run_given_its_default_runs_force_is_the_run_that_solves_it():
    # the default run's solve (reproduce's FullRun: make_closed_loop under the profile's name)
    force = make_closed_loop(scenario_for("fig8", "nominal"), hardware="nominal").scenario.push
    tight = V.default_accuracy("nominal") / V.TIGHTER
    task = V.RunTask("fig8", "nominal", 0, tight, role="tolerance")
    solving = V.run_metrics(task)
    given = V.run_metrics(
        V.RunTask("fig8", "nominal", 0, tight, role="tolerance", force=force.force)
    )
    for r in (solving, given):
        r.pop("wall_time_s")
    assert given == solving and force.force > 0
