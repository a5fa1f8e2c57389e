"""A push given by its effect (twmr_drake.sim.push): the displacement metric, the bisection, the
resolution under a profile, the YAML round trip and the refused inputs."""

import dataclasses
import math

import numpy as np
import pytest

from twmr_drake.errors import ScenarioError
from twmr_drake.scenarios import (
    Push,
    PushResolution,
    builtin_scenario,
    dump_scenario,
    load_scenario_text,
    validate_scenario,
)
from twmr_drake.sim import push as P
from twmr_drake.sim.diagram import make_closed_loop, push_trajectory
from twmr_drake.sim.metrics import push_displacement
from twmr_drake.sim.runner import simulate


# ------------------------------------------------------------------------------ the metric
def test_push_displacement_is_the_peak_travel_from_the_push_start_within_the_window():
    t = np.arange(0.0, 10.0, 0.01)
    x = 0.02 + np.where(t >= 4.0, 0.3 * np.sin(np.pi * (t - 4.0) / 2.0), 0.0)  # peak at 5 s
    x[t < 4.0] += 0.5 * (t[t < 4.0] - 4.0)  # large motion before the start does not count
    assert push_displacement(t, x, start=4.0, window=3.0) == pytest.approx(0.3)
    # a window shorter than the rise sees less; the peak of |x - x(start)| counts either sign
    assert push_displacement(t, x, start=4.0, window=0.5) == pytest.approx(
        0.3 * np.sin(np.pi / 4), abs=1e-9
    )
    assert push_displacement(t, -x, start=4.0, window=3.0) == pytest.approx(0.3)
    # x(start) is interpolated between samples; the window is clipped to the record (which then
    # holds the trough at 7 s, farther from x(start) than the peak)
    x0 = 0.3 * np.sin(np.pi * 0.005 / 2.0)
    assert push_displacement(t, x, start=4.005, window=1.0) == pytest.approx(0.3 - x0, abs=1e-6)
    assert push_displacement(t, x, start=4.005, window=100.0) == pytest.approx(0.3 + x0, abs=1e-6)
    with pytest.raises(ValueError, match="window"):
        push_displacement(t, x, start=4.0, window=-1.0)
    with pytest.raises(ValueError, match="start"):
        push_displacement(t, x, start=20.0, window=1.0)


# ------------------------------------------------------------------------------ the bisection
def test_bisection_on_a_monotone_function_meets_the_tolerance_in_few_trials():
    calls = []

    def d(force):  # a saturating, monotone response [m]
        calls.append(force)
        return 0.003 + 0.5 * math.tanh(force / 12.0)

    sol = P.bisect_force(d, 0.15, tolerance=P.push_tolerance(0.15))
    tried = list(calls)
    assert P.push_tolerance(0.15) == 0.002 and P.push_tolerance(1.0) == pytest.approx(0.01)
    assert abs(sol.achieved - 0.15) <= 0.002 and abs(d(sol.force) - 0.15) <= 0.002
    exact = 12.0 * math.atanh((0.15 - 0.003) / 0.5)
    assert sol.force == pytest.approx(exact, abs=0.002 / (0.5 / 12.0))
    assert sol.trials == len(sol.history) == len(tried) <= 12
    # probes from 4 N down: 4 N beyond the band, 2 N below it, so 1 N and 0 N are not simulated
    assert tried[:2] == [4 * P.INITIAL_FORCE, 2 * P.INITIAL_FORCE]
    assert 0.0 not in tried and P.INITIAL_FORCE not in tried
    # the answer of the search that simulates every force it asks for
    plain = P.bisect_force(d, 0.15, tolerance=0.002, probe=False)
    assert (plain.force, plain.achieved) == (sol.force, sol.achieved)
    assert [f for f, _ in plain.history][:3] == [0.0, P.INITIAL_FORCE, 2.0]
    assert plain.trials > sol.trials


RESPONSES = {  # monotone displacements [m] of a force [N]
    "saturating": lambda f: 0.003 + 0.5 * math.tanh(f / 12.0),
    "light": lambda f: 0.001 + 0.3 * f,  # the target below 1 N
    "heavy": lambda f: 0.0005 * f,  # the target beyond 64 N
    "flat top": lambda f: min(0.15 + 0.0001 * f, 0.02 + 0.06 * f),
    "a fall beyond 5 N": lambda f: math.inf if f > 5.0 else 0.03 * f,
}


