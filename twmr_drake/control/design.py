"""Linearization and LQR design on the plant with Drake's own tools (Appendix of the paper).

Inputs are checked before Drake sees them (Drake's discrete Riccati solver *aborts the process* on a
pair it finds not stabilizable or not detectable, it does not raise): the sampling period lies in
[:data:`MIN_PERIOD`, :data:`MAX_PERIOD`], each weight is 0 or in [:data:`MIN_WEIGHT`,
:data:`MAX_WEIGHT`], and the pair (A, B) and (Q^½, A) pass the PBH tests of stabilizability and
detectability (:func:`check_riccati_inputs`).  A design whose closed loop is not stable (continuous
poles in the open left half-plane; ZOH poles inside the unit circle for a discrete design) is
refused with a :class:`~twmr_drake.errors.DesignError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import DiscreteTimeApproximation
from pydrake.systems.controllers import (
    DiscreteTimeLinearQuadraticRegulator,
    LinearQuadraticRegulator,
)
from pydrake.systems.primitives import Linearize, LinearSystem

from twmr_drake.errors import DesignError
from twmr_drake.model import dynamics
from twmr_drake.model.paper import CONTROLLER_PERIOD, PAPER_Q, PAPER_R
from twmr_drake.model.params import ResistanceModel, TwmrParams
from twmr_drake.model.plant import TwmrPlant

__all__ = [
    "MIN_PERIOD",
    "MAX_PERIOD",
    "MIN_WEIGHT",
    "MAX_WEIGHT",
    "MAX_TIME_CONSTANT",
    "check_period",
    "check_riccati_inputs",
    "equilibrium",
    "equilibrium_state",
    "linearize",
    "lqr",
    "LqrDesign",
    "design_lqr",
    "zoh_discretize",
]


#: The sampling periods a design (and a scenario's controller) accepts [s].  Below 0.1 ms the ZOH
#: model is numerically the identity; above 0.2 s (5 Hz) the sample is longer than 1.4 time
#: constants of the open loop's unstable pole (6.886 rad/s), and the discretization's Riccati
#: equation soon becomes ill-posed (at 2 s it has no finite solution).
MIN_PERIOD = 1e-4
MAX_PERIOD = 0.2

#: Each diagonal entry of Q is 0 or in [MIN_WEIGHT, MAX_WEIGHT], and so is R (not 0): outside, the
#: Riccati equation's scaling (about 12 decades between the entries) leaves gains at round-off.
MIN_WEIGHT = 1e-6
MAX_WEIGHT = 1e6

#: The slowest closed-loop mode a design may have [s]: a loop whose slowest mode decays slower
#: (e.g. from weights ~12 decades apart, gains at round-off) is refused as not stable in practice.
MAX_TIME_CONSTANT = 1000.0

# PBH rank test: σ_min/σ_max of [λI − A, B] below this counts as rank deficient; a mode counts as
# unstable with |z| >= 1 − _MODE_MARGIN (discrete) or Re s >= −_MODE_MARGIN (continuous).  Both are
# stricter than Drake's own checks, so that an input passing them never reaches Drake's abort.
_RANK_TOL = 1e-7
_MODE_MARGIN = 1e-6


def check_period(period, name: str = "period") -> float:
    """``period`` [s] as a float if it lies in [MIN_PERIOD, MAX_PERIOD], else a DesignError."""
    try:
        value = float(period)
    except (TypeError, ValueError):
        raise DesignError(f"{name} must be a number of seconds, got {period!r}") from None
    if not (math.isfinite(value) and MIN_PERIOD <= value <= MAX_PERIOD):
        raise DesignError(f"{name} must be in [{MIN_PERIOD:g}, {MAX_PERIOD:g}] s, got {period!r}")
    return value


def _rank_deficient(m: np.ndarray) -> bool:
    sv = np.linalg.svd(m, compute_uv=False)
    return not (np.all(np.isfinite(sv)) and sv[-1] > _RANK_TOL * max(sv[0], 1.0))


def check_riccati_inputs(A, B, Q, *, discrete: bool, where: str = "LQR") -> None:
    """PBH tests: every mode that is not strictly stable is controllable from B, and observable in
    the cost (Q^½); a DesignError naming the mode otherwise (the Riccati equation has no stabilizing
    solution)."""
    A, B, Q = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, Q))
    B = B.reshape(A.shape[0], -1)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise DesignError(f"{where}: the model's A or B is not finite (check the period)")
    C = np.sqrt(np.clip(np.diag(Q), 0.0, None))
    eye = np.eye(A.shape[0])
    for lam in np.linalg.eigvals(A):
        unstable = abs(lam) >= 1 - _MODE_MARGIN if discrete else lam.real >= -_MODE_MARGIN
        if not unstable:
            continue
        if _rank_deficient(np.hstack([lam * eye - A, B.astype(complex)])):
            raise DesignError(
                f"{where} has no stabilizing solution: the mode {lam:.6g} is not controllable "
                "from the torque: (A, B) is not stabilizable (check the period and the parameters)"
            )
        if _rank_deficient(np.vstack([lam * eye - A, np.diag(C).astype(complex)])):
            raise DesignError(
                f"{where} has no stabilizing solution: the mode {lam:.6g} has no weight in "
                f"Q = diag({np.diag(Q).tolist()}): (Q, A) is not detectable (give the position "
                "and the angle weights > 0)"
            )


def equilibrium(params: TwmrParams | None = None, slope: float = 0.0) -> tuple[float, float]:
    """(θ_e [rad], τ_s [N·m]) on a slope φ [rad], equations (11)–(12)."""
    return dynamics.equilibrium(params or TwmrParams(), slope)


def equilibrium_state(
    params: TwmrParams | None = None, slope: float = 0.0, position: float = 0.0
) -> np.ndarray:
    """The equilibrium state [x, 0, θ_e, 0] (any position x is an equilibrium)."""
    theta_e, _ = equilibrium(params, slope)
    return np.array([position, 0.0, theta_e, 0.0])


def linearize(
    params: TwmrParams | None = None,
    slope: float = 0.0,
    *,
    drive_resistance: ResistanceModel | None = None,
    rolling_resistance: ResistanceModel | None = None,
) -> LinearSystem:
    """Drake ``Linearize`` of the plant at the slope's equilibrium, from the torque input.

    Returns a LinearSystem whose state is the deviation from [0, 0, θ_e, 0] and whose input is the
    deviation of the torque from τ_s [N·m]; A and B correspond to (19) of the Appendix (which gives
    A, B at φ = 0; on a slope they follow from (1)–(2) exactly rather than from (19)'s
    approximation).  At φ = 0: A[1,2] = −2.5079, A[3,2] = 47.4115, B = [0, 5.2206, 0, −38.5987]ᵀ,
    open-loop poles 0, 0, ±6.886 rad/s.
    """
    params = params or TwmrParams()
    plant = TwmrPlant(
        params=params,
        slope=slope,
        drive_resistance=drive_resistance,
        rolling_resistance=rolling_resistance,
    )
    theta_e, tau_s = plant.equilibrium()
    context = plant.CreateDefaultContext()
    context.SetContinuousState([0.0, 0.0, theta_e, 0.0])
    plant.torque_port.FixValue(context, [tau_s])
    plant.disturbance_port.FixValue(context, [0.0])
    return Linearize(
        plant,
        context,
        input_port_index=plant.torque_port.get_index(),
        output_port_index=plant.state_port.get_index(),
        equilibrium_check_tolerance=1e-9,
    )


def _weights(q, r) -> tuple[np.ndarray, np.ndarray]:
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (4,):
        raise DesignError(
            f"Q must have 4 diagonal entries (for x, xdot, theta, thetadot), got {q.size}"
        )
    ok = np.isfinite(q) & ((q == 0) | ((q >= MIN_WEIGHT) & (q <= MAX_WEIGHT)))
    if not np.all(ok):
        raise DesignError(
            f"Q entries must each be 0 or in [{MIN_WEIGHT:g}, {MAX_WEIGHT:g}], got {q.tolist()}"
        )
    try:
        r = float(r)
    except (TypeError, ValueError):
        raise DesignError(f"R must be a number, got {r!r}") from None
    if not (math.isfinite(r) and MIN_WEIGHT <= r <= MAX_WEIGHT):
        raise DesignError(f"R must be in [{MIN_WEIGHT:g}, {MAX_WEIGHT:g}], got {r!r}")
    return np.diag(q), np.array([[r]])


def lqr(A: np.ndarray, B: np.ndarray, q=PAPER_Q, r=PAPER_R) -> tuple[np.ndarray, np.ndarray]:
    """Continuous LQR with Drake: gains k (4,) in the paper's convention u = −kᵀe, and S (4×4)."""
    Q, R = _weights(q, r)
    check_riccati_inputs(A, B, Q, discrete=False, where="continuous LQR")
    try:
        K, S = LinearQuadraticRegulator(np.asarray(A), np.asarray(B).reshape(4, 1), Q, R)
    except RuntimeError as err:
        raise DesignError(
            f"LQR has no stabilizing solution for Q={np.diag(Q).tolist()}, R={R[0, 0]}: {err}"
        ) from None
    return K.reshape(-1), S


