"""The headline claim: task scenarios, cell comparison and the sentence, on synthetic tables."""

import pytest

from twmr_drake.analysis import headline as H
from twmr_drake.control.registry import controller_config
from twmr_drake.scenarios import builtin_scenario


def cell(runs=1, falls=0, settled=0, settling_time=None, iae_e1=1.0, **extra):
    base = dict(
        runs=runs,
        falls=falls,
        settled=settled,
        settling_time=settling_time,
        iae_e1=iae_e1,
        fell_at=2.0 if falls else None,
        torque_saturated=0,
        speed_saturated=0,
    )
    return {**base, **extra}


def test_task_scenarios_use_the_registry_and_the_papers_push():
    for task in H.TASKS:
        for c in H.CONTROLLERS:
            s = H.headline_scenario(task, c)
            assert s.duration > 0
    # the paper's push is Fig. 8's: its scenario with the controller swapped
    fig8 = builtin_scenario("fig8")
    for c in H.CONTROLLERS:
        s = H.headline_scenario("push", c)
        assert s.push == fig8.push and s.duration == fig8.duration
        assert s.controller == controller_config(c)
    assert H.shared_experiments(["fig8", "fig15", "fig16", "fig9"]) == {
        ("push", "flc"): "fig8",
        ("reference (3)-(4)", "flc"): "fig15",
        ("reference (15)", "flc"): "fig16",
    }
    with pytest.raises(ValueError, match="unknown headline task"):
        H.headline_scenario("slope", "flc")


@pytest.mark.parametrize(
    "a, b, expected",
    [
        (cell(falls=0), cell(falls=1, runs=1), ("better", "falls")),
        (
            cell(runs=5, falls=1, settled=4, settling_time=3.0),
            cell(runs=5, settled=5, settling_time=9.0),
            ("worse", "falls"),
        ),
        (
            cell(runs=5, settled=5, settling_time=3.0),
            cell(runs=5, settled=3, settling_time=1.0),
            ("better", "settles"),
        ),
        (
            cell(settled=1, settling_time=3.0),
            cell(settled=1, settling_time=6.0),
            ("better", "settling time"),
        ),
        (
            cell(settled=1, settling_time=3.0),
            cell(settled=1, settling_time=3.2),
            ("tie", "settling time"),
        ),
        (cell(iae_e1=2.0), cell(iae_e1=1.0), ("worse", "wheel error (IAE)")),
        (cell(iae_e1=1.0), cell(iae_e1=1.05), ("tie", "wheel error (IAE)")),
        (cell(falls=1), cell(falls=1), ("tie", "falls")),
    ],
)
def test_compare_cells(a, b, expected):
    assert H.compare_cells(a, b) == expected


def _table(flc_tilt):
    return {
        "tilt": {
            "flc": flc_tilt,
            "linear_k": cell(settled=1, settling_time=9.0),
            "linear_2k": cell(settled=1, settling_time=4.0),
            "lqr": cell(settled=1, settling_time=0.3),
        },
        "push": {
            "flc": cell(settled=1, settling_time=2.0),
            "linear_k": cell(falls=1),
            "linear_2k": cell(settled=1, settling_time=8.0),
            "lqr": cell(settled=1, settling_time=2.0),
        },
    }


def test_sentence_when_the_claim_holds():
    claim = H.claim_sentence("p", _table(cell(settled=1, settling_time=1.0)))
    assert claim["holds"] == "yes" and claim["wins"] == ["tilt", "push"]
    assert claim["sentence"].startswith(
        "p: the claim holds: the FLC does better than k in 2 of 2 and than 2k in 2 of 2 tasks"
    )
    assert claim["because"].startswith(
        "p: against k the FLC does better in 2, ties in 0 and does worse in 0 of 2 tasks"
    )