@pytest.mark.parametrize("response", RESPONSES.values(), ids=RESPONSES.keys())
def test_probes_give_the_plain_searchs_answer(response):
    def cut(force, bound):  # a trial cut short beyond the bound
        d = response(force)
        return d if d <= bound else bound + 0.5 * min(d - bound, 1.0)

    def solve(**kwargs):
        try:
            sol = P.bisect_force(cut, 0.15, tolerance=0.002, stop_above=True, **kwargs)
        except ScenarioError as err:
            return str(err)
        return sol.force, sol.achieved

    assert solve() == solve(probe=False)


def test_bisection_tries_0_n_when_no_probe_lies_below_the_band():
    # 4, 2 and 1 N beyond or within the band: 0 N is tried, and is the answer when it meets it
    calls = []

    def d(force):
        calls.append(force)
        return 0.149 + 0.001 * force

    sol = P.bisect_force(d, 0.15, tolerance=0.002)
    assert calls == [4.0, 2.0, P.INITIAL_FORCE, 0.0] and sol.force == 0.0 and sol.trials == 4
    assert P.bisect_force(d, 0.15, tolerance=0.002, probe=False).force == 0.0


def test_bisection_refuses_what_no_force_gives_naming_the_field():
    tol = 0.002
    with pytest.raises(ScenarioError, match=r"push.displacement = 0.15 m is unreachable: .*100 N"):
        P.bisect_force(lambda f: 0.001 * f, 0.15, tolerance=tol)  # 100 N gives 0.1 m
    with pytest.raises(ScenarioError, match=r"push.displacement .*without a push .* 0.2000 m"):
        P.bisect_force(lambda f: 0.2 + f, 0.15, tolerance=tol)
    # the loop recovers up to 5 N (0.1 m) and falls beyond: 0.15 m lies in the jump
    with pytest.raises(ScenarioError, match=r"jumps from 0.1000 m at 5 N to a fall at 5.00.* N"):
        P.bisect_force(lambda f: 0.02 * f if f <= 5.0 else math.inf, 0.15, tolerance=tol)
    # a response that does not grow with the force runs out of trials
    with pytest.raises(ScenarioError, match=r"push.displacement .* within 6 trials"):
        P.bisect_force(lambda f: 0.1 + 0.1 * math.sin(50 * f), 0.15, tolerance=1e-9, max_trials=6)
    for bad in (-0.1, 0.0, math.nan, math.inf):
        with pytest.raises(ScenarioError, match="push.displacement must be a positive"):
            P.bisect_force(lambda f: f, bad, tolerance=tol)


def test_bisection_with_trials_cut_short_makes_the_same_decisions():
    def whole(force):  # a saturating, monotone response [m]
        return 0.003 + 0.5 * math.tanh(force / 12.0)

    bounds = []

    def cut(force, bound):  # beyond the bound, only a lower bound of it (a trial cut short)
        bounds.append(bound)
        d = whole(force)
        return d if d <= bound else bound + 0.25 * (d - bound)

    plain = P.bisect_force(whole, 0.15, tolerance=0.002)
    short = P.bisect_force(cut, 0.15, tolerance=0.002, stop_above=True)
    assert set(bounds) == {0.152}  # target + tolerance
    assert (short.force, short.achieved, short.trials) == (
        plain.force,
        plain.achieved,
        plain.trials,
    )
    assert [f for f, _ in short.history] == [f for f, _ in plain.history]
    assert any(d > 0.152 and d != whole(f) for f, d in short.history)  # some were cut short

    # the message that quotes a displacement beyond the bound asks for the whole window
    def jump(force, bound):
        d = 0.02 * force if force <= 5.0 else 0.9
        return d if d <= bound or bound == math.inf else bound + 1e-6

    with pytest.raises(ScenarioError, match=r"jumps from 0.1000 m at 5 N to 0.9000 m at 5.00"):
        P.bisect_force(jump, 0.15, tolerance=0.002, stop_above=True)

    # and so does the one that quotes the displacement without a push (here a fall)
    def falls(force, bound):
        return math.inf if bound == math.inf else bound + 1e-6

    with pytest.raises(ScenarioError, match=r"without a push the wheel already moves a fall"):
        P.bisect_force(falls, 0.15, tolerance=0.002, stop_above=True)