def zoh_discretize(system: LinearSystem, period: float = CONTROLLER_PERIOD) -> LinearSystem:
    """The exact zero-order-hold discretization with Drake's ``DiscreteTimeApproximation``."""
    return DiscreteTimeApproximation(system, check_period(period))


def _pole_list(poles) -> list[list[float]]:
    return [
        [float(np.real(p)), float(np.imag(p))]
        for p in sorted(np.asarray(poles), key=lambda z: (np.real(z), np.imag(z)))
    ]


@dataclass
class LqrDesign:
    """An LQR design at a slope's equilibrium, with the gains in the paper's convention u = −kᵀe."""

    slope: float  # φ [rad]
    theta_e: float  # θ_e [rad], (11)
    tau_s: float  # τ_s [N·m], (12)
    A: np.ndarray  # 4×4, continuous
    B: np.ndarray  # (4,)
    q: np.ndarray  # diag(Q)
    r: float  # R
    K: np.ndarray  # (4,), u = τ_s − K·(x − x*)
    S: np.ndarray  # 4×4 Riccati solution (cost-to-go xᵀSx)
    discrete: bool  # True: designed on the 100 Hz ZOH model
    period: float  # sampling period used for the ZOH analysis [s]
    Ad: np.ndarray = field(repr=False)  # ZOH discretization
    Bd: np.ndarray = field(repr=False)

    @property
    def open_loop_poles(self) -> np.ndarray:
        """Eigenvalues of A [1/s]."""
        return np.linalg.eigvals(self.A)

    @property
    def closed_loop_poles(self) -> np.ndarray:
        """Eigenvalues of A − BKᵀ [1/s] (continuous feedback)."""
        return np.linalg.eigvals(self.A - np.outer(self.B, self.K))

    @property
    def closed_loop_poles_zoh(self) -> np.ndarray:
        """Eigenvalues z of Ad − Bd Kᵀ: the loop sampled with a zero-order hold; stable: |z| < 1."""
        return np.linalg.eigvals(self.Ad - np.outer(self.Bd, self.K))

    def to_dict(self) -> dict:
        """A JSON-ready dict (keys documented in the CLI's ``design --json``)."""
        zoh = self.closed_loop_poles_zoh
        return {
            "slope_rad": self.slope,
            "slope_deg": math.degrees(self.slope),
            "theta_e": self.theta_e,
            "tau_s": self.tau_s,
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "Q": self.q.tolist(),
            "R": self.r,
            "discrete": self.discrete,
            "period": self.period,
            "K": self.K.tolist(),
            "convention": "u = tau_s - K . (x - x_eq)",
            "open_loop_poles": _pole_list(self.open_loop_poles),
            "closed_loop_poles": _pole_list(self.closed_loop_poles),
            "closed_loop_poles_zoh": _pole_list(zoh),
            "closed_loop_zoh_max_abs": float(np.max(np.abs(zoh))),
        }


