"""The vectorized many-loop evaluator against the Drake diagram, its outcome rule, the ROA maps and
plots."""

import dataclasses
import json

import numpy as np
import pytest

from twmr_drake.analysis.batch import (
    FELL,
    SETTLED,
    TRAJECTORY_TOLERANCE,
    BatchLoop,
    SettleCriteria,
    batch_simulate,
    classify_result,
    classify_series,
    cross_validate,
    regulation_scenario,
    roa_bench,
)
from twmr_drake.cli import app as cli
from twmr_drake.control.registry import CONTROLLER_NAMES
from twmr_drake.model.params import ResistanceModel
from twmr_drake.scenarios import Push
from twmr_drake.sim.diagram import operating_point
from twmr_drake.sim.runner import simulate


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_vectorized_command_equals_the_controllers_own_command(controller, rng):
    for limit in (None, 5.0):
        loop = BatchLoop(regulation_scenario(controller, torque_limit=limit, slope_deg=2.0))
        X = rng.uniform(-1, 1, (37, 4)) * [0.5, 0.5, 0.6, 2.0]
        u = loop.command(X)
        one = [loop.controller.command(x, loop.reference) for x in X]
        np.testing.assert_allclose(u, one, rtol=1e-12, atol=1e-12)
        if limit is not None:
            assert np.max(np.abs(u)) <= limit


def test_classification_of_hand_made_series():
    t = np.arange(0, 1001) * 0.01
    st = np.zeros((1001, 4))
    kw = dict(x_target=0.0, theta_r=0.0, duration=10.0)
    assert classify_series(t, st, fell=False, **kw) == ("settled", 0.0)
    assert classify_series(t, st, fell=True, **kw) == ("fell", None)
    st[:950, 0] = 0.0201  # outside the 2 cm band until t = 9.5 s: inside for only the last 0.5 s
    assert classify_series(t, st, fell=False, **kw) == ("not_settled", 9.5)
    st[:850, 0] = 0.0201
    st[850:, 0] = 0.02  # on the band's edge (inclusive) from 8.5 s: settled at 8.5 s
    assert classify_series(t, st, fell=False, **kw) == ("settled", 8.5)
    st[-1, 2] = 0.0101  # the last sample out in tilt
    assert classify_series(t, st, fell=False, **kw)[0] == "not_settled"
    assert (
        classify_series(t, st, fell=False, criteria=SettleCriteria(angle_tolerance=0.02), **kw)[0]
        == "settled"
    )


def test_batch_outcomes_of_hand_made_states():
    s = regulation_scenario("flc", duration=4.0)
    r = BatchLoop(s).simulate([[0, 0, 0, 0], [0, 0, 1.3, 0], [0, 0, 0.004, 0], [0, 0, -0.3, 0]])
    assert r.names == ["settled", "fell", "settled", "fell"]
    assert r.settling_time[0] == 0.0 and np.isnan(r.fell_at[0])
    assert 0 < r.fell_at[1] < r.fell_at[3] < 3.0 and np.isnan(r.settling_time[1])
    assert abs(r.final_state[1, 2]) > np.radians(80)
    # The lightly damped wheel mode of k = [-10, -0.5, -35, -1.5]: upright, but not within 2 cm in
    # 10 s.
    r = BatchLoop(regulation_scenario("linear_k", duration=4.0)).simulate([0.3, 0, 0, 0])
    assert r.names == ["not_settled"] and np.isnan(r.fell_at[0])
    assert r.counts() == {"settled": 0, "not_settled": 1, "fell": 0}


def test_batch_agrees_with_the_drake_diagram_on_random_samples():
    out = cross_validate(40, seed=3, duration=5.0)
    assert out["agreement"] == 1.0, out["disagreements"]
    assert (
        out["outcomes"]["fell"] >= 3
        and out["outcomes"]["settled"] >= 3
        and out["outcomes"]["not_settled"] >= 3
    )
    assert out["within_tolerance"], out["max_state_error"]
    assert max(out["max_fall_time_error"].values()) <= 0.0101  # one controller period


