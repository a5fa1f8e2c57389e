"""Equations (1)–(2) of the paper, written once and scalar-generic.

Every function here accepts ``float``, ``AutoDiffXd``, ``symbolic.Expression`` or float numpy
arrays (elementwise, for the batch evaluator) through :mod:`twmr_drake.model.scalar`.  The Drake
plant, the linear analysis, the SOS programs and the fast many-loop evaluator all call these
functions, so the equations exist once.

Coordinates and signs (Section III-A): x [m] is the wheel travel along the surface, rightward
positive; θ [rad] is the body tilt from the upright (true vertical), clockwise (rightward) positive;
φ [rad] is the slope (φ > 0: the surface rises to the right).  The motor sits in the body and drives
the wheels, so its torque τ [N·m] acts +τ on the wheels and −τ on the body (input coupling).

Equations (1)–(2), with a horizontal push force F [N] at the body's COM added as generalized forces
Q_x = F cosφ and Q_θ = F l cosθ::

    a ẍ + b θ̈ − m_p l sin(θ+φ) θ̇² + sinφ (m_p+m_w) g = (τ + τ_r,m − τ_r,w)/r + F cosφ     (1)
    b ẍ + c θ̈ − m_p l g sinθ                       = −τ − τ_r,m + F l cosθ              (2)

with a = m_w + m_p + I_w/r², b = m_p l cos(θ+φ), c = I_p + m_p l².  They follow from the Lagrangian
L = ½aẋ² + m_p l cos(θ+φ) ẋθ̇ + ½cθ̇² − m_p g l cosθ − (m_p+m_w) g x sinφ with the generalized
forces Q_x = (τ + τ_r,m − τ_r,w)/r + F cosφ and Q_θ = −τ − τ_r,m + F l cosθ.  The drive resistance
τ_r,m and the rolling resistance τ_r,w are written here as *signed* torques: τ_r,m = −R_m(ẋ/r − θ̇)
and τ_r,w = +R_w(ẋ/r), with R the :class:`~twmr_drake.model.params.ResistanceModel` laws, so that
both always dissipate energy (the motor's power is τ(ẋ/r − θ̇)).
"""

from __future__ import annotations

import math

import numpy as np

from twmr_drake.model import scalar
from twmr_drake.model.params import ResistanceModel, TwmrParams

__all__ = [
    "check_slope",
    "equilibrium",
    "relative_wheel_rate",
    "resistance_torques",
    "accelerations",
    "input_gains",
    "derivatives",
    "energy",
]


def check_slope(params: TwmrParams, slope: float) -> float:
    """Validate a slope φ [rad]: finite, and with an equilibrium, r sinφ (m_p+m_w)/(m_p l) ≤ 1 (11).

    Returns φ as a float; raises ValueError naming the limit otherwise.
    """
    try:
        phi = float(slope)
    except (TypeError, ValueError):
        raise ValueError(f"slope must be a number in radians, got {slope!r}") from None
    if not math.isfinite(phi):
        raise ValueError(f"slope must be finite, got {slope!r}")
    if abs(phi) >= math.pi / 2:
        raise ValueError(f"slope must lie in (-pi/2, pi/2) rad, got {phi!r}")
    ratio = (
        params.wheel_radius
        * math.sin(phi)
        * params.total_mass
        / (params.pendulum_mass * params.com_distance)
    )
    if abs(ratio) > 1.0:
        limit = params.max_slope()
        raise ValueError(
            f"slope {phi:.6g} rad ({math.degrees(phi):.3f} deg) has no equilibrium: "
            f"r*sin(phi)*(m_p+m_w)/(m_p*l) = {ratio:.4f} > 1; the limit is "
            f"|phi| <= {limit:.6f} rad ({math.degrees(limit):.3f} deg) for these parameters "
            "(equation (11))"
        )
    return phi


def equilibrium(params: TwmrParams, slope: float = 0.0) -> tuple[float, float]:
    """The steady state on a slope: θ_e from (11) [rad] and the holding torque τ_s from (12) [N·m].

    θ_e = arcsin(r sinφ (m_p+m_w)/(m_p l)), τ_s = r sinφ (m_p+m_w) g.  Raises ValueError for a
    slope without an equilibrium.  At φ = 4.3° the paper's parameters give θ_e = 0.0910 rad and
    τ_s = 0.1854 N·m (the paper prints 0.09 and 0.1855).
    """
    phi = check_slope(params, slope)
    ratio = (
        params.wheel_radius
        * math.sin(phi)
        * params.total_mass
        / (params.pendulum_mass * params.com_distance)
    )
    theta_e = math.asin(ratio)
    tau_s = params.wheel_radius * math.sin(phi) * params.total_mass * params.gravity
    return theta_e, tau_s


def relative_wheel_rate(params: TwmrParams, velocity, angular_velocity):
    """ẋ/r − θ̇ [rad/s]: the wheel's rotation rate relative to the body, where the motor acts."""
    return velocity / params.wheel_radius - angular_velocity