def test_sentence_names_the_task_the_loser_and_the_mechanism():
    flc = cell(falls=1, range_exceeded=[0.0, 0.8, 0.3, 0.98])
    modes = {
        "flc": {"sigma": 0.17, "zeta": -0.12},
        "linear_k": {"sigma": 0.23, "zeta": -0.16},
        "linear_2k": {"sigma": 0.17, "zeta": -0.12},
    }
    claim = H.claim_sentence("nominal", _table(flc), modes)
    assert claim["holds"] == "partly" and claim["wins"] == ["push"]
    assert claim["per_task"]["tilt"] == {
        "vs k": "worse",
        "on vs k": "falls",
        "vs 2k": "worse",
        "on vs 2k": "falls",
    }
    assert claim["sentence"] == (
        "nominal: the claim holds only in part: the FLC does better than k in 1 of 2 and than 2k "
        "in 1 of 2 tasks, its rivals losing through a growing or less damped slow mode (k); it "
        "does worse against k in tilt (the FLC's membership saturation (its gain below k), a "
        "growing or less damped slow mode); "
        "against 2k in tilt (the FLC's membership saturation (its gain below k), the FLC's gain "
        "falling from 2k toward k away from the origin)."
    )
    s = claim["because"]
    assert s.startswith("nominal: against k the FLC does better in 1")
    assert "membership saturation (theta-dot error beyond m4 = 0.2 in 98 % of the samples" in s
    # k loses the push by falling: its slow mode grows faster than the FLC's
    assert "k losing through a faster-growing slow mode (σ = +0.230 vs +0.170 1/s) (push)" in s
    # against 2k (the FLC's linearization) the FLC's large-signal gain is named
    assert "the same linearized loop as 2k" in s and "toward k away from it" in s
    details = claim["details"]
    assert details[0].startswith("in tilt the FLC loses to k on falls (falls 1/1 vs settles 1/1")


def test_sentence_when_the_claim_fails_everywhere_and_saturation_is_named():
    table = _table(cell(falls=1))
    table["push"]["flc"] = cell(runs=1, falls=1, torque_saturated=1, speed_saturated=1)
    table["push"]["linear_k"] = cell(runs=1, falls=1)
    claim = H.claim_sentence("hardware", table)
    assert claim["holds"] == "no" and claim["wins"] == []
    assert claim["sentence"].startswith("hardware: the claim does not hold")
    assert "drive torque saturation before the fall" in claim["because"]
    assert "the wheel at the speed limit before the fall" in claim["because"]
    assert "ties in 1" in claim["because"]  # both fall in the push against k


def test_ties_with_the_same_linearization_are_named():
    table = {"tilt": {c: cell(settled=1, settling_time=2.0) for c in H.CONTROLLERS}}
    modes = {c: {"sigma": -0.5, "zeta": 0.4} for c in ("flc", "linear_2k")}
    modes["linear_k"] = {"sigma": -0.2, "zeta": 0.2}
    claim = H.claim_sentence("p", table, modes)
    assert claim["holds"] == "no"
    assert "where they tie the FLC is the 2k loop near the origin" in claim["because"]
    assert "the k loop" not in claim["because"]


def test_headline_table_aggregates_seed_runs():
    runs = [
        dict(
            task="tilt",
            controller="flc",
            profile="hardware",
            seed=s,
            status=st,
            fell_at=f,
            settled=ok,
            settling_time=t,
            iae_e1=1.0,
            torque_saturated=False,
            speed_saturated=sat,
            range_exceeded=[0.0, 0.0, 0.0, 0.1],
        )
        for s, st, f, ok, t, sat in [
            (0, "completed", None, True, 2.0, False),
            (1, "completed", None, True, 4.0, True),
            (2, "fell", 3.0, False, None, True),
        ]
    ]
    c = H.headline_table(runs)["hardware"]["tilt"]["flc"]
    assert (c["runs"], c["falls"], c["settled"], c["settling_time"]) == (3, 1, 2, 3.0)
    assert c["speed_saturated"] == 2 and c["fell_at"] == 3.0
    assert c["range_exceeded"] == [0.0, 0.0, 0.0, 0.1]


def test_one_headline_run_is_plain_data():
    r = H.run_headline(H.HeadlineRun("tilt", "lqr", "nominal", 0))
    assert r["status"] == "completed" and r["settled"] is True and r["settling_time"] < 3.0
    assert r["torque_saturated"] is False and r["range_exceeded"] is None