def test_trials_cut_short_resolve_the_same_push_as_whole_windows(monkeypatch):
    s = dataclasses.replace(builtin_scenario("fig8"), duration=19.0)
    records = []
    make_simulator = P.make_simulator

    def recording(*args, **kwargs):
        sim, fell = make_simulator(*args, **kwargs)
        records.append(fell)
        return sim, fell

    monkeypatch.setattr(P, "make_simulator", recording)
    short = make_closed_loop(s).scenario.push
    assert any("stopped" in fell for fell in records)  # some trials were cut short
    real = P.bisect_force

    def whole_windows(displacement_of, target, **kwargs):
        kwargs.pop("stop_above")
        return real(lambda force: displacement_of(force, math.inf), target, **kwargs)

    monkeypatch.setattr(P, "bisect_force", whole_windows)
    whole = make_closed_loop(s).scenario.push
    assert short == whole and short.resolved.trials >= 4


# ------------------------------------------------------------------------------ in the loop
@pytest.fixture(scope="module")
def fig8_nominal():
    loop = make_closed_loop(builtin_scenario("fig8"))
    return loop, simulate(loop.scenario, closed_loop=loop)


def test_fig8_push_is_resolved_to_a_force_giving_its_displacement(fig8_nominal):
    loop, result = fig8_nominal
    p = loop.scenario.push
    assert p.displacement is None and p.force is not None and 2.0 < p.force < 6.0
    r = p.resolved
    assert r.displacement == 0.15 and r.tolerance == 0.002 and r.profile == "nominal"
    assert r.seed == 0 and 3 <= r.trials <= 15 and abs(r.achieved - 0.15) <= r.tolerance
    # the full run (its own integrator from t = 0) gives the solver's displacement
    d = result.metrics["push_displacement"]
    assert abs(d - 0.15) <= r.tolerance and d == pytest.approx(r.achieved, abs=1e-5)
    assert np.max(result.push) == p.force and result.scenario == loop.scenario
    # and a loop built afresh from the resolved scenario is the same plain force push
    again = simulate(loop.scenario)
    np.testing.assert_allclose(again.state, result.state, atol=1e-9)


def test_resolution_is_under_the_profile_and_seed_being_run():
    s = dataclasses.replace(builtin_scenario("fig8"), duration=19.0)
    hw = make_closed_loop(s, hardware="hardware", seed=3).scenario.push
    assert hw.resolved.profile == "hardware" and hw.resolved.seed == 3
    assert abs(hw.resolved.achieved - 0.15) <= 0.002
    nominal = make_closed_loop(s).scenario.push
    assert hw.force != nominal.force


def test_effective_yaml_records_the_request_and_the_force_and_round_trips(fig8_nominal):
    loop, _ = fig8_nominal
    text = dump_scenario(loop.scenario)
    assert "force: " in text and "resolved:" in text and "displacement: 0.15" in text
    back = load_scenario_text(text)
    assert back == loop.scenario
    # it runs the recorded force as it is: no second resolution
    assert make_closed_loop(back).scenario.push == back.push


def test_yaml_round_trip_with_a_displacement():
    s = builtin_scenario("fig8")
    assert s.push == Push(start=15.0, displacement=0.15, duration=0.1)
    text = dump_scenario(s)
    assert "displacement: 0.15" in text and "force" not in text
    assert load_scenario_text(text) == s
    assert builtin_scenario("fig10").push == Push(start=20.0, displacement=0.15, duration=0.1)


def test_a_fall_before_the_push_leaves_nothing_to_solve():
    s = dataclasses.replace(
        builtin_scenario("fig8"),
        initial_state=[0.0, 0.0, 0.3, 0.0],
        duration=8.0,
        push=Push(start=6.0, displacement=0.1),
    )
    p = make_closed_loop(s).scenario.push
    assert p.force == 0.0 and "before the push" in p.resolved.note


def test_unreachable_target_in_the_loop_names_the_field():
    s = dataclasses.replace(
        builtin_scenario("fig8"), duration=17.0, push=Push(start=15.0, displacement=5.0)
    )
    with pytest.raises(ScenarioError, match=r"push.displacement = 5.0 m is unreachable"):
        make_closed_loop(s)


