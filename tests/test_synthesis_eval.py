"""The validation, certificates and speed measurement of a synthesized FLC (issue 14, part 2).

Tiny sizes: a few Drake runs per test, in this process (``workers=1``).
"""

import dataclasses
import json
import math

import numpy as np
import pytest

from twmr_drake.analysis import bench, synthesis
from twmr_drake.analysis import synthesis_eval as se
from twmr_drake.analysis.batch import OUTCOMES, SETTLED, classify_result, classify_series
from twmr_drake.analysis.bench import search_throughput
from twmr_drake.analysis.roa.loop import FuzzyLaw, RuleBaseLaw
from twmr_drake.cli.app import main
from twmr_drake.control.configs import Fuzzy
from twmr_drake.control.design import design_lqr
from twmr_drake.control.rulebase import fuzzy_torque, output_parameters
from twmr_drake.errors import SweepConfigError
from twmr_drake.io.synthesis_plots import push_recovery_curve, write_validation
from twmr_drake.model.paper import EXPERIMENTAL_GAINS, PAPER_RANGES
from twmr_drake.scenarios import Push
from twmr_drake.sim.runner import simulate

WIDE = [1.0, 1.0, 0.6, 2.0]  # m_j [m, m/s, rad, rad/s] of the hand-made test FLC


@pytest.fixture(scope="module")
def hand_flc():
    """A hand-made FLC: the vertex rule of half the LQR gains (gain K at the origin), wide
    ranges, given by its output parameters n1..n8."""
    n = output_parameters(0.5 * design_lqr(None).K, WIDE)
    return Fuzzy(output_parameters=n.tolist(), ranges=list(WIDE))


def _perturbed():
    """The hand FLC with its outputs scaled unevenly: not vertex-matched (triple terms)."""
    n = output_parameters(0.5 * design_lqr(None).K, WIDE)
    return Fuzzy(
        output_parameters=(n * [1.1, 0.9, 1, 1.05, 0.95, 1, 1.1, 0.9]).tolist(), ranges=WIDE
    )


@pytest.fixture(scope="module")
def tiny(hand_flc):
    return se.validate(
        {"hand": hand_flc},
        profiles=("nominal", "hardware"),
        seeds=2,
        n_states=3,
        baselines=("lqr",),
        push=False,
        tracking=False,
        workers=1,
    )


# ------------------------------------------------------------------------------- held-out states
def test_held_out_states_are_in_the_box_and_not_a_default_rng_draw():
    lo, hi = se.held_out_box()
    x = se.held_out_states(50, seed=3)
    assert x.shape == (50, 4) and np.all(x >= lo) and np.all(x <= hi)
    assert np.array_equal(x, se.held_out_states(50, seed=3))  # seeded
    search = lo + (hi - lo) * np.random.default_rng(3).random((50, 4))  # a search's draws
    assert not np.any(np.all(np.isclose(x[:, None, :], search[None, :, :]), axis=-1))


@pytest.mark.parametrize("n", [0, -1, 2.5, True])
def test_held_out_states_refuse_bad_sizes(n):
    with pytest.raises(SweepConfigError, match="n_states"):
        se.held_out_states(n)


# ------------------------------------------------------------------------------------ validate
def test_validate_table_keys(tiny):
    assert tiny["controllers"] == ["hand", "lqr"] and tiny["synthesized"] == ["hand"]
    assert {(r["controller"], r["profile"]) for r in tiny["rows"]} == {
        (c, p) for c in ("hand", "lqr") for p in ("nominal", "hardware")
    }
    keys = {"settled_fraction", "seed_fractions", "fell_fraction", "saturation_time"}
    assert all(keys | {"speed_limit_time", "n_states", "n_seeds"} <= set(r) for r in tiny["rows"])
    assert tiny["seeds"] == {"nominal": [0], "hardware": [0, 1]}
    assert len(tiny["states"]) == 3 and tiny["sentences"]


def test_settled_fractions_match_a_recount_of_the_outcomes(tiny):
    for r in tiny["rows"]:
        codes = tiny["outcomes"][r["controller"]][r["profile"]]  # [seed][state]
        assert len(codes) == r["n_seeds"] and all(len(c) == 3 for c in codes)
        flat = [c for per_seed in codes for c in per_seed]
        assert r["settled_fraction"] == pytest.approx(flat.count(SETTLED) / len(flat))
        assert r["fell_fraction"] == pytest.approx(flat.count(OUTCOMES.index("fell")) / len(flat))
        for frac, per_seed in zip(r["seed_fractions"], codes, strict=True):
            assert frac == pytest.approx(per_seed.count(SETTLED) / len(per_seed))
        # the nominal model has no torque or speed limit; the hardware profile has both
        assert (r["saturation_time"] is None) == (r["profile"] == "nominal")
        ex = r["range_exceeded"]  # a fuzzy controller's, per input
        assert (ex is None) == (r["controller"] == "lqr")
        assert ex is None or (len(ex) == 4 and all(0.0 <= v <= 1.0 for v in ex))