def resistance_torques(
    params: TwmrParams,
    velocity,
    angular_velocity,
    drive_resistance: ResistanceModel | None = None,
    rolling_resistance: ResistanceModel | None = None,
):
    """The signed τ_r,m and τ_r,w [N·m] that enter (1)–(2) (see the module docstring)."""
    tau_rm = 0.0
    tau_rw = 0.0
    if drive_resistance is not None and not drive_resistance.is_zero:
        tau_rm = -drive_resistance.torque(relative_wheel_rate(params, velocity, angular_velocity))
    if rolling_resistance is not None and not rolling_resistance.is_zero:
        tau_rw = rolling_resistance.torque(velocity / params.wheel_radius)
    return tau_rm, tau_rw


def _solve(params: TwmrParams, angle, slope, rhs_x, rhs_theta, b=None):
    """Solve [[a, b], [b, c]] [ẍ, θ̈]ᵀ = [rhs_x, rhs_theta]ᵀ by Cramer's rule (D = ac − b² > 0);
    ``b`` is b(θ, φ) if the caller has it."""
    a = params.a
    c = params.c
    if b is None:
        b = params.b(angle, slope)
    det = a * c - b * b
    return (c * rhs_x - b * rhs_theta) / det, (a * rhs_theta - b * rhs_x) / det


def accelerations(
    params: TwmrParams,
    velocity,
    angle,
    angular_velocity,
    torque,
    push_force=0.0,
    slope: float = 0.0,
    drive_resistance: ResistanceModel | None = None,
    rolling_resistance: ResistanceModel | None = None,
):
    """(ẍ [m/s²], θ̈ [rad/s²]) from (1)–(2).

    Parameters
    ----------
    params : TwmrParams
    velocity, angle, angular_velocity : scalar or array
        ẋ [m/s], θ [rad], θ̇ [rad/s].  The position x does not enter the dynamics.
    torque : scalar or array
        Motor torque τ = u [N·m], +τ on the wheels and −τ on the body.
    push_force : scalar or array
        Horizontal force F [N] at the body's COM, rightward positive.
    slope : float
        φ [rad].
    drive_resistance, rolling_resistance : ResistanceModel or None
        Laws for τ_r,m and τ_r,w; None means none.
    """
    mpl = params.pendulum_mass * params.com_distance
    tau_rm, tau_rw = resistance_torques(
        params, velocity, angular_velocity, drive_resistance, rolling_resistance
    )
    sin_phi = math.sin(slope)
    cos_phi = math.cos(slope)
    sin_theta = scalar.sin(angle)
    cos_theta = scalar.cos(angle)
    if slope == 0.0:  # θ + φ is θ: its sine and cosine once each (an array's are the batch's cost)
        sin_theta_slope, cos_theta_slope = sin_theta, cos_theta
    else:
        sin_theta_slope, cos_theta_slope = scalar.sin(angle + slope), scalar.cos(angle + slope)
    rhs_x = (
        mpl * sin_theta_slope * angular_velocity * angular_velocity
        - sin_phi * params.total_mass * params.gravity
        + (torque + tau_rm - tau_rw) / params.wheel_radius
        + push_force * cos_phi
    )
    rhs_theta = (
        mpl * params.gravity * sin_theta
        - torque
        - tau_rm
        + push_force * params.com_distance * cos_theta
    )
    return _solve(params, angle, slope, rhs_x, rhs_theta, b=params.b_of_cos(cos_theta_slope))


def input_gains(params: TwmrParams, angle, slope: float = 0.0):
    """(g₁, g₂): ∂ẍ/∂u and ∂θ̈/∂u of the affine form (18), g₁ = (c/r + b)/D, g₂ = −(b/r + a)/D."""
    return _solve(params, angle, slope, 1.0 / params.wheel_radius, -1.0)


def derivatives(params: TwmrParams, state, torque, *forces):
    """The state derivative [ẋ, ẍ, θ̇, θ̈] of state [x, ẋ, θ, θ̇] (a 4-sequence, or a (..., 4) array).

    ``forces``: push_force, slope, drive_resistance, rolling_resistance, as for
    :func:`accelerations`.  Returns a list for scalar inputs, an array of the state's shape for
    array inputs.
    """
    if scalar.is_array(state):
        st = np.asarray(state)
        v, w = st[..., 1], st[..., 3]
        xdd, tdd = accelerations(params, v, st[..., 2], w, torque, *forces)
        return np.stack([v, xdd, w, tdd], axis=-1)
    _, v, th, w = state
    xdd, tdd = accelerations(params, v, th, w, torque, *forces)
    return [v, xdd, w, tdd]


def energy(params: TwmrParams, state, slope: float = 0.0):
    """Total mechanical energy [J] of the Lagrangian above, conserved without torque, resistance
    and push.

    E = ½aẋ² + bẋθ̇ + ½cθ̇² + m_p g l cosθ + (m_p+m_w) g x sinφ.  With the torque alone,
    dE/dt = τ(ẋ/r − θ̇): the motor's power, a sharp test of the input-coupling signs.
    """
    if scalar.is_array(state):
        st = np.asarray(state)
        x, v, th, w = st[..., 0], st[..., 1], st[..., 2], st[..., 3]
    else:
        x, v, th, w = state
    return (
        0.5 * params.a * v * v
        + params.b(th, slope) * v * w
        + 0.5 * params.c * w * w
        + params.pendulum_mass * params.gravity * params.com_distance * scalar.cos(th)
        + params.total_mass * params.gravity * x * math.sin(slope)
    )
