"""The closed-loop diagram and its simulation: names, regulation, falls, plant variants, logs.

Every check reads the series ``simulate`` returns (sampled at the controller instants t_k) and
compares them with an independent oracle: the control law applied to the logged signals, the
reference recursions of trajectory.py, the push protocol of the scenario.
"""

import dataclasses
import math

import numpy as np
import pytest

from twmr_drake.control import references as trajectory
from twmr_drake.control import rulebase as fuzzy
from twmr_drake.control.controllers import FuzzyController, LinearController
from twmr_drake.control.design import design_lqr, equilibrium
from twmr_drake.scenarios import Push, builtin_scenario
from twmr_drake.sim.diagram import make_closed_loop, operating_point, push_trajectory
from twmr_drake.sim.metrics import SETTLE_BAND_X as BAND
from twmr_drake.sim.runner import simulate


@pytest.fixture(scope="module")
def runs():
    """Simulations shared by several tests (each shipped scenario simulated once)."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = simulate(builtin_scenario(name))
        return cache[name]

    return get


def flc_from(theta0, duration=5.0):
    """The FLC of Fig. 8 without the push, from a tilt theta0 [rad]."""
    return dataclasses.replace(
        builtin_scenario("fig8"),
        name="flc_tilt",
        push=None,
        duration=duration,
        initial_state=[0.0, 0.0, theta0, 0.0],
    )


# ------------------------------------------------------------------------------------ the diagram
@pytest.mark.parametrize(
    "name, extra, absent",
    [
        ("fig8", ["push"], ["measured_position"]),
        ("fig16", ["measured_position"], ["push"]),
        ("fig7", [], ["push", "measured_position"]),
    ],
)
def test_make_closed_loop_names(name, extra, absent):
    loop = make_closed_loop(builtin_scenario(name))
    d = loop.diagram
    assert d.get_name() == f"twmr_{name}"
    names = [s.get_name() for s in d.GetSystems()]
    expected = ["plant", "controller", "reference", "push", "logged", "log"]
    expected += [n for n in extra if n != "push"]
    assert sorted(names) == sorted(expected)
    for n in absent:
        if n != "push":  # the push source is there without a push (zero), its log row is not
            assert n not in names
    graph = d.GetGraphvizString()
    for n in expected + [f"twmr_{name}"]:
        assert n in graph
    assert loop.plant.get_name() == "plant" and loop.controller.get_name() == "controller"
    assert loop.reference.get_name() == "reference" and loop.log.get_name() == "log"
    # one logger: the signals' rows, in order, without gaps
    signals = ["state", "reference", "torque", "measured"] + (["push"] if "push" in extra else [])
    assert list(loop.log_rows) == signals
    sizes = {"state": 4, "reference": 4, "torque": 1, "measured": 4, "push": 1}
    rows = [loop.log_rows[n] for n in signals]
    assert [r.stop - r.start for r in rows] == [sizes[n] for n in signals]
    assert rows[0].start == 0 and all(a.stop == b.start for a, b in zip(rows, rows[1:]))
    assert loop.log.get_input_port().size() == rows[-1].stop


@pytest.mark.parametrize(
    "name, cls",
    [
        ("fig7", LinearController),
        ("fig9", LinearController),
        ("fig8", FuzzyController),
        ("fig17", FuzzyController),
    ],
)
def test_controller_built_from_scenario(name, cls):
    s = builtin_scenario(name)
    loop = make_closed_loop(s)
    assert isinstance(loop.controller, cls)
    assert loop.controller.period == s.controller_period
    if name == "fig7":  # gains designed by LQR from q, r
        np.testing.assert_allclose(loop.controller.gains, design_lqr().K, rtol=1e-12)
        np.testing.assert_allclose(
            loop.controller.gains, [-10.0, -13.2218, -35.3382, -3.4504], atol=5e-5
        )
    if name == "fig9":
        np.testing.assert_array_equal(loop.controller.gains, s.controller.gains)
    if cls is FuzzyController:
        np.testing.assert_allclose(
            loop.controller.rule_base.output_parameters,
            fuzzy.output_parameters(s.controller.gains, s.controller.ranges),
        )


def test_operating_point_on_slopes():
    fig17 = make_closed_loop(builtin_scenario("fig17"))  # from (11)-(12)
    theta_e, tau_s = equilibrium(slope=math.radians(2.45))
    assert fig17.pendulum_reference == pytest.approx(
        theta_e
    ) and fig17.feedforward_torque == pytest.approx(tau_s)
    assert fig17.pendulum_reference == pytest.approx(0.0518, abs=5e-5)
    assert fig17.controller.feedforward_torque == pytest.approx(0.1057, abs=5e-5)
    fig13 = builtin_scenario("fig13")  # the paper's printed values override (11)-(12)
    assert operating_point(fig13) == (0.09, 0.1855)
    assert operating_point(builtin_scenario("fig8")) == (0.0, 0.0)


# ------------------------------------------------------------------------------------ the series
@pytest.mark.parametrize("name", ["fig7", "fig16"])
def test_series_shapes_and_sampling(runs, name):
    r = runs(name)
    s = r.scenario
    n = int(round(s.duration / s.controller_period)) + 1
    assert r.status == "completed" and r.fell_at is None
    assert r.t.shape == (n,) and r.state.shape == (n, 4) and r.reference.shape == (n, 4)
    assert r.torque.shape == (n,) and r.measured.shape == (n, 4) and r.push.shape == (n,)
    np.testing.assert_allclose(r.t, np.arange(n) * s.controller_period, atol=1e-9)
    np.testing.assert_allclose(r.state[0], s.initial_state)
    np.testing.assert_array_equal(r.measured, r.state)  # nominal model: ideal measurement
    assert set(r.arrays()) == {"t", "state", "reference", "torque", "measured", "push"}


def test_fig7_lqr_regulates_within_2cm_by_3s(runs):
    r = runs("fig7")
    x, th = r.state[:, 0], r.state[:, 2]
    after = r.t >= 3.0
    assert np.all(np.abs(x[after]) < BAND)
    assert np.max(np.abs(x[~after])) > BAND  # the non-minimum-phase excursion happens before
    assert abs(x[-1]) < 1e-3 and abs(th[-1]) < 1e-3  # no steady-state error
    assert abs(th[0]) == pytest.approx(0.3)


def test_flc_from_large_tilt_falls_and_stops():
    s = flc_from(0.3)
    r = simulate(s)
    fall = math.radians(s.fall_angle_deg)
    assert r.status == "fell"
    assert r.fell_at is not None and 0.0 < r.fell_at < s.duration
    assert r.t[-1] <= r.fell_at + 1e-9 and r.fell_at - r.t[-1] < s.controller_period + 1e-9
    assert np.all(np.abs(r.state[:-1, 2]) <= fall)
    assert len(r.t) == len(r.state) == len(r.torque) == len(r.reference) == len(r.push)
    assert r.metrics["duration"] == pytest.approx(r.t[-1])


def test_fallen_run_ends_with_the_fall_sample():
    """The series end at fell_at with the tilt just past the fall angle (not tumbling)."""
    s = flc_from(0.3)
    r = simulate(s)
    fall = math.radians(s.fall_angle_deg)
    assert r.status == "fell"
    assert r.t[-1] == pytest.approx(r.fell_at, abs=1e-9)
    assert fall < abs(r.state[-1, 2]) < fall + 0.2
    assert r.metrics["max_abs_theta"] > fall


def test_flc_from_small_tilt_does_not_fall():
    r = simulate(flc_from(0.01, duration=5.0))
    assert r.status == "completed" and r.fell_at is None and r.t[-1] == pytest.approx(5.0)


@pytest.mark.parametrize(
    "scenario",
    [
        lambda: builtin_scenario("fig7"),
        lambda: dataclasses.replace(
            builtin_scenario("fig8"), duration=17.0
        ),  # FLC with the push at 15 s
    ],
    ids=["linear-fig7", "fuzzy-fig8"],
)
def test_compiled_and_python_plants_agree(scenario):
    s = scenario()
    a = simulate(s, closed_loop=make_closed_loop(s, compiled_plant=True))
    b = simulate(s, closed_loop=make_closed_loop(s, compiled_plant=False))
    assert a.status == b.status and a.t.shape == b.t.shape
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-6)
    np.testing.assert_allclose(a.torque, b.torque, rtol=0, atol=1e-6)
    assert np.max(np.abs(a.state[:, 0])) > 1e-3  # something happened


def test_compiled_plant_carrying_the_drive_train_agrees_with_the_separate_one():
    """Hardware profile: the compiled plant with the drive-train law inside (one C++ system) against
    the Python plant fed by the separate drive-train SymbolicVectorSystem.  The two evaluate the
    same law in a different order of rounding; the sensor quantization later turns last-bit
    differences into different codes, so compare the first 2 s (backlash impacts, play and contact
    included)."""
    s = dataclasses.replace(builtin_scenario("fig8"), duration=2.0, push=None)
    fused = make_closed_loop(s, hardware="hardware", compiled_plant=True)
    split = make_closed_loop(s, hardware="hardware", compiled_plant=False)
    assert (
        fused.plant.drivetrain is not None and "drivetrain" not in fused.extras["hardware_systems"]
    )
    assert "drivetrain" in split.extras["hardware_systems"]
    a, b = simulate(s, closed_loop=fused), simulate(s, closed_loop=split)
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-8)
    np.testing.assert_allclose(
        a.extras["hardware"]["applied_torque"],
        b.extras["hardware"]["applied_torque"],
        rtol=0,
        atol=1e-7,
    )
    faces = a.extras["hardware"]["drivetrain"][:, 1]
    assert np.any(faces == 0.0) and np.any(faces != 0.0)  # in the play and in contact


# ------------------------------------------------------------------ the law on the logged signals
@pytest.mark.parametrize("name", ["fig7", "fig9", "fig10"])
def test_linear_torque_is_law_on_logged_measurement(runs, name):
    r = runs(name)
    loop = make_closed_loop(r.scenario)
    k = loop.controller.gains
    expected = -(r.measured - r.reference) @ k + loop.feedforward_torque
    np.testing.assert_allclose(r.torque, expected, rtol=0, atol=1e-9)
    # the shift matters: the law one sample off does not match
    assert np.max(np.abs(r.torque[1:] - expected[:-1])) > 1e-3


@pytest.mark.parametrize("name", ["fig8", "fig13", "fig16"])
def test_fuzzy_torque_is_rule_base_on_logged_measurement(runs, name):
    r = runs(name)
    loop = make_closed_loop(r.scenario)
    rb = loop.controller.rule_base
    expected = (
        fuzzy.fuzzy_torque(r.measured - r.reference, rb.output_parameters, rb.ranges)
        + loop.feedforward_torque
    )
    np.testing.assert_allclose(r.torque, expected, rtol=0, atol=1e-9)
    assert np.max(np.abs(r.torque[1:] - expected[:-1])) > 1e-3


def test_delay_and_saturation_in_closed_loop():
    s = dataclasses.replace(
        builtin_scenario("fig7"), computation_delay=True, torque_limit=6.0, duration=3.0
    )
    r = simulate(s)
    k = make_closed_loop(s).controller.gains
    law = np.clip(-(r.measured - r.reference) @ k, -6.0, 6.0)
    assert r.torque[0] == 0.0  # nothing computed yet: the initial hold (tau_s = 0)
    np.testing.assert_allclose(r.torque[1:], law[:-1], atol=1e-9)
    assert np.max(np.abs(r.torque)) == pytest.approx(6.0)


# ------------------------------------------------------------------------------- the references
def test_fig15_reference_is_equation_3_4(runs):
    r = runs("fig15")
    p = r.scenario.reference
    params = trajectory.TrajectoryParams(
        **{f: getattr(p, f) for f in trajectory.TrajectoryParams.__dataclass_fields__}
    )
    np.testing.assert_allclose(
        r.reference[:, 0], trajectory.reference_positions(len(r.t), params), atol=1e-12
    )
    np.testing.assert_allclose(
        r.reference[:, 1], trajectory.reference_velocity(r.t, params), atol=1e-12
    )
    np.testing.assert_array_equal(r.reference[:, 2:], 0.0)
    assert r.reference[-1, 0] == pytest.approx(1.5)
    assert np.all(np.diff(r.reference[:, 0]) >= -1e-12)


@pytest.mark.parametrize("name", ["fig16", "fig17"])
def test_modified_reference_is_equation_15_of_measured_position(runs, name):
    r = runs(name)
    p = r.scenario.reference
    params = trajectory.TrajectoryParams(
        **{f: getattr(p, f) for f in trajectory.TrajectoryParams.__dataclass_fields__}
    )
    x1, xrn, v = r.measured[:, 0], r.reference[:, 0], r.reference[:, 1]
    np.testing.assert_allclose(xrn, trajectory.modified_reference_positions(x1, params), atol=1e-12)
    np.testing.assert_allclose(v, trajectory.reference_velocity(r.t, params), atol=1e-12)
    theta_r = make_closed_loop(r.scenario).pendulum_reference
    np.testing.assert_allclose(r.reference[:, 2], theta_r)
    # (15): while moving, the next reference restarts from the robot when it is ahead ...
    xd = params.setpoint - trajectory.SETPOINT_TOLERANCE
    moving = (x1[:-1] < xd) & (xrn[:-1] < xd)
    ahead = moving & (x1[:-1] > xrn[:-1])
    behind = moving & ~ahead
    assert ahead.sum() > 10 and behind.sum() > 10
    step = v[:-1] * params.period
    np.testing.assert_allclose(xrn[1:][ahead], x1[:-1][ahead] + step[ahead], atol=1e-12)
    np.testing.assert_allclose(xrn[1:][behind], xrn[:-1][behind] + step[behind], atol=1e-12)
    # ... so it is never behind the robot's last measured position
    assert np.all(xrn[1:][moving] >= x1[:-1][moving] - 1e-12)
    # and the planned (unmodified) reference would have been behind the robot
    planned = trajectory.reference_positions(len(r.t), params)
    assert np.any(planned[1:][moving] < x1[:-1][moving] - 1e-3)


def test_regulation_reference_is_constant(runs):
    r = runs("fig13")
    np.testing.assert_array_equal(r.reference, np.tile([0.0, 0.0, 0.09, 0.0], (len(r.t), 1)))


# ------------------------------------------------------------------------------------ the push
@pytest.mark.parametrize("name", ["fig8", "fig10"])
def test_push_series_is_nonzero_exactly_during_the_push(runs, name):
    r = runs(name)
    p = r.scenario.push
    on = (r.t >= p.start - 1e-9) & (r.t < p.start + p.duration - 1e-9)
    assert on.sum() == round(p.duration / r.scenario.controller_period)
    np.testing.assert_array_equal(r.push[on], p.force)
    np.testing.assert_array_equal(r.push[~on], 0.0)
    # and it moves the robot: the wheel position changes much more after the push than before
    before = r.t < p.start
    assert np.max(np.abs(r.state[~before, 0])) > 5 * np.max(np.abs(r.state[before, 0]))


def test_push_trajectory_profile():
    s = dataclasses.replace(
        builtin_scenario("fig7"), push=Push(start=2.0, force=-3.0, duration=0.25)
    )
    traj = push_trajectory(s)
    for t, f in (
        (0.0, 0.0),
        (1.999, 0.0),
        (2.0, -3.0),
        (2.2, -3.0),
        (2.25, 0.0),
        (9.0, 0.0),
        (10.0, 0.0),
    ):
        assert traj.value(t)[0, 0] == pytest.approx(f), t
    at_zero = dataclasses.replace(s, push=Push(start=0.0, force=5.0, duration=0.1))
    assert push_trajectory(at_zero).value(0.0)[0, 0] == 5.0
    none = push_trajectory(builtin_scenario("fig7"))
    assert none.value(5.0)[0, 0] == 0.0 and none.end_time() >= 10.0