def test_an_outcome_matches_an_independent_drake_run(tiny, hand_flc):
    # The first held-out state with the hand FLC, nominal: simulate and classify here.
    s = dataclasses.replace(
        se._regulation("hand", hand_flc), initial_state=[float(v) for v in tiny["states"][0]]
    )
    r = simulate(s, compute_metrics=False)
    name, _ = classify_series(
        r.t, r.state, x_target=0.0, theta_r=0.0, duration=s.duration, fell=r.status == "fell"
    )
    assert tiny["outcomes"]["hand"]["nominal"][0][0] == OUTCOMES.index(name)


def test_push_tolerance_brackets_recovery():
    res = se._run_push(
        dict(name="lqr", config=se.controller_set((), ("lqr",))["lqr"], profile="nominal", seed=0)
        | dict(trials=6, run=synthesis.PUSH_RUN)
    )
    lo, hi = res["bracket"]
    assert res["impulse"] == lo and 0 < lo < hi and res["closed"]
    assert len(res["trials"]) <= 6 and hi - lo == pytest.approx(synthesis.PUSH_MAX_IMPULSE / 2**5)
    tried = dict(res["trials"])
    assert tried[lo] is True and tried[hi] is False
    # independent runs at both ends, classified here: the bracket's ends recover / do not
    for impulse, expected in ((lo, True), (hi, False)):
        ok = []
        for sign in (1.0, -1.0):
            push = Push(start=1.0, force=sign * impulse / 0.1, duration=0.1)  # the protocol's pulse
            s = dataclasses.replace(
                se._regulation("lqr", se.controller_set("lqr", ())["lqr"], push=push),
                duration=synthesis.PUSH_RUN,
            )
            r = simulate(s, compute_metrics=False)
            ok.append(classify_result(r)[0] == "settled")
        assert all(ok) == expected


@pytest.mark.parametrize("points, rounds", [(2, 8), (16, 3), (5, 2)])
@pytest.mark.parametrize("threshold", [0.0123, 3.3, 9.99, 12.0])
def test_push_protocol_brackets_a_known_threshold(points, rounds, threshold):
    calls = []

    def recovered_of(impulses):
        calls.append(len(impulses))
        return np.asarray(impulses) <= threshold

    res = synthesis.push_tolerance(recovered_of, max_impulse=10.0, points=points, rounds=rounds)
    lo, hi = res["bracket"]
    if threshold >= 10.0:  # recovers at the top: a lower bound, found in one round
        assert res == {**res, "impulse": 10.0, "closed": False} and calls == [points]
        return
    assert lo <= threshold < hi and res["closed"] and res["impulse"] == lo
    assert hi - lo == pytest.approx(10.0 / points**rounds)
    assert calls == [points] + [points - 1] * (rounds - 1)


def test_sentences_say_who_wins_from_the_numbers():
    def row(c, p, frac, push):
        return dict(
            controller=c,
            profile=p,
            settled_fraction=frac,
            fell_fraction=1.0 - frac,
            push_tolerance=push,
            saturation_time=None,
            speed_limit_time=None,
        )

    result = {
        "controllers": ["syn", "a", "b"],
        "synthesized": ["syn"],
        "profiles": ["nominal"],
        "rows": [
            row("syn", "nominal", 0.5, 1.0),
            row("a", "nominal", 0.2, 1.02),
            row("b", "nominal", 0.9, 0.4),
        ],
    }
    settled, push, why = se.validation_sentences(result)
    assert "wins against a (20%" in settled and "loses against b (90%" in settled
    assert "wins against b (0.40" in push and "tie (within 5 %) with a" in push
    assert "50% fall" in why and "no torque or speed limit" in why


def test_write_validation_files(tiny, tmp_path):
    paths = write_validation(tiny, tmp_path / "out")
    names = sorted(p.rsplit("/", 1)[-1] for p in paths)
    assert names == ["validation.json", "validation.md"]  # no push or tracking in the tiny run
    md = (tmp_path / "out" / "validation.md").read_text()
    assert md.count("| hand |") == 2 and "held-out stream" in md


def test_push_recovery_curve_is_the_share_of_seeds_at_or_above():
    grid = np.array([0.0, 0.5, 1.0, 1.5, 2.5])
    assert push_recovery_curve([1.0, 2.0, None], grid).tolist() == [1.0, 1.0, 1.0, 0.5, 0.0]