def _check_closed_loop(A, B, Ad, Bd, K, discrete: bool, q, r, period: float) -> None:
    """A DesignError unless the loop the design is for is stable with every mode's time constant
    at most MAX_TIME_CONSTANT: continuous poles of A − BKᵀ with Re s < −1/MAX_TIME_CONSTANT, or
    ZOH poles of Ad − BdKᵀ with |z| < exp(−period/MAX_TIME_CONSTANT)."""
    weights = f"Q = diag({np.asarray(q, dtype=float).tolist()}), R = {float(r):g}"
    if not np.all(np.isfinite(K)):
        raise DesignError(f"LQR gave non-finite gains {K.tolist()} for {weights}")
    if discrete:
        worst = float(np.max(np.abs(np.linalg.eigvals(Ad - np.outer(Bd, K)))))
        bound = math.exp(-period / MAX_TIME_CONSTANT)
        if not worst < bound:
            raise DesignError(
                f"the discrete LQR loop is not stable in practice (max |z| = {worst:.9f}, needs < "
                f"{bound:.9f}: time constants <= {MAX_TIME_CONSTANT:g} s) for {weights}"
            )
    else:
        worst = float(np.max(np.real(np.linalg.eigvals(A - np.outer(B, K)))))
        if not worst < -1.0 / MAX_TIME_CONSTANT:
            raise DesignError(
                f"the LQR loop is not stable in practice (max Re s = {worst:.6g} 1/s, needs < "
                f"{-1.0 / MAX_TIME_CONSTANT:g}: time constants <= {MAX_TIME_CONSTANT:g} s) for "
                f"{weights}"
            )