@pytest.mark.parametrize(
    "change",
    [
        dict(push=Push(start=2.0, force=10.0, duration=0.1)),
        dict(slope_deg=4.3),
        dict(computation_delay=True),
        dict(torque_limit=4.0),
    ],
)
def test_trajectories_match_drake_with_push_slope_delay_and_saturation(change):
    base = regulation_scenario("lqr", duration=5.0)
    s = dataclasses.replace(base, initial_state=[0.1, 0.0, 0.15, 0.2], **change)
    r = simulate(s, compute_metrics=False)
    b = BatchLoop(s).simulate(s.initial_state, record=True)
    assert r.status == "completed" and b.names[0] == classify_result(r)[0]
    assert np.max(np.abs(b.states[:, 0] - r.state)) < TRAJECTORY_TOLERANCE
    assert np.max(np.abs(b.torque[:, 0] - r.torque)) < 10 * TRAJECTORY_TOLERANCE


#: Torque limits [N·m] that every controller reaches in the rules cross-check below (the SMC, with
#: no τ_s and a gentle law, commands less).
RULES_CHECK_LIMITS = dict(lqr=1.0, linear_k=1.0, linear_2k=2.0, flc=1.0, ftpc=1.0, smc=0.4)


def test_every_controller_matches_drake_under_push_slope_delay_and_saturation():
    """All six controllers, each in one regulation scenario on the paper's 4.3° slope (θ_r, τ_s of
    (11)-(12)) with a 5 N push for 0.1 s, the one-sample delay and a torque limit it reaches: the
    batch loop and the Drake diagram agree on the outcome, on the states at every sample while both
    are upright, and on the fall time (the FLC, unstable with the delay, falls at about 1.36 s).

    1.5 s: with the delay, linear_2k is unstable and held in a saturated limit cycle whose
    trajectories diverge from any rounding (Drake at accuracy 1e-6 and at 1e-9 differ by about
    1e-4 at 1.5 s and 0.1 at 3 s); the other loops agree to about 1e-6 for as long as they run.
    """
    theta_r = operating_point(regulation_scenario("lqr", slope_deg=4.3))[0]
    out = cross_validate(
        duration=1.5,
        slope_deg=4.3,
        push=Push(start=0.5, force=5.0, duration=0.1),
        computation_delay=True,
        torque_limit=RULES_CHECK_LIMITS,
        initial_states={c: [0.0, 0.0, theta_r + 0.05, 0.0] for c in CONTROLLER_NAMES},
    )
    assert out["samples"] == len(CONTROLLER_NAMES)
    assert out["agreement"] == 1.0, out["disagreements"]
    assert out["outcomes"]["fell"] >= 1  # a fall time is compared
    for c in CONTROLLER_NAMES:
        assert out["max_upright_state_error"][c] < TRAJECTORY_TOLERANCE, (c, out)
        assert out["max_fall_time_error"][c] <= 0.0101, (c, out)  # one controller period
        assert out["max_abs_torque"][c] == RULES_CHECK_LIMITS[c], c  # the saturation acted