# ---------------------------------------------------------------------------------- certificates
def test_rule_base_law_expands_any_rule_base():
    rng = np.random.default_rng(7)
    n = rng.normal(size=8) * 15.0
    law = RuleBaseLaw(n, PAPER_RANGES)
    e = rng.uniform(-1.2, 1.2, size=(3000, 4)) * PAPER_RANGES
    assert np.allclose(law.polynomial_torque(e), fuzzy_torque(e, n, PAPER_RANGES), atol=1e-9)
    # the linearization gain against central differences of the rule base at the origin
    h = 1e-6
    grad = [
        (
            fuzzy_torque(h * np.eye(4)[j], n, PAPER_RANGES)
            - fuzzy_torque(-h * np.eye(4)[j], n, PAPER_RANGES)
        )
        / (2 * h)
        for j in range(4)
    ]
    assert np.allclose(-law.linear_gains, grad, rtol=1e-4)  # O(h) error: S has a kink in S"
    # the orthant pieces equal the rule base inside the box (odd symmetry for e1 < 0)
    inside = e[np.all(np.abs(e) <= PAPER_RANGES, axis=1)][:200]
    flip = np.where(inside[:, :1] < 0, -1.0, 1.0)
    ef = inside * flip
    u = fuzzy_torque(inside, n, PAPER_RANGES)
    for cons, fn in law.pieces():
        signs = np.array([s for s, _ in cons])
        mask = np.all(np.sign(ef) * signs >= 0, axis=1)
        got = np.array([fn(list(x)) for x in ef[mask]]) * flip[mask, 0]
        assert np.allclose(got, u[mask], atol=1e-9)
    # bound: never below the largest |u| found in the box
    assert law.torque_bound(PAPER_RANGES) >= np.max(np.abs(u)) - 1e-9
    # vertex-matched outputs have no triple terms and the gain 2k of the separable law
    vm = RuleBaseLaw(output_parameters(EXPERIMENTAL_GAINS, PAPER_RANGES), PAPER_RANGES)
    assert vm.triple_weight == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(vm.linear_gains, FuzzyLaw(EXPERIMENTAL_GAINS).linear_gains)


def test_certify_lqr_gives_a_positive_level():
    r = se.certify("lqr", degree=4, rel_tol=0.2)
    assert r["rho"] > 0 and r["reason"] is None and r["status"] == "kSolutionFound"
    S = np.asarray(r["certificate"]["S"])
    assert r["theta_range"] == pytest.approx(math.sqrt(r["rho"] * np.linalg.inv(S)[2, 2]))


@pytest.mark.parametrize(
    "config, status, reason",
    [
        (Fuzzy(gains=(-design_lqr(None).K).tolist()), "refused", "not stable"),
        ("ftpc", "unavailable", "Mamdani"),
        (_perturbed(), "refused", "degree must be >= 8"),
    ],
    ids=["unstable", "ftpc", "low-degree"],
)
def test_certify_says_why_there_is_no_certificate(config, status, reason):
    r = se.certify(
        config, degree=4 if isinstance(config, Fuzzy) and config.output_parameters else None
    )
    assert r["rho"] is None and r["certificate"] is None
    assert r["status"] == status and reason in r["reason"] and "\n" not in r["reason"]


def test_certify_takes_skew_symmetric_rule_outputs_and_refuses_others():
    n = np.array(_perturbed().output_parameters)
    skew = np.concatenate([n, -n[::-1]])  # tau_{17-i} = -tau_i (Table I)
    r = se.certify(Fuzzy(rule_outputs=skew.tolist(), ranges=WIDE), degree=4)
    assert "degree must be >= 8" in r["reason"]  # reached the general rule base as n1..n8
    broken = skew.copy()
    broken[10] += 1.0
    r = se.certify(Fuzzy(rule_outputs=broken.tolist(), ranges=WIDE), degree=4)
    assert r["status"] == "refused" and "skew symmetry" in r["reason"]
    assert f"{np.mean(broken):.4g}" in r["reason"]


# ---------------------------------------------------------------------------------------- bench
def test_search_throughput_fields():
    r = search_throughput(samples=64, montecarlo_samples=2, workers=1)
    assert r["samples"] == 64 and r["montecarlo_samples"] == 2
    assert r["ratio"] == pytest.approx(r["loops_per_s"] / r["montecarlo_per_s"])
    assert r["loops_met"] == (r["loops_per_s"] >= r["target_loops_per_s"])
    assert r["ratio_met"] == (r["ratio"] >= r["target_ratio"])
    assert r["outcomes_agree"] in (0.0, 0.5, 1.0)
    assert sum(r["batch_outcomes"].values()) == 64
    assert r["torque_limit"] == synthesis.search_scenario(Fuzzy()).torque_limit
    # the search's own loop on the first tenth of the same states
    assert r["envelope_samples"] == 64 // bench.ENVELOPE_SHARE
    assert r["envelope_loops_per_s"] > 0 and 0.0 <= r["envelope_fell_fraction"] <= 1.0


def test_bench_search_command_prints_the_fields(capsys):
    args = ["bench", "--search", "--samples", "32", "--montecarlo-samples", "1", "--workers", "1"]
    assert main(args + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)["search"]
    assert out["samples"] == 32 and {"loops_per_s", "ratio", "outcomes_agree"} <= set(out)
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "ten-second loops/s" in printed and "the search's own loop" in printed