def design_lqr(
    params: TwmrParams | None = None,
    slope: float = 0.0,
    *,
    q=PAPER_Q,
    r=PAPER_R,
    discrete: bool = False,
    period: float = CONTROLLER_PERIOD,
    drive_resistance: ResistanceModel | None = None,
    rolling_resistance: ResistanceModel | None = None,
) -> LqrDesign:
    """Linearize at the slope's equilibrium and design the LQR (continuous, or 100 Hz discrete).

    With the paper's Q = diag(100, 0.1, 900, 1), R = 1 on flat ground, the continuous design gives
    k = [−10.0000, −13.2218, −35.3382, −3.4504], the paper's gains.  Raises
    :class:`~twmr_drake.errors.DesignError` for a slope without an equilibrium, Q or R out of
    range, a period that is not positive, or no stabilizing solution.
    """
    params = params or TwmrParams()
    try:
        lin = linearize(
            params, slope, drive_resistance=drive_resistance, rolling_resistance=rolling_resistance
        )
    except ValueError as err:  # the model's own checks (slope, parameters) name the field
        raise DesignError(str(err)) from None
    A = np.array(lin.A())
    B = np.array(lin.B()).reshape(-1)
    disc = zoh_discretize(lin, period)
    Ad = np.array(disc.A())
    Bd = np.array(disc.B()).reshape(-1)
    if discrete:
        Q, R = _weights(q, r)
        check_riccati_inputs(Ad, Bd, Q, discrete=True, where=f"discrete LQR at {period:g} s")
        try:
            K, S = DiscreteTimeLinearQuadraticRegulator(Ad, Bd.reshape(4, 1), Q, R)
        except RuntimeError as err:
            raise DesignError(f"discrete LQR has no stabilizing solution: {err}") from None
        K = np.asarray(K).reshape(-1)
    else:
        K, S = lqr(A, B, q, r)
    K = np.asarray(K, dtype=float).reshape(-1)
    _check_closed_loop(A, B, Ad, Bd, K, discrete, q, r, float(period))
    theta_e, tau_s = equilibrium(params, slope)
    return LqrDesign(
        slope=float(slope),
        theta_e=theta_e,
        tau_s=tau_s,
        A=A,
        B=B,
        q=np.asarray(q, dtype=float),
        r=float(r),
        K=K,
        S=np.asarray(S),
        discrete=bool(discrete),
        period=float(period),
        Ad=Ad,
        Bd=Bd,
    )