BAD_PUSHES = {
    "negative displacement": (
        "push: {start: 1.0, displacement: -0.1}",
        r"push.displacement must be a positive number of metres, got -0.1",
    ),
    "zero displacement": ("push: {start: 1.0, displacement: 0}", r"push.displacement must be"),
    "both force and displacement": (
        "push: {start: 1.0, force: 3.0, displacement: 0.1}",
        r"push.force \(3.0 N\) and push.displacement \(0.1 m\) are both given",
    ),
    "neither": ("push: {start: 1.0}", r"push needs push.force \[N\] or push.displacement \[m\]"),
    "window shorter than the pulse": (
        "push: {start: 1.0, force: 3.0, window: 0.05}",
        r"push.window must be at least push.duration",
    ),
    "a resolution record with a displacement": (
        "push: {start: 1.0, displacement: 0.1, resolved: {displacement: 0.1}}",
        r"push.resolved records a solved force",
    ),
}


@pytest.mark.parametrize("text, message", BAD_PUSHES.values(), ids=BAD_PUSHES.keys())
def test_bad_pushes_name_the_field(text, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario_text(text)


def test_bad_push_objects_are_refused_before_building():
    s = dataclasses.replace(builtin_scenario("fig7"), push=Push(start=1.0, force=2.0))
    both = dataclasses.replace(s, push=Push(start=1.0, force=2.0, displacement=0.1))
    with pytest.raises(ScenarioError, match="both given"):
        make_closed_loop(both)
    with pytest.raises(ScenarioError, match="both given"):
        validate_scenario(both)
    record = dataclasses.replace(s.push, resolved=PushResolution(displacement=0.1))
    assert validate_scenario(dataclasses.replace(s, push=record)).push.resolved.displacement == 0.1


def test_force_push_is_untouched_and_the_trajectory_is_the_diagrams():
    s = dataclasses.replace(builtin_scenario("fig7"), push=Push(start=1.0, force=2.0))
    calls = []
    out = P.resolve_push(s, lambda sc: calls.append(sc), push_trajectory, profile=None, seed=0)
    assert out is s and calls == []
    assert P.profile_label(None) == "nominal" and P.profile_label("hardware") == "hardware"
    assert P.profile_label(object()) == "custom"


@pytest.mark.parametrize(
    "profile, start", [("nominal", 15.0), ("hardware", 15.0), ("nominal", 2.0), ("nominal", 2.004)]
)
def test_the_full_run_continues_the_solvers_run_bit_for_bit(profile, start):
    s = builtin_scenario("fig8")
    s = dataclasses.replace(
        s, duration=start + 2.0, push=dataclasses.replace(s.push, start=start, window=1.5)
    )
    loop = make_closed_loop(s, hardware=profile, seed=2)
    paused, period = loop.paused, s.controller_period
    # paused one sample before the last sample instant at or before the push start, at the very
    # instant Drake's periodic events compute (k·T; (k + 1/2)·T − T/2 is not always that double)
    k = math.floor(start / period + 1e-9)
    assert paused is not None and paused.time == (k - 1) * period
    assert not paused.fell and loop.scenario.push.force > 0
    resumed = simulate(loop.scenario, closed_loop=loop)
    assert loop.paused is None  # continued once
    # a loop built afresh from the resolved scenario (a plain force push) runs from t = 0
    fresh_loop = make_closed_loop(loop.scenario, hardware=profile, seed=2)
    assert fresh_loop.paused is None
    fresh = simulate(loop.scenario, closed_loop=fresh_loop)
    for key, value in resumed.arrays().items():
        np.testing.assert_array_equal(value, fresh.arrays()[key], err_msg=key)
    for key, value in resumed.extras.get("hardware", {}).items():
        np.testing.assert_array_equal(value, fresh.extras["hardware"][key], err_msg=key)
    assert resumed.metrics == fresh.metrics and resumed.wall_time > 0


def test_a_run_at_another_accuracy_does_not_continue_the_solvers_run():
    s = dataclasses.replace(builtin_scenario("fig8"), duration=17.0)
    loop = make_closed_loop(s)
    tight = simulate(loop.scenario, closed_loop=loop, accuracy=1e-8)
    assert loop.paused is None
    fresh = simulate(loop.scenario, accuracy=1e-8)
    np.testing.assert_array_equal(tight.state, fresh.state)