def test_per_sample_parameters_equal_separate_runs():
    s = regulation_scenario("lqr", duration=2.0)
    X = np.array([[0.0, 0.0, 0.2, 0.0], [0.1, 0.0, -0.1, 0.3], [0.0, 0.2, 0.3, 0.0]])
    mp = np.array([1.4, 1.6, 1.9])
    visc = np.array([0.0, 0.05, 0.1])
    coul = np.array([0.02, 0.0, 0.1])
    many = BatchLoop(s).simulate(
        X,
        params={"pendulum_mass": mp},
        record=True,
        drive_resistance={"viscous": visc, "coulomb": coul},
    )
    for k in range(3):
        plant = dataclasses.replace(
            s.plant,
            params=s.plant.params.replace(pendulum_mass=float(mp[k])),
            drive_resistance=ResistanceModel(viscous=float(visc[k]), coulomb=float(coul[k])),
        )
        # The controller keeps the nominal model: build it from the nominal scenario, the plant from
        # the sample.
        one = BatchLoop(s)
        one.params = plant.params
        one.drive_resistance = None if plant.drive_resistance.is_zero else plant.drive_resistance
        single = one.simulate(X[k], record=True)
        np.testing.assert_allclose(many.states[:, k], single.states[:, 0], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="pendulum_mass must be positive"):
        BatchLoop(s).simulate(X, params={"pendulum_mass": [1.0, -1.0, 1.0]})
    with pytest.raises(ValueError, match="not supported"):
        BatchLoop(s).simulate(X, params={"reflected_rotor_inertia": [0.0, 0.0, 0.0]})


def test_chunked_runs_agree_to_rounding(rng):
    # The fuzzy rule base's matrix product may round differently for different array lengths: chunks
    # agree to ~1e-12, not bit for bit (the sweeps fix their block size, so their numbers never
    # depend on workers).
    s = regulation_scenario("flc", duration=3.0)
    X = rng.uniform(-0.05, 0.05, (50, 4))
    a = BatchLoop(s).simulate(X)
    b = batch_simulate(s, X, chunk=7)
    np.testing.assert_array_equal(a.outcome, b.outcome)
    np.testing.assert_allclose(a.final_state, b.final_state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.fell_at, b.fell_at, rtol=0, atol=1e-12)


def test_refuses_what_it_cannot_evaluate():
    from twmr_drake.scenarios import Trajectory

    with pytest.raises(ValueError, match="Regulation"):
        BatchLoop(
            dataclasses.replace(regulation_scenario("lqr", duration=25.0), reference=Trajectory())
        )
    with pytest.raises(ValueError, match="substeps"):
        BatchLoop(regulation_scenario("lqr"), substeps=0)
    with pytest.raises(ValueError, match="shape"):
        BatchLoop(regulation_scenario("lqr")).simulate(np.zeros((3, 3)))


def test_roa_bench_reports_both_rates_and_agreement():
    out = roa_bench(samples=300, montecarlo_samples=4, workers=1, duration=2.0)
    for key in ("fast_traj_per_s", "montecarlo_traj_per_s", "ratio", "samples", "outcomes_agree"):
        assert key in out
    assert out["samples"] == 300 and out["outcomes_agree"] == 1.0
    assert out["ratio"] == pytest.approx(out["fast_traj_per_s"] / out["montecarlo_traj_per_s"])
    assert out["ratio"] > 1.0
    json.dumps(out, allow_nan=False)


# ----------------------------------------------------------------------------------------- ROA maps
def test_ellipse_slice_matches_the_closed_form():
    from twmr_drake.io.roa_plots import ellipse_points, ellipse_slice

    S = np.diag([1.0, 2.0, 4.0, 8.0])
    S[2, 3] = S[3, 2] = 1.0
    center, A, level = ellipse_slice(S, 4.0, np.zeros(4), (2, 3), np.zeros(4))
    np.testing.assert_allclose(center, [0, 0])
    np.testing.assert_allclose(A, [[4.0, 1.0], [1.0, 8.0]])
    assert level == 4.0
    # Through x = 1 (off the equilibrium on a coordinate not coupled to the plane): level 4 - 1.
    assert ellipse_slice(S, 4.0, np.zeros(4), (2, 3), [1.0, 0, 0, 0])[2] == pytest.approx(3.0)
    assert ellipse_slice(S, 4.0, np.zeros(4), (2, 3), [2.5, 0, 0, 0]) is None
    # Coupled: every boundary point is on the ellipsoid's surface.
    R = np.random.default_rng(1).normal(size=(4, 4))
    S = R @ R.T + 4 * np.eye(4)
    base = np.array([0.1, -0.2, 0.0, 0.0])
    c2, A2, l2 = ellipse_slice(S, 5.0, np.zeros(4), (0, 2), base)
    for p in ellipse_points(c2, A2, l2, num=16):
        x = base.copy()
        x[[0, 2]] = p
        assert x @ S @ x == pytest.approx(5.0)


