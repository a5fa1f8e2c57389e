"""The FLC synthesis (analysis/synthesis.py, ``twmr-drake synthesize``) and what it needs: the
motor envelope in the batch evaluator, the 16-rule-output option, the named synthesized controller.
"""

import dataclasses
import json
from importlib import resources

import numpy as np
import pytest

from twmr_drake.analysis import synthesis, synthesis_eval
from twmr_drake.analysis.batch import OUTCOMES, BatchLoop, classify_result, regulation_scenario
from twmr_drake.cli import synthesize as synthesize_cli
from twmr_drake.cli.app import main
from twmr_drake.control.configs import Fuzzy
from twmr_drake.control.registry import (
    NAMED_CONTROLLER_NAMES,
    SYNTHESIZED_CONTROLLER_NAMES,
    controller_config,
    fuzzy_rule_base,
)
from twmr_drake.control.rulebase import (
    FuzzyRuleBase,
    firing_strengths,
    fuzzy_torque,
    rule_outputs,
)
from twmr_drake.errors import ScenarioError
from twmr_drake.model.paper import PAPER_RANGES
from twmr_drake.scenarios import load_scenario, validate_scenario
from twmr_drake.sim.runner import simulate


# ------------------------------------------------------------------------------ the envelope
def test_plant_torque_is_the_voltage_and_current_limited_command():
    """τ = u clipped into g·clip((±V − k_e N ψ̇)/R, −I_max, I_max), written out independently."""
    motor = synthesis.search_motor("envelope")
    loop = BatchLoop(regulation_scenario("lqr", duration=1.0), motor=motor)
    r = loop.params.wheel_radius
    rate = np.linspace(-6.0, 6.0, 25)  # ψ̇ [rad/s]
    v, w = r * rate, np.zeros_like(rate)
    g = motor.efficiency * motor.gear_ratio * motor.torque_constant  # N·m/A at the wheel
    emf = motor.torque_constant * motor.gear_ratio * rate  # k_e·ω_m [V]
    i_hi = np.clip(
        (motor.voltage - emf) / motor.resistance, -motor.current_limit, motor.current_limit
    )
    i_lo = np.clip(
        (-motor.voltage - emf) / motor.resistance, -motor.current_limit, motor.current_limit
    )
    for u in (-30.0, -5.0, 0.0, 12.0, 30.0):
        expected = np.clip(u, g * i_lo, g * i_hi)
        np.testing.assert_allclose(
            loop.plant_torque(np.full_like(rate, u), v, w), expected, atol=1e-9
        )
    # no torque left in the direction of motion at the no-load wheel rate (4.375 rad/s)
    assert loop.plant_torque(
        np.array([30.0]), np.array([r * motor.no_load_wheel_rate]), np.zeros(1)
    )[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("profile", ["envelope", "rotor"])
def test_batch_envelope_agrees_with_the_drake_drive_train(profile):
    """The batch loop with the motor against the Drake diagram under the same condition as a
    hardware profile (actuation on: the drive train's continuous law), LQR from states that drive
    the wheel into the voltage-limited part: the same outcomes, states within 0.05 (the measured
    largest difference at STIFF_STEP_RATE = 2 is 0.037, batch.py)."""
    motor = synthesis.search_motor(profile)
    s = regulation_scenario("lqr", torque_limit=motor.torque_limit, duration=3.0)
    X = np.array([[0.3, 0.0, 0.3, 0.0], [0.0, 0.3, 0.1, 1.0], [0.5, 0.0, 0.6, 0.0]])
    loop = BatchLoop(s, motor=motor)
    b = loop.simulate(X, record=True)
    reached = 0.0
    for j, x0 in enumerate(X):
        r = simulate(
            dataclasses.replace(s, initial_state=x0.tolist()),
            hardware=synthesis.search_hardware(profile),
            compute_metrics=False,
        )
        assert classify_result(r)[0] == OUTCOMES[b.outcome[j]]
        m = min(len(r.t), int(np.sum(np.isfinite(b.states[:, j, 0]))))
        assert np.max(np.abs(r.state[:m] - b.states[:m, j])) < 0.05
        reached = max(reached, float(b.max_abs_rate[j]))
    assert reached > loop.corner_rate  # the envelope's rate-dependent part was exercised


def test_motor_with_a_current_loop_is_refused():
    motor = dataclasses.replace(synthesis.search_motor(), current_time_constant=5e-4)
    with pytest.raises(ValueError, match="current_time_constant must be 0"):
        BatchLoop(regulation_scenario("lqr", duration=1.0), motor=motor)


# ------------------------------------------------------------------------- the rule outputs
def test_sixteen_rule_outputs():
    """Skew-symmetric rule outputs reproduce the 8-parameter rule base; an asymmetric set is its
    own weighted average (6), computed here from the firing strengths."""
    n = np.array([23.8, 23.45, 13.8, 13.45, 23.2, 22.85, 13.2, 12.85])
    e = np.array([[0.1, -0.05, 0.02, 0.1], [-0.3, 0.2, -0.1, 0.0]])
    sym = fuzzy_rule_base(Fuzzy(rule_outputs=rule_outputs(n).tolist()))
    np.testing.assert_allclose(sym.output_parameters, n)
    np.testing.assert_allclose(sym.torque(e), fuzzy_torque(e, n, PAPER_RANGES), rtol=1e-12)
    tau = np.arange(1.0, 17.0)
    rb = FuzzyRuleBase.from_rule_outputs(tau, PAPER_RANGES)
    assert rb.output_parameters is None
    w = firing_strengths(e, PAPER_RANGES)
    np.testing.assert_allclose(rb.torque(e), (w @ tau) / w.sum(axis=1), rtol=1e-12)
    assert rb.torque_float(*e[0]) == pytest.approx(float(rb.torque(e[0:1])[0]), rel=1e-12)


def test_rule_outputs_validated():
    s = regulation_scenario("flc", duration=1.0)
    s.controller = Fuzzy(rule_outputs=[1.0] * 15)
    with pytest.raises(ScenarioError, match="rule_outputs must be 16 finite numbers"):
        validate_scenario(s)


# -------------------------------------------------------------------------------- the search
@pytest.fixture
def short(monkeypatch):
    """Short runs (the search's own are 8 s, the push objective's 6 s)."""
    monkeypatch.setattr(synthesis, "DURATION", 1.5)
    monkeypatch.setattr(synthesis, "PUSH_RUN", 3.0)


def _run(out, *extra):
    # the torque_limit profile: no voltage-limited periods to integrate with short steps (fast)
    argv = ["synthesize", "--states", "4", "--out", str(out), "--workers", "1"]
    argv += ["--profile", "torque_limit"]
    return main(argv + ["--no-validate", "--no-progress", *extra])


def _rows(out):
    return json.loads((out / "trials.json").read_text())


def test_synthesize_end_to_end_and_yaml_round_trip(tmp_path, short, capsys):
    assert _run(tmp_path, "--budget", "3", "--json") == 0
    summary = json.loads(capsys.readouterr().out)
    for name in ("study.journal", "trials.csv", "trials.json", "winner.yaml", "controller.yaml"):
        assert (tmp_path / name).is_file()
    rows = _rows(tmp_path)
    assert [r["number"] for r in rows] == [0, 1, 2]
    # the first three trials are the starting points: the vertex rule of k and of the LQR gains on
    # the paper's ranges, and of half the LQR gains on the wide ranges
    start = synthesis.starting_points()
    names = ("flc", "flc_lqr", "flc_lqr_matched")
    for row, name in zip(rows, names, strict=True):
        assert row["start"] == name
        assert [row[f"n{i}"] for i in range(1, 9)] == pytest.approx(
            [start[name][f"n{i}"] for i in range(1, 9)]
        )
        assert summary["baselines"][name] == row["score"]
        assert summary["baseline_fractions"][name] == row["fraction"]
    best = max(rows, key=lambda r: (r["score"], -r["number"]))
    assert summary["winner_score"] == best["score"] and summary["winner_trial"] == best["number"]
    assert summary["winner_fraction"] == best["fraction"]
    # winner.yaml is a scenario whose controller is the winner, explicit outputs and ranges
    s = load_scenario(tmp_path / "winner.yaml")
    assert isinstance(s.controller, Fuzzy)
    assert s.controller.output_parameters == pytest.approx([best[f"n{i}"] for i in range(1, 9)])
    assert s.controller.ranges == pytest.approx([best[f"m{j}"] for j in range(1, 5)])
    assert s.torque_limit == pytest.approx(synthesis.search_motor().torque_limit)
    # and its score is reproduced by evaluating that loaded config
    score = synthesis.evaluate(s.controller, profile="torque_limit", n_states=4)["score"]
    assert score == summary["winner_score"]


def test_resume_and_determinism(tmp_path, short):
    """The same seed gives the same trials, and a search resumed from its journal continues as the
    uninterrupted one (CMA-ES restores its state from the stored trials)."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert _run(a, "--budget", "4") == 0
    assert _run(b, "--budget", "3") == 0
    assert len(_rows(b)) == 3
    assert _run(b, "--budget", "4") == 0  # resumed: one more trial, the sampler's first
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(_rows(b)) == strip(_rows(a))
    starts = [p["n1"] for p in synthesis.starting_points().values()]
    assert all(r["n1"] not in starts for r in _rows(a)[3:])  # the sampler's, not start points
    # a directory holding other settings is refused
    assert _run(b, "--budget", "5", "--seed", "1") == 2


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--budget", "0"], "--budget must be in 1..100000"),
        (["--states", "0"], "--states must be in 1..100000"),
        (["--budget", "200000"], "--budget must be in 1..100000"),
        (["--push-trials", "1"], "--push-trials must be in 2..40"),
        (["--noise-seeds", "0"], "--noise-seeds must be in 1..100"),
        (["--baselines", "smc,lqr"], "--baselines: unknown controller smc; known: flc,"),
        (["--controller", "flc_synth_roa"], "--controller validates a shipped controller"),
    ],
)
def test_bad_arguments(tmp_path, capsys, extra, message):
    assert _run(tmp_path / "o", *extra) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()  # checked before the output directory is made


def test_synthesize_validates_and_certifies_the_winner(tmp_path, short, monkeypatch, capsys):
    """The command's default path: search, then the held-out validation beside a baseline in the
    Drake diagram (nominal, hardware over 2 noise seeds, the search's loop) and the certificates;
    summary.json's rows agree with a recount of its per-state outcomes and with Drake runs."""
    monkeypatch.setattr(synthesis_eval, "REGULATION_DURATION", 3.0)  # [s] short held-out runs
    monkeypatch.setattr(synthesis_eval, "PUSH_RUN", 3.0)
    monkeypatch.setattr(synthesize_cli, "SLICE_POINTS", 3)
    argv = ["synthesize", "--budget", "2", "--states", "4", "--profile", "torque_limit"]
    argv += ["--validation-states", "3", "--noise-seeds", "2", "--push-trials", "2"]
    argv += ["--baselines", "lqr", "--certificate-tol", "0.2", "--workers", "1", "--json"]
    assert main(argv + ["--no-progress", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary == json.loads((tmp_path / "summary.json").read_text())
    v = summary["validation"]
    for name in v["files"] + ["validation.json", "validation.md", "push_recovery.png"]:
        assert (tmp_path / name).is_file()
    assert v["files"] == [
        "validation.json",
        "validation.md",
        "push_recovery.png",
        "tracking.png",
        "roa_slices_nominal.png",
        "roa_slices_torque_limit.png",
    ]
    assert v["controllers"] == ["flc_synth_roa", "lqr"] and v["synthesized"] == ["flc_synth_roa"]
    assert v["profiles"] == ["nominal", "hardware", "torque_limit"]
    assert v["seeds"] == {"nominal": [0], "hardware": [0, 1], "torque_limit": [0]}
    # held-out states: in the search's box, not among the search's states
    states = np.asarray(synthesis_eval.held_out_states(3, seed=0))
    hw = np.asarray(synthesis.ROA_BOX_HALF_WIDTHS)
    assert np.all(np.abs(states) <= hw) and v["box"]["high"] == pytest.approx(hw)
    search = synthesis.roa_states(4, 0)
    assert not np.any(np.all(np.isclose(states[:, None], search[None]), axis=-1))
    # every row from a recount of the per-state outcomes
    settled, fell = OUTCOMES.index("settled"), OUTCOMES.index("fell")
    assert len(v["rows"]) == 6
    for r in v["rows"]:
        codes = np.array(v["outcomes"][r["controller"]][r["profile"]])  # (seeds, states)
        assert codes.shape == (len(v["seeds"][r["profile"]]), 3) == (r["n_seeds"], r["n_states"])
        assert r["settled_fraction"] == pytest.approx(np.mean(codes == settled))
        assert r["fell_fraction"] == pytest.approx(np.mean(codes == fell))
        assert r["seed_fractions"] == pytest.approx(np.mean(codes == settled, axis=1))
        assert (
            len(r["push_tolerance_seeds"]) == r["n_seeds"]
            and len(r["tracking_times"]) == (r["n_seeds"])
        )
    # one outcome against an independent Drake run of the winner in the search's own loop
    winner = load_scenario(tmp_path / "winner.yaml").controller
    s = dataclasses.replace(
        regulation_scenario("lqr", duration=3.0),
        controller=winner,
        initial_state=states[0].tolist(),
    )
    r = simulate(validate_scenario(s), hardware=synthesis.search_hardware("torque_limit"))
    code = v["outcomes"]["flc_synth_roa"]["torque_limit"][0][0]
    assert OUTCOMES.index(classify_result(r)[0]) == code
    # certificates: the winner and the LQR, without and with the search profile's torque limit
    rows = summary["certificate"]["rows"]
    limit = synthesis.search_motor("torque_limit").torque_limit
    assert [(c["controller"], c["torque_limit"]) for c in rows] == [
        ("flc_synth_roa", None),
        ("flc_synth_roa", limit),
        ("lqr", None),
        ("lqr", limit),
    ]
    full = json.loads((tmp_path / "validation.json").read_text())["certificates"]
    for c, f in zip(rows, full, strict=True):
        assert (c["rho"] is None) == (c["reason"] is not None)
        if c["rho"] is not None:  # theta range from the level and S (V = x^T S x <= rho)
            S_inv = np.linalg.inv(np.asarray(f["certificate"]["S"]))
            assert c["theta_range"] == pytest.approx(np.sqrt(c["rho"] * S_inv[2, 2]))
    assert rows[2]["rho"] > rows[3]["rho"] > 0  # the limit shrinks the LQR's region
    md = (tmp_path / "validation.md").read_text()
    assert md.count("| flc_synth_roa |") == 3 + 2 and "Certified regions" in md


@pytest.mark.parametrize("profile", ["nominal", "envelope"])
def test_roa_slices_are_the_batch_outcomes_of_their_loop(profile):
    """Each slice cell is the outcome of the batch evaluator on its loop from that state: the
    paper's model with no limit, or the search's loop with its drive envelope."""
    maps = synthesis_eval.roa_slices({}, profile=profile, n=3, baselines=("lqr",))
    m = maps["lqr"]
    assert m.profile == profile
    X = np.zeros((9, 4))
    yy, xx = np.meshgrid(m.ys, m.xs, indexing="ij")
    X[:, m.axes[0]], X[:, m.axes[1]] = xx.ravel(), yy.ravel()
    lqr = controller_config("lqr")
    if profile == "nominal":
        s, motor = regulation_scenario("lqr", duration=synthesis_eval.REGULATION_DURATION), None
        assert m.torque_limit is None
    else:
        s = synthesis.search_scenario(lqr, duration=synthesis_eval.REGULATION_DURATION)
        motor = synthesis.search_motor(profile)
        assert m.torque_limit == pytest.approx(motor.torque_limit)
    expected = BatchLoop(s, motor=motor).simulate(X).outcome
    np.testing.assert_array_equal(m.outcome.ravel(), expected)
    with pytest.raises(Exception, match="profile must be nominal or one of"):
        synthesis_eval.roa_slices({}, profile="hardware", n=3, baselines=("lqr",))


def test_controller_option_validates_the_shipped_winner_without_a_search(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.setattr(synthesis_eval, "REGULATION_DURATION", 3.0)  # [s] short held-out runs
    monkeypatch.setattr(synthesize_cli, "SLICE_POINTS", 3)
    calls = []

    def submit(pool, jobs, **options):  # the degree-8 certificate takes minutes: its inputs only
        calls.append((jobs, options))
        return []

    monkeypatch.setattr(synthesis_eval, "submit_certificates", submit)
    argv = ["synthesize", "--controller", "flc_synth_roa", "--validation-states", "1"]
    argv += ["--noise-seeds", "1", "--push-trials", "2", "--baselines", "lqr,ftpc"]
    assert main(argv + ["--workers", "1", "--json", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert not (tmp_path / "study.journal").exists()  # no search
    assert (
        summary["controller"] == "flc_synth_roa"
        and "--controller flc_synth_roa" in (summary["command"])
    )
    assert summary["validation"]["controllers"] == ["flc_synth_roa", "lqr", "ftpc"]
    assert summary["validation"]["profiles"] == ["nominal", "hardware", "envelope"]
    ((jobs, options),) = calls
    limit = synthesis.search_motor("envelope").torque_limit
    shipped = controller_config("flc_synth_roa")
    # the shipped winner and the certified baselines among those validated (lqr), each without
    # and with the search profile's torque limit
    assert jobs == [
        (shipped, "flc_synth_roa", None),
        (shipped, "flc_synth_roa", limit),
        ("lqr", "lqr", None),
        ("lqr", "lqr", limit),
    ]
    assert options == {"rel_tol": synthesis_eval.DEFAULT_CERTIFICATE_TOL}


def test_unknown_objective_is_an_argument_error(tmp_path):
    with pytest.raises(SystemExit) as exc:
        _run(tmp_path, "--objective", "speed")
    assert exc.value.code == 2


def test_push_objective_brackets_the_recovered_impulse(short):
    """The push score is a recovered impulse, and the next step of its last grid is not."""
    config = Fuzzy(gains=synthesis._lqr_gains())
    best = synthesis.evaluate(config, "push", profile="torque_limit")["score"]
    assert 0.0 < best < synthesis.PUSH_MAX_IMPULSE
    step = synthesis.PUSH_MAX_IMPULSE / synthesis.PUSH_POINTS**synthesis.PUSH_ROUNDS  # N·s
    push = synthesis.push_of(1.0)  # 1 N·s: push_scale is the impulse
    s = synthesis.search_scenario(
        config, profile="torque_limit", push=push, duration=synthesis.PUSH_RUN
    )
    impulses = np.array([best, -best, best + step, -(best + step)])  # N·s
    scale = impulses / (push.force * push.duration)  # = impulses
    r = BatchLoop(s, motor=synthesis.search_motor("torque_limit")).simulate(
        np.zeros((4, 4)), push_scale=scale
    )
    settled = r.outcome == OUTCOMES.index("settled")
    assert settled[:2].all() and not settled[2:].all()


# ------------------------------------------------------------------------- named controllers
@pytest.mark.parametrize("name", SYNTHESIZED_CONTROLLER_NAMES)
def test_named_synthesized_controller_builds(name):
    assert name in NAMED_CONTROLLER_NAMES
    c = controller_config(name)
    assert isinstance(c, Fuzzy) and c.output_parameters is not None
    loop = BatchLoop(regulation_scenario(name, duration=1.0))
    u = loop.command(np.zeros((1, 4)))
    assert u == pytest.approx([0.0], abs=1e-9)  # the skew symmetry: no torque at the origin
    text = resources.files("twmr_drake.control").joinpath("synthesized", f"{name}.yaml").read_text()
    assert "twmr-drake synthesize" in text


def test_roa_score_orders_by_fraction_then_speed_headroom():
    """score = fraction − mean(min(1, peak rate / no-load rate) or 1)/(2n): any extra recovered
    state outweighs any wheel rates; among equal fractions more headroom scores higher."""
    n, w0 = 8, 4.0
    ok = np.array([1, 1, 1, 0, 0, 0, 0, 0], bool)
    at_limit = np.full(n, w0)  # every recovery at the no-load rate: no headroom
    half = np.full(n, 0.5 * w0)
    score_at, fraction = synthesis.roa_score(ok, at_limit, w0)
    assert fraction == 3 / 8
    assert score_at == pytest.approx(3 / 8 - 1.0 / (2 * n))
    assert synthesis.roa_score(ok, half, w0)[0] == pytest.approx(3 / 8 - (1.5 + 5) / 8 / (2 * n))
    one_more = ok.copy()
    one_more[3] = True
    assert synthesis.roa_score(one_more, at_limit, w0)[0] > synthesis.roa_score(ok, 0 * half, w0)[0]
    assert synthesis.roa_score(ok, half, w0)[0] > score_at
    with pytest.raises(Exception, match="at least one state"):
        synthesis.roa_score(np.zeros(0, bool), np.zeros(0), w0)
    with pytest.raises(Exception, match="no_load_rate must be > 0"):
        synthesis.roa_score(ok, half, 0.0)


def test_matched_start_has_the_lqr_gain_at_the_origin_and_wide_ranges():
    """flc_lqr_matched: the rule base's Jacobian at e = 0 is the LQR law's (finite differences),
    its ranges are twice the box in x, ẋ, θ and in θ̇ at least 1.5 times the largest |θ̇| the LQR
    reaches while recovering from the search states (a batch run)."""
    c = synthesis.starting_configs()["flc_lqr_matched"]
    rb, h = fuzzy_rule_base(c), 1e-6
    jac = [(rb.torque(h * np.eye(4)[j]) - rb.torque(-h * np.eye(4)[j])) / (2 * h) for j in range(4)]
    lqr = np.asarray(synthesis._lqr_gains())
    np.testing.assert_allclose(jac, -lqr, rtol=1e-6)  # u = −kᵀe with the LQR's k
    box = np.asarray(synthesis.ROA_BOX_HALF_WIDTHS)
    np.testing.assert_allclose(c.ranges[:3], 2 * box[:3])
    motor = synthesis.search_motor()
    s = synthesis.search_scenario(controller_config("lqr"), profile="envelope")
    b = BatchLoop(s, motor=motor).simulate(synthesis.roa_states(), record=True)
    ok = b.outcome == OUTCOMES.index("settled")
    assert c.ranges[3] >= 1.5 * np.nanmax(np.abs(b.states[:, ok, 3]))
    for (lo, hi), m_paper, m in zip(synthesis.RANGE_BOUNDS, PAPER_RANGES, c.ranges, strict=True):
        assert lo <= m_paper <= hi and lo <= m <= hi


def test_all16_starting_points_are_the_symmetric_ones():
    """The 16-output search starts from the same controllers as the 8-parameter one."""
    e = synthesis.roa_states(5, seed=3)
    for name, p8 in synthesis.starting_points("symmetric").items():
        p16 = synthesis.starting_points("all16")[name]
        c8 = synthesis.config_from_params(p8, "symmetric")
        c16 = synthesis.config_from_params(p16, "all16")
        assert c16.rule_outputs is not None and len(c16.rule_outputs) == 16
        np.testing.assert_allclose(
            fuzzy_rule_base(c16).torque(e), fuzzy_rule_base(c8).torque(e), rtol=1e-12
        )


def test_tracking_score_is_reach_time_plus_the_backward_penalty():
    res = synthesis.evaluate(Fuzzy(gains=synthesis._lqr_gains()), "tracking")
    assert res["status"] == "completed" and res["backward_motion"] >= 0.0
    excess = max(0.0, res["backward_motion"] - synthesis.BACKWARD_TOLERANCE)
    assert res["score"] == pytest.approx(res["reach_time"] + synthesis.BACKWARD_WEIGHT * excess)


@pytest.mark.parametrize(
    "x, expected",
    [
        ([0.0, 1.49, 1.6, 1.51, 1.5], 0.3),  # overshoots beyond the band, then stays in it
        ([1.5, 1.5, 1.5, 1.5, 1.5], 0.0),  # in the band throughout
        ([0.0, 1.5, 1.5, 1.5, 1.45], None),  # leaves the band at the end
        ([], None),
    ],
)
def test_tracking_time_is_the_start_of_the_final_stretch_in_the_band(x, expected):
    t = 0.1 * np.arange(len(x))  # [s]
    got = synthesis.tracking_time(t, x, 1.5)
    assert got == (None if expected is None else pytest.approx(expected))


def test_shipped_winner_reproduces_its_training_fraction():
    """The settled fraction that flc_synth_roa.yaml states (its header, written by the search) is
    what the shipped numbers give on the default search states and loop."""
    text = resources.files("twmr_drake.control").joinpath("synthesized", "flc_synth_roa.yaml")
    header = text.read_text()
    stated = float(header.split("settled fraction ", 1)[1].split(",", 1)[0])
    res = synthesis.evaluate(controller_config("flc_synth_roa"), "roa")
    assert res["fraction"] == pytest.approx(stated, abs=5e-7)
    lqr = synthesis.evaluate(controller_config("lqr"), "roa")
    assert res["fraction"] >= lqr["fraction"]  # the search's own set: at least the LQR's


def test_certificate_table_in_processes_is_the_serial_one():
    """Each certificate is one deterministic solve: the table from a process pool equals the
    serial one, in the jobs' order."""
    args = dict(torque_limit=synthesis.search_motor().torque_limit, include=("lqr",), rel_tol=0.2)
    serial = synthesis_eval.certificate_table({}, **args)
    pooled = synthesis_eval.certificate_table({}, workers=2, **args)
    assert [(r["controller"], r["torque_limit"]) for r in pooled] == [
        ("lqr", None),
        ("lqr", args["torque_limit"]),
    ]
    assert [r["rho"] for r in pooled] == [r["rho"] for r in serial]
