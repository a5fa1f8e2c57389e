import math

import numpy as np
import pytest

from twmr_drake import TwmrPlant, design_lqr, equilibrium, linearize
from twmr_drake.control.design import equilibrium_state, lqr, zoh_discretize


def appendix_19(p, theta_r=0.0, phi=0.0):
    """A0 and g0 of (19), with b0 = m_p l cos(θ_r + φ) (the Appendix's slips corrected)."""
    a, c = p.a, p.c
    b0 = p.pendulum_mass * p.com_distance * math.cos(theta_r + phi)
    d = a * c - b0**2
    mplg = p.pendulum_mass * p.com_distance * p.gravity * math.cos(theta_r)
    A = np.array([[0, 1, 0, 0], [0, 0, -b0 * mplg / d, 0], [0, 0, 0, 1], [0, 0, a * mplg / d, 0]])
    g = np.array([0, c / (p.wheel_radius * d) + b0 / d, 0, -b0 / (p.wheel_radius * d) - a / d])
    return A, g


def test_linearize_matches_appendix(params):
    lin = linearize(params)
    A0, g0 = appendix_19(params)
    np.testing.assert_allclose(lin.A(), A0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(lin.B()).ravel(), g0, atol=1e-12)
    assert lin.A()[1, 2] == pytest.approx(-2.5079, abs=1e-4)
    assert lin.A()[3, 2] == pytest.approx(47.4115, abs=1e-4)
    np.testing.assert_allclose(
        np.sort(np.linalg.eigvals(lin.A()).real), [-6.8856, 0, 0, 6.8856], atol=1e-4
    )


@pytest.mark.parametrize("slope_deg", [0.0, 2.45, 4.3, -10.0])
def test_linearize_matches_finite_differences(params, slope_deg):
    phi = math.radians(slope_deg)
    lin = linearize(params, phi)
    plant = TwmrPlant(params, slope=phi)
    x0 = equilibrium_state(params, phi)
    _, tau_s = equilibrium(params, phi)

    def f(x, u):
        ctx = plant.CreateDefaultContext()
        ctx.SetContinuousState(x)
        plant.get_input_port(0).FixValue(ctx, [u])
        return plant.EvalTimeDerivatives(ctx).CopyToVector()

    h = 1e-6
    A_fd = np.column_stack(
        [(f(x0 + h * e, tau_s) - f(x0 - h * e, tau_s)) / (2 * h) for e in np.eye(4)]
    )
    B_fd = (f(x0, tau_s + h) - f(x0, tau_s - h)) / (2 * h)
    np.testing.assert_allclose(lin.A(), A_fd, atol=1e-6)
    np.testing.assert_allclose(np.asarray(lin.B()).ravel(), B_fd, atol=1e-6)
    np.testing.assert_allclose(
        f(x0, tau_s), 0.0, atol=1e-12
    )  # the derivatives vanish at (θ_e, τ_s)


def test_paper_lqr_gains():
    d = design_lqr()
    np.testing.assert_allclose(d.K, [-10.0000, -13.2218, -35.3382, -3.4504], atol=5e-5)
    assert np.all(d.closed_loop_poles.real < 0)
    assert np.max(np.abs(d.closed_loop_poles_zoh)) < 1


def test_lqr_solves_the_riccati_equation():
    d = design_lqr()
    A, B, S = d.A, d.B.reshape(4, 1), d.S
    residual = A.T @ S + S @ A - S @ B @ B.T @ S / d.r + np.diag(d.q)
    np.testing.assert_allclose(residual, 0, atol=1e-8)
    np.testing.assert_allclose(d.K, (B.T @ S).ravel() / d.r, atol=1e-10)


def test_discrete_lqr_satisfies_discrete_riccati():
    d = design_lqr(discrete=True)
    Ad, Bd, S = d.Ad, d.Bd.reshape(4, 1), d.S
    R = np.array([[d.r]])
    K = np.linalg.solve(R + Bd.T @ S @ Bd, Bd.T @ S @ Ad)
    np.testing.assert_allclose(d.K, K.ravel(), rtol=1e-8)
    assert np.max(np.abs(d.closed_loop_poles_zoh)) < 1


def test_zoh_discretization_is_the_matrix_exponential(params):
    lin = linearize(params)
    disc = zoh_discretize(lin, 0.01)
    # Exact ZOH via the augmented matrix exponential, computed by a truncated series.
    M = np.zeros((5, 5))
    M[:4, :4] = lin.A() * 0.01
    M[:4, 4:] = np.asarray(lin.B()) * 0.01
    E, term = np.eye(5), np.eye(5)
    for k in range(1, 30):
        term = term @ M / k
        E = E + term
    np.testing.assert_allclose(disc.A(), E[:4, :4], atol=1e-12)
    np.testing.assert_allclose(np.asarray(disc.B()).ravel(), E[:4, 4], atol=1e-12)


@pytest.mark.parametrize(
    "deg, theta_e, tau_s", [(4.3, 0.0910, 0.1854), (2.45, 0.0518, 0.1057), (0.0, 0.0, 0.0)]
)
def test_slope_equilibria(params, deg, theta_e, tau_s):
    th, tau = equilibrium(params, math.radians(deg))
    assert th == pytest.approx(theta_e, abs=5e-5) and tau == pytest.approx(tau_s, abs=5e-5)


def test_slope_design_has_the_equilibrium_in_its_dict():
    out = design_lqr(slope=math.radians(4.3)).to_dict()
    assert out["theta_e"] == pytest.approx(0.0910, abs=5e-5)
    assert len(out["K"]) == 4 and np.array(out["A"]).shape == (4, 4) and len(out["B"]) == 4
    assert all(len(p) == 2 for p in out["open_loop_poles"] + out["closed_loop_poles"])


def test_bad_weights():
    with pytest.raises(ValueError, match="Q must have 4"):
        design_lqr(q=(1, 2, 3))
    with pytest.raises(ValueError, match=r"Q entries must each be 0 or in \[1e-06, 1e\+06\]"):
        design_lqr(q=(1, -2, 3, 4))
    with pytest.raises(ValueError, match=r"R must be in \[1e-06, 1e\+06\]"):
        design_lqr(r=0.0)
    with pytest.raises(ValueError, match=r"period must be in \[0.0001, 0.2\] s"):
        design_lqr(period=-0.01)
    with pytest.raises(ValueError, match="no equilibrium"):
        design_lqr(slope=math.radians(70))


def test_unstabilizable_lqr_is_a_value_error():
    with pytest.raises(ValueError, match="LQR has no stabilizing solution"):
        lqr(np.diag([1.0, 1, 1, 1]), np.zeros(4))