def test_grid_map_and_figures(tmp_path):
    from twmr_drake.analysis.roa.sampled import RoaMap, grid_map, random_map, save_json
    from twmr_drake.io.roa_plots import plot_comparison, plot_map, plot_samples

    m = grid_map("flc", "theta_thetadot", n=9, duration=3.0)
    assert m.outcome.shape == (9, 9) and m.method == "batch"
    assert (
        m.outcome[4, 4] == SETTLED and m.outcome[0, 0] == FELL
    )  # the origin settles, the corner falls
    # Each grid cell is the batch outcome of that initial state.
    r = BatchLoop(regulation_scenario("flc", duration=3.0)).simulate(m.states())
    np.testing.assert_array_equal(r.outcome.reshape(9, 9), m.outcome)
    back = RoaMap.from_dict(json.loads(json.dumps(m.to_dict())))
    np.testing.assert_array_equal(back.outcome, m.outcome)
    ax = plot_map(m, certificate=(np.diag([100.0, 10.0, 400.0, 40.0]), 1.0))
    ax.figure.savefig(tmp_path / "map.png")
    sm = random_map("flc", 50, duration=2.0)
    plot_samples(sm).figure.savefig(tmp_path / "samples.png")
    m2 = grid_map(
        "lqr",
        "theta_thetadot",
        n=9,
        duration=3.0,
        ranges=[(m.xs[0], m.xs[-1]), (m.ys[0], m.ys[-1])],
    )
    plot_comparison([m, m2], tmp_path / "cmp.png")
    save_json({"a": m}, tmp_path / "maps.json")
    for name in ("map.png", "samples.png", "cmp.png", "maps.json"):
        assert (tmp_path / name).stat().st_size > 1000


def test_roa_map_command(tmp_path, capsys):
    cert = {
        "controller": "flc",
        "S": np.diag([100.0, 10.0, 400.0, 40.0]).tolist(),
        "rho": 1.0,
        "equilibrium": [0, 0, 0, 0],
        "assumptions": {"sampling": "continuous"},
    }
    (tmp_path / "roa_flc.json").write_text(json.dumps(cert))
    assert (
        cli.main(
            [
                "roa-map",
                "--controller",
                "flc",
                "--grid",
                "5",
                "--duration",
                "2",
                "--out",
                str(tmp_path / "o"),
                "--certificate",
                str(tmp_path / "roa_flc.json"),
                "--json",
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert set(summary["maps"]) == {"flc/nominal/theta_thetadot", "flc/nominal/x_theta"}
    data = json.loads((tmp_path / "o" / "roa_map.json").read_text())
    assert np.array(data["flc/nominal/x_theta"]["outcome"]).shape == (5, 5)
    assert (tmp_path / "o" / "roa_map_flc_nominal_theta_thetadot.png").is_file()


@pytest.mark.parametrize(
    "argv, fragment, code",
    [
        (["roa-map"], "required", None),
        (["roa-map", "--controller", "lqr", "--grid", "abc"], "not an integer", None),
        (["roa-map", "--controller", "pid"], "unknown controller pid", 2),
        (["roa-map", "--controller", "lqr", "--grid", "1"], "--grid", None),
        (["roa-map", "--controller", "lqr", "--duration", "-1"], "--duration", None),
        (["roa-map", "--controller", "lqr", "--profile", "nosuch"], "unknown hardware profile", 2),
    ],
)
def test_roa_map_bad_arguments_exit_2(capsys, argv, fragment, code):
    if code is None:
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 2
    else:
        assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
