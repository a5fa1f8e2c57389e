"""Certified regions of attraction (SOS with Drake's MathematicalProgram) for the paper's
controllers.

Each certificate is an ellipsoid E = {(x − x*)ᵀS(x − x*) ≤ ρ} of the state [x, ẋ, θ, θ̇] (m, m/s,
rad, rad/s) with x* = 0 (flat ground), on which V = (x − x*)ᵀS(x − x*) is proven to decrease along
the *continuous* closed loop of the exact model (1)–(2) of Xu, Guo and Lee (no resistance, no push,
φ = 0): every trajectory starting in E stays in E and tends to x*.

How (see :mod:`twmr_drake.analysis.roa.sos`): D(θ)V̇ — the mass-matrix determinant D = ac − b² > 0
multiplied through — is a polynomial in x and in sinθ, cosθ, sinθcosθ, sin²θ; each trigonometric
feature is enclosed by its Taylor polynomial plus a rigorously bounded remainder on |θ| ≤ θ_max(ρ),
which makes the SOS condition a proof for the exact trigonometric dynamics (not for a Taylor
surrogate).  ρ is the largest level (bisection) for which

    −D V̇ − λ(x)(ρ − V) − ε μ zᵀz is SOS (λ SOS), on each polynomial piece of the law,

capped so that E respects the torque limit (max over E of |u| ≤ u_max, analytic) and, for the FLC,
lies in the box |e_j| ≤ m_j where the rule base is the separable polynomial.

Controllers:

* ``lqr``: u = −kᵀx, k from :func:`twmr_drake.control.design.design_lqr` (the paper's
  k = [−10, −13.2218, −35.3382, −3.4504], Section V-A), S the Riccati solution (cost-to-go);
* ``linear_k`` / ``linear_2k``: the experimental gains [−10, −0.5, −35, −1.5] and their double
  (Figs. 9–10), S from the Lyapunov equation A_clᵀS + SA_cl = −(Q + kkᵀ), Q = diag(100, 0.1, 900, 1)
  (which gives the Riccati S for the LQR gains);
* ``flc`` (and ``flc_lqr``): the 16-rule T–S controller (5)–(6) with outputs vertex-matched to the
  experimental (LQR) gains, m = [0.5, 0.35, π/6, 0.2]; on each orthant of the box it is the
  quadratic u = −Σ_j k_j(2e_j − σ_j e_j²/m_j) (S-procedure multipliers for σ_j e_j ≥ 0), a common V
  from the Lyapunov equation of its linearization (gain 2k).

A certificate is *not* a statement about the paper's 100 Hz sampled loop: ``assumptions.sampling``
is "continuous"; :func:`twmr_drake.analysis.roa.soundness.check_certificate` can also report (for
information) how the zero-order-hold loop fares from the certified states.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RealContinuousLyapunovEquation
from pydrake.solvers import MathematicalProgram
from pydrake.symbolic import Polynomial, Variables

from twmr_drake import files
from twmr_drake.analysis.roa.loop import (
    FuzzyLaw,
    LinearLaw,
    LockedWheelLaw,
    RuleBaseLaw,
    ray_level,
)
from twmr_drake.analysis.roa.sos import LevelSearch, TrigPolynomialLoop, make_solver
from twmr_drake.control.configs import Fuzzy, Linear
from twmr_drake.control.design import design_lqr
from twmr_drake.control.registry import ALL_CONTROLLER_NAMES, controller_config
from twmr_drake.errors import CertificateError, TwmrError
from twmr_drake.model.paper import EXPERIMENTAL_GAINS, PAPER_Q, PAPER_R, PAPER_RANGES
from twmr_drake.model.params import TwmrParams
from twmr_drake.model.plant import STATE_NAMES
from twmr_drake.model.serialize import jsonable

__all__ = [
    "CONTROLLERS",
    "UNAVAILABLE",
    "REQUIRED_KEYS",
    "MAX_CERTIFICATE_BYTES",
    "check_certificate_data",
    "load_certificate_data",
    "Certificate",
    "lyapunov_matrix",
    "certify_linear",
    "certify_lqr",
    "certify_flc",
    "certify_locked_wheel",
    "certify",
    "certify_rule_base",
    "certify_config",
    "law_from_parameters",
]

#: Controllers of the registry without a certificate, and why.
UNAVAILABLE = {
    "ftpc": (
        "no certificate: the FTPC reconstruction (twmr_drake.control.controllers.ftpc, after ref. "
        "[4]) leans the body "
        "through a 49-rule Mamdani map with min/max inference: piecewise linear on many cells "
        "whose "
        "boundaries move with the max-aggregation, not implemented in this SOS search (polynomial "
        "and "
        "orthant-wise polynomial laws only); with the position dead zone delta > 0 of Fig. 11 the "
        "origin "
        "is not even asymptotically stable (the loop rests anywhere in the zone)"
    ),
    "smc": (
        "no certificate: the coupled sliding-mode reconstruction "
        "(twmr_drake.control.controllers.smc, after refs. "
        "[12]-[13]) divides by the state-dependent input gain g2 + alpha*g1 and switches through "
        "the "
        "boundary layer sat(s/Phi); this SOS search implements polynomial and orthant-wise "
        "polynomial laws "
        "only (the SMC would need its saturation regions as S-procedure pieces and the denominator "
        "multiplied through)"
    ),
}
#: Controllers with a certificate (:data:`twmr_drake.control.registry.ALL_CONTROLLER_NAMES` but
#: :data:`UNAVAILABLE`).
CONTROLLERS = tuple(n for n in ALL_CONTROLLER_NAMES if n not in UNAVAILABLE)
#: Keys every certificate JSON has (in this order), with :attr:`Certificate.to_dict`.
REQUIRED_KEYS = (
    "controller",
    "assumptions",
    "state_order",
    "equilibrium",
    "S",
    "rho",
    "solve_time_s",
    "solver",
    "status",
)

_MODEL = (
    "equations (1)-(2) of Xu, Guo, Lee on flat ground (phi = 0), no drive/rolling resistance, no "
    "push; exact trigonometric dynamics with rigorous Taylor-remainder enclosures of sin/cos "
    "(the mass-matrix determinant multiplied through)"
)


#: The largest certificate JSON file read [bytes] (one is a few kB).
MAX_CERTIFICATE_BYTES = 1024 * 1024


def check_certificate_data(
    data,
    *,
    source: str = "certificate JSON",
    require_positive: bool = True,
    required: tuple = REQUIRED_KEYS,
) -> dict:
    """``data`` if it is a certificate's JSON dict that can be drawn and used, else a
    CertificateError naming ``source`` and the field: the ``required`` keys (default
    :data:`REQUIRED_KEYS`; a map overlay needs only ``controller``, ``S`` and ``rho``);
    ``controller`` a known name (:data:`CONTROLLERS`); ``state_order`` (if given) 2 or 4 names;
    ``equilibrium`` (if given) that many finite numbers; ``S`` a finite, symmetric,
    positive-definite n×n matrix, n = 2 or 4; ``rho`` finite and > 0 (>= 0 with
    ``require_positive=False``: a certificate that certified nothing has rho = 0, and is never
    drawn as certified)."""

    def fail(message: str):
        raise CertificateError(f"{source}: {message}")

    if not isinstance(data, dict):
        fail(f"must be a JSON object, got {type(data).__name__}")
    missing = [k for k in required if k not in data]
    if missing:
        fail(f"lacks keys {missing}")
    if data["controller"] not in CONTROLLERS:
        fail(f"controller must be one of {', '.join(CONTROLLERS)}, got {data['controller']!r}")
    order = data.get("state_order")
    if order is not None and not (isinstance(order, list) and len(order) in (2, 4)):
        fail(f"state_order must be a list of 2 or 4 state names, got {order!r}"[:200])
    try:
        n = len(order) if order is not None else len(data["S"])
    except TypeError:  # S is a number, or null
        n = 0
    if n not in (2, 4):
        fail(f"S must be a 2x2 or 4x4 matrix, got {str(data['S'])[:80]}")

    def array(key, shape):
        try:
            value = np.asarray(data[key], dtype=float)
        except (TypeError, ValueError):
            fail(f"{key} must be numbers, got {data[key]!r}"[:200])
        if value.shape != shape:
            fail(f"{key} must have shape {shape} (state_order has {n} states), got {value.shape}")
        if not np.all(np.isfinite(value)):
            fail(f"{key} must be finite, got {value.tolist()}")
        return value

    if data.get("equilibrium") is not None:
        array("equilibrium", (n,))
    S = array("S", (n, n))
    if not np.allclose(S, S.T, rtol=1e-9, atol=1e-12 * max(1.0, float(np.abs(S).max()))):
        fail("S must be symmetric")
    if not float(np.linalg.eigvalsh(S).min()) > 0:
        fail("S must be positive definite (the level sets of V = x^T S x are ellipsoids)")
    rho = data["rho"]
    if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not math.isfinite(rho):
        fail(f"rho must be a finite number, got {rho!r}")
    if require_positive and not rho > 0:
        fail(f"rho must be > 0 (a certified level; 0 means nothing was certified), got {rho!r}")
    if not rho >= 0:
        fail(f"rho must be >= 0, got {rho!r}")
    return data


def load_certificate_data(path) -> dict:
    """The JSON dict of a certificate file (``roa_<controller>.json``, as ``roa --out`` writes)
    that can be overlaid on a map: :func:`check_certificate_data` with rho > 0."""
    path = Path(path)
    try:
        if path.stat().st_size > MAX_CERTIFICATE_BYTES:
            raise CertificateError(
                f"certificate {path}: larger than {MAX_CERTIFICATE_BYTES} bytes: not a certificate"
            )
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise CertificateError(f"cannot read certificate {path}: {err.strerror or err}") from None
    except UnicodeDecodeError:
        raise CertificateError(f"cannot read certificate {path}: not UTF-8 text") from None
    except json.JSONDecodeError as err:
        raise CertificateError(
            f"cannot read certificate {path}: not JSON (line {err.lineno}: {err.msg}): truncated?"
        ) from None
    return check_certificate_data(
        data, source=f"certificate {path}", required=("controller", "S", "rho")
    )


# ---------------------------------------------------------------------------------------------
# the certificate
# ---------------------------------------------------------------------------------------------
@dataclass
class Certificate:
    """A certified region of attraction {(x − x*)ᵀS(x − x*) ≤ rho} and how it was obtained.

    Attributes
    ----------
    controller : str
        Name (``lqr``, ``linear_k``, ``linear_2k``, ``flc``, ``flc_lqr``, ``locked_wheel``).
    assumptions : dict
        ``sampling`` ("continuous"), ``torque_limit`` (N·m or None), ``model`` (text), plus
        ``slope_rad``, ``polynomial_degree``, ``method``.
    state_order : list of str
        ["x", "xdot", "theta", "thetadot"] (["theta", "thetadot"] for the 2-state reduction).
    equilibrium : ndarray (n,)
    S : ndarray (n, n)
    rho : float
        Certified level (0 when nothing could be certified).
    solve_time_s : float
        Wall time of the whole search (bisection, all SOS programs) [s].
    solver : str
    status : str
        The solver's result at the accepted level, or why nothing was certified.
    controller_parameters : dict
        The law (type, gains, ranges, ...): enough to rebuild it (:func:`law_from_parameters`).
    details : dict
        rho_sos, rho_torque, rho_box, rho_ray (ray-sampled upper bound), limited_by, theta_max
        (largest |θ| in the set [rad]), theta0_pure_tilt (largest θ₀ of a state [0, 0, θ₀, 0] in the
        set [rad]), decay_rate (certified γ in V̇ ≤ −γV [1/s]), lyapunov (how S was chosen), solves,
        eps.
    """

    controller: str
    assumptions: dict
    state_order: list
    equilibrium: np.ndarray
    S: np.ndarray
    rho: float
    solve_time_s: float
    solver: str
    status: str
    controller_parameters: dict = field(default_factory=dict)
    details: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ evaluation
    def value(self, states) -> np.ndarray:
        """V = (x − x*)ᵀS(x − x*) for states (n,) or (N, n)."""
        d = np.atleast_2d(np.asarray(states, dtype=float)) - self.equilibrium
        v = np.einsum("ni,ij,nj->n", d, self.S, d)
        return v if np.ndim(states) == 2 else float(v[0])

    def contains(self, states) -> np.ndarray:
        """V ≤ rho, elementwise."""
        return self.value(states) <= self.rho

    @property
    def half_widths(self) -> np.ndarray:
        """max |x_i − x*_i| over the ellipsoid: sqrt(rho (S⁻¹)_ii) (units of each state)."""
        return np.sqrt(max(self.rho, 0.0) * np.diag(np.linalg.inv(self.S)))

    def law(self):
        """The control law this certificate is about (a :mod:`twmr_drake.analysis.roa.loop` law)."""
        return law_from_parameters(self.controller_parameters)

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict:
        """JSON-ready dict: :data:`REQUIRED_KEYS` first, then controller_parameters and details."""
        return {
            "controller": self.controller,
            "assumptions": dict(self.assumptions),
            "state_order": list(self.state_order),
            "equilibrium": [float(v) for v in self.equilibrium],
            "S": np.asarray(self.S, dtype=float).tolist(),
            "rho": float(self.rho),
            "solve_time_s": float(self.solve_time_s),
            "solver": self.solver,
            "status": self.status,
            "controller_parameters": self.controller_parameters,
            "details": self.details,
        }

    def to_json(self, **kwargs) -> str:
        return json.dumps(jsonable(self.to_dict()), **({"indent": 2} | kwargs))

    @classmethod
    def from_dict(cls, data: dict, *, source: str = "certificate JSON") -> Certificate:
        """A certificate from its JSON dict, checked by :func:`check_certificate_data` (rho may be
        0: nothing certified)."""
        check_certificate_data(data, source=source, require_positive=False)
        return cls(
            controller=data["controller"],
            assumptions=dict(data["assumptions"]),
            state_order=list(data["state_order"]),
            equilibrium=np.asarray(data["equilibrium"], float),
            S=np.asarray(data["S"], float),
            rho=float(data["rho"]),
            solve_time_s=float(data["solve_time_s"]),
            solver=str(data["solver"]),
            status=str(data["status"]),
            controller_parameters=dict(data.get("controller_parameters", {})),
            details=dict(data.get("details", {})),
        )

    def save(self, directory: str) -> str:
        """Write ``<directory>/roa_<controller>.json``; returns the path."""
        os.makedirs(directory, exist_ok=True)
        path = os.path.join(directory, f"roa_{self.controller}.json")
        files.write_text(path, self.to_json() + "\n")
        return path

    def summary(self) -> str:
        """A few human-readable lines."""
        d = self.details
        hw = self.half_widths
        lines = [
            f"controller {self.controller}: certified rho = {self.rho:.4g} for V = x^T S x "
            f"({self.assumptions.get('sampling')} loop, torque limit "
            f"{self.assumptions.get('torque_limit')})",
            f"  limited by {d.get('limited_by')}; rho_sos = {_fmt(d.get('rho_sos'))}, rho_torque = "
            f"{_fmt(d.get('rho_torque'))}, rho_box = {_fmt(d.get('rho_box'))}, ray-sampled V-dot "
            "level = "
            f"{_fmt(d.get('rho_ray'))}",
            "  half-widths of the set: "
            + ", ".join(f"{n} {v:.4g}" for n, v in zip(self.state_order, hw))
            + (
                f"; pure tilt [0, 0, theta0, 0] up to theta0 = {d['theta0_pure_tilt']:.4g} rad"
                if d.get("theta0_pure_tilt") is not None
                else ""
            ),
            f"  solver {self.solver} ({self.status}), {d.get('solves')} SOS programs, "
            f"{self.solve_time_s:.2f} s; "
            f"certified decay rate {_fmt(d.get('decay_rate'))} 1/s",
        ]
        return "\n".join(lines)


def _fmt(v):
    return "n/a" if v is None else (f"{v:.4g}" if isinstance(v, (int, float)) else str(v))


def law_from_parameters(parameters: dict):
    """Rebuild a law from :attr:`Certificate.controller_parameters`."""
    kind = parameters.get("type")
    if kind == "linear":
        return LinearLaw(parameters["gains"])
    if kind == "fuzzy":
        return FuzzyLaw(parameters["gains"], parameters["ranges"])
    if kind == "locked_wheel":
        return LockedWheelLaw(*parameters["gains"])
    if kind == "rule_base":
        return RuleBaseLaw(parameters["output_parameters"], parameters["ranges"])
    raise CertificateError(f"unknown controller_parameters type {kind!r}")


# ---------------------------------------------------------------------------------------------
# Lyapunov matrices
# ---------------------------------------------------------------------------------------------
def lyapunov_matrix(A_cl: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """S with A_clᵀS + S A_cl = −Q (Drake's RealContinuousLyapunovEquation); CertificateError if
    A_cl is not Hurwitz."""
    eig = np.linalg.eigvals(A_cl)
    if np.max(eig.real) >= 0:
        raise CertificateError(
            f"closed loop is not stable (eigenvalues {np.round(eig, 4).tolist()}): no quadratic V"
        )
    S = np.asarray(RealContinuousLyapunovEquation(np.asarray(A_cl, float), np.asarray(Q, float)))
    return 0.5 * (S + S.T)


def _lyapunov_for_gain(gain, params, q=PAPER_Q, r=PAPER_R):
    design = design_lqr(params)
    A, B = design.A, design.B
    A_cl = A - np.outer(B, gain)
    Qt = np.diag(q) + r * np.outer(gain, gain)
    return lyapunov_matrix(A_cl, Qt), A_cl, Qt


# ---------------------------------------------------------------------------------------------
# the polynomial closed loop
# ---------------------------------------------------------------------------------------------
def _twmr_loop(params: TwmrParams, S: np.ndarray, sigma: np.ndarray, law_fn) -> TrigPolynomialLoop:
    """D·V̇ of (1)–(2) (φ = 0) for u = law_fn(x), in scaled z (x = σ ⊙ z), split by trig feature.

    With b = m_p l cosθ − β (β = J_refl/r, 0 in the paper's model; see TwmrParams), Cramer's rule on
    (1)–(2) gives, with D = ac − b² = (ac − (m_p l)² − β²) + (m_p l)² sin²θ + 2β m_p l cosθ > 0,
        D ẍ = c m_p l sinθ θ̇² + (c/r − β)u − (m_p l)² g sinθcosθ + m_p l cosθ u + β m_p l g sinθ
        D θ̈ = a m_p l g sinθ − (a − β/r)u − (m_p l)² sinθcosθ θ̇² − (m_p l/r) cosθ u + β m_p l sinθ
        θ̇²
    and D V̇ = D(V₁ẋ + V₃θ̇) + V₂ Dẍ + V₄ Dθ̈ with V_i = ∂V/∂x_i.
    """
    prog = MathematicalProgram()
    z = prog.NewIndeterminates(4, "z")
    zv = Variables(z)
    X = [float(sigma[i]) * z[i] for i in range(4)]
    a, c, r, g = params.a, params.c, params.wheel_radius, params.gravity
    mpl = params.pendulum_mass * params.com_distance
    beta = mpl - float(params.b(0.0))  # J_refl / r
    grad = [2.0 * sum(float(S[i, j]) * X[j] for j in range(4)) for i in range(4)]
    u = law_fn(X)
    A = grad[0] * X[1] + grad[2] * X[3]
    Bx, Bt = grad[1], grad[3]
    w2 = X[3] * X[3]
    D0 = a * c - mpl * mpl - beta * beta
    p0 = D0 * A + (c / r - beta) * u * Bx - (a - beta / r) * u * Bt
    feats = {
        "sin": c * mpl * w2 * Bx + beta * mpl * g * Bx + a * mpl * g * Bt + beta * mpl * w2 * Bt,
        "sincos": -mpl * mpl * g * Bx - mpl * mpl * w2 * Bt,
        "cos": mpl * u * Bx - (mpl / r) * u * Bt + 2.0 * beta * mpl * A,
        "sin2": mpl * mpl * A,
    }
    V = sum(float(S[i, j]) * X[i] * X[j] for i in range(4) for j in range(4))
    Sinv = np.linalg.inv(S)
    return TrigPolynomialLoop(
        z=z,
        theta_index=2,
        theta_scale=float(sigma[2]),
        p0=Polynomial(p0, zv),
        features={k: Polynomial(v, zv) for k, v in feats.items()},
        V=Polynomial(V, zv),
        theta_sq_per_level=float(Sinv[2, 2]),
        d_max=lambda th: (
            D0 + mpl * mpl * math.sin(min(th, math.pi / 2)) ** 2 + 2.0 * abs(beta) * mpl
        ),
    )


def _assumptions(torque_limit, degree, extra=None) -> dict:
    out = {
        "sampling": "continuous",
        "torque_limit": None if torque_limit is None else float(torque_limit),
        "model": _MODEL,
        "slope_rad": 0.0,
        "polynomial_degree": int(degree),
        "method": "SOS (S-procedure) on D*Vdot, bisection on rho, CSDP/Clarabel via Drake "
        "MathematicalProgram",
    }
    if extra:
        out.update(extra)
    return out


def _check_torque_limit(torque_limit):
    if torque_limit is None:
        return None
    u = float(torque_limit)
    if not math.isfinite(u) or u <= 0:
        raise CertificateError(
            f"torque limit must be positive and finite (N*m), got {torque_limit!r}"
        )
    return u


def _search(
    name,
    law,
    S,
    params,
    *,
    degree,
    rho_torque,
    lyapunov,
    rho_box=None,
    torque_limit=None,
    solver: str = "csdp",
    eps: float = 0.01,
    rel_tol: float = 0.01,
    theta_cap=math.pi / 2,
    ray_directions=4000,
):
    """Common driver: ray-sampled upper bound, caps, bisection, Certificate.

    ``rho_torque(u_max)`` is the torque cap on the level (None for none) for the checked
    ``torque_limit`` u_max (None without one).
    """
    t0 = time.perf_counter()
    torque_limit = _check_torque_limit(torque_limit)
    rho_torque = rho_torque(torque_limit)
    Sinv = np.linalg.inv(S)
    rho_cap = theta_cap**2 / Sinv[2, 2]  # keep |θ| ≤ θ_cap (the model's upright half-plane)
    caps = {"theta": rho_cap}
    if rho_torque is not None:
        caps["torque"] = rho_torque
    if rho_box is not None:
        caps["box"] = rho_box
    rho_limit = min(caps.values())
    rho_ray = ray_level(
        S, law, params=params, rho_max=rho_limit, n_directions=ray_directions, torque_limit=None
    )
    rho_hi = min(rho_ray, rho_limit)
    sigma = np.sqrt(rho_hi * np.diag(Sinv))
    loops = [(cons, _twmr_loop(params, S, sigma, fn)) for cons, fn in law.pieces()]
    search = LevelSearch(pieces=loops, degree=degree, eps=eps, solver=solver)
    res = search.maximize(rho_hi, rel_tol=rel_tol)
    rho = res["rho"]
    if res["capped"] and rho_ray >= rho_limit:
        limited_by = min(caps, key=caps.get)
    elif res["capped"]:
        limited_by = "ray-sampled V-dot level (SOS feasible there)"
    else:
        limited_by = "sos"
    theta_max = math.sqrt(rho * Sinv[2, 2])
    Shat = np.diag(sigma) @ S @ np.diag(sigma)
    d_max = loops[0][1].d_max(theta_max)
    decay = (
        eps * search.margin / (d_max * float(np.linalg.eigvalsh(Shat).max())) if rho > 0 else 0.0
    )
    elapsed = time.perf_counter() - t0
    details = {
        "rho_sos": rho if limited_by == "sos" else None,
        "rho_torque": rho_torque,
        "rho_box": rho_box,
        "rho_theta_cap": rho_cap,
        "rho_ray": rho_ray,
        "limited_by": limited_by,
        "theta_max": theta_max,
        "theta0_pure_tilt": math.sqrt(rho / S[2, 2]),
        "decay_rate": decay,
        "lyapunov": lyapunov,
        "solves": res["solves"],
        "pieces": len(loops),
        "eps": eps,
        "margin": search.margin,
        "bisection_rel_tol": rel_tol,
        "sos_time_s": float(sum(e["time_s"] for e in search.log)),
    }
    solver_name = make_solver(solver).solver_id().name()
    return Certificate(
        controller=name,
        assumptions=_assumptions(torque_limit, degree),
        state_order=list(STATE_NAMES),
        equilibrium=np.zeros(4),
        S=np.asarray(S, float),
        rho=float(rho),
        solve_time_s=elapsed,
        solver=solver_name,
        status=res["status"],
        controller_parameters=law.to_dict(),
        details=details,
    )


# ---------------------------------------------------------------------------------------------
# public certify functions
# ---------------------------------------------------------------------------------------------
def certify_linear(
    gains,
    *,
    name: str = "linear",
    S=None,
    params: TwmrParams | None = None,
    degree: int = 6,
    lyapunov: str | None = None,
    **options,
) -> Certificate:
    """Certify u = −kᵀx (8) on the continuous exact loop.

    Parameters
    ----------
    gains : array_like (4,)
        k in the paper's convention u = −kᵀx.
    name : str
        Controller name recorded in the certificate.
    S : ndarray (4, 4), optional
        V = xᵀSx; default: the Lyapunov solution A_clᵀS + SA_cl = −(Q + kkᵀ), Q = diag(100, 0.1,
        900, 1).
    params : TwmrParams, optional
    torque_limit : float or None
        u_max [N·m]; the level is capped at u_max²/(kᵀS⁻¹k) so that |u| ≤ u_max on the set (then the
        saturated and unsaturated loops coincide there).
    degree : int
        SOS degree (6 or 8).
    solver : str
        csdp (default), clarabel or scs.
    eps : float
        Strictness relative to the linear margin.
    rel_tol : float
        Bisection tolerance on ρ (relative).

    Returns
    -------
    Certificate
    """
    params = params or TwmrParams()
    law = LinearLaw(gains)
    k = law.gains
    if S is None:
        S, _, _ = _lyapunov_for_gain(k, params)
        lyapunov = lyapunov or "A_cl^T S + S A_cl = -(Q + k k^T), Q = diag(100, 0.1, 900, 1)"
    S = np.asarray(S, dtype=float)

    def rho_torque(u_max):
        return None if u_max is None else u_max**2 / float(k @ np.linalg.solve(S, k))

    return _search(
        name,
        law,
        S,
        params,
        degree=degree,
        rho_torque=rho_torque,
        lyapunov=lyapunov or "given",
        **options,
    )


def certify_lqr(*, params: TwmrParams | None = None, **options) -> Certificate:
    """Certify the paper's LQR (Section V-A) with V = xᵀSx, S its Riccati solution (cost-to-go).

    Other parameters as :func:`certify_linear`.
    """
    params = params or TwmrParams()
    design = design_lqr(params)
    return certify_linear(
        design.K,
        name="lqr",
        S=design.S,
        params=params,
        lyapunov="LQR Riccati solution, Q = diag(100, 0.1, 900, 1), R = 1",
        **options,
    )


def _flc_rho_torque(law: FuzzyLaw, S, u_max) -> float | None:
    """Largest ρ with max over the ellipsoid of the (box-wise) bound Σ|k_j|m_j S(h_j/m_j) ≤
    u_max."""
    if u_max is None:
        return None
    d = np.diag(np.linalg.inv(S))
    if law.torque_bound(np.full(4, np.inf)) <= u_max:
        return None  # no cap
    lo, hi = 0.0, 1.0
    while law.torque_bound(np.sqrt(hi * d)) <= u_max:
        hi *= 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if law.torque_bound(np.sqrt(mid * d)) <= u_max else (lo, mid)
    return lo


def certify_flc(
    gains=EXPERIMENTAL_GAINS,
    ranges=PAPER_RANGES,
    *,
    name: str = "flc",
    S=None,
    params: TwmrParams | None = None,
    degree: int = 4,
    **options,
) -> Certificate:
    """Certify the T–S FLC (5)–(6) with vertex-matched outputs on the continuous exact loop.

    Inside the box |e_j| ≤ m_j the rule base equals the separable polynomial of NOTES.md on each of
    the 16 orthants; the odd symmetry of the closed loop (u(−e) = −u(e), dynamics odd) leaves 8
    orthant programs (e₁ ≥ 0), each with S-procedure multipliers for σ_j e_j ≥ 0.  The level is
    capped so the ellipsoid lies in the box (ρ ≤ min_j m_j²/(S⁻¹)_jj) and, with a torque limit, so
    that the bound Σ_j|k_j|m_j S(h_j/m_j) on |u| stays ≤ u_max.

    Parameters
    ----------
    gains : array_like (4,)
        The linear law the rule outputs are matched to (Section IV-B).
    ranges : array_like (4,)
        m [m, m/s, rad, rad/s].
    S : ndarray (4, 4), optional
        Common V = xᵀSx; default: Lyapunov solution of the linearization (gain 2k) with Q +
        (2k)(2k)ᵀ.
    Other parameters as :func:`certify_linear`.
    """
    params = params or TwmrParams()
    law = FuzzyLaw(gains, ranges)
    lyapunov = "given"
    if S is None:
        # Bryson-style weights on the rule base's own scales: Q = diag(1/m_j^2), R = 1/u_ref^2 with
        # u_ref = sum_j |k_j| m_j the largest rule output; S from the linearization (gain 2k)
        u_ref = float(np.sum(np.abs(law.gains) * law.ranges))
        S, _, _ = _lyapunov_for_gain(
            law.linear_gains, params, q=tuple(1.0 / law.ranges**2), r=1.0 / u_ref**2
        )
        lyapunov = (
            "A_cl^T S + S A_cl = -(diag(1/m_j^2) + (2k)(2k)^T/u_ref^2), A_cl with the FLC's "
            f"linearization gain 2k, u_ref = sum |k_j| m_j = {u_ref:.4g} N*m"
        )
    S = np.asarray(S, dtype=float)
    rho_box = float(np.min(law.ranges**2 / np.diag(np.linalg.inv(S))))
    cert = _search(
        name,
        law,
        S,
        params,
        degree=degree,
        rho_torque=lambda u_max: _flc_rho_torque(law, S, u_max),
        rho_box=rho_box,
        lyapunov=lyapunov,
        **options,
    )
    cert.assumptions["law_form"] = (
        "inside the box |e_j| <= m_j the rule base (6) equals, on each orthant, "
        "u = -sum_j k_j (2 e_j - sign_j e_j^2 / m_j) (vertex-matched outputs, NOTES.md); "
        "the set lies in the box"
    )
    return cert


# ---------------------------------------------------------------------------------------------
# the 2-state reduction
# ---------------------------------------------------------------------------------------------
def certify_locked_wheel(
    k3: float,
    k4: float,
    *,
    S=None,
    params: TwmrParams | None = None,
    degree: int = 6,
    solver: str = "csdp",
    eps: float = 0.01,
    rel_tol: float = 0.005,
    rho_hi: float | None = None,
) -> Certificate:
    """Certify the body alone with the wheel locked (ẋ ≡ 0): c θ̈ = m_p g l sinθ − u, u = −k₃θ − k₄θ̇.

    A test of the machinery on a 2-D system whose best level for the given V can be computed
    independently on a fine grid.  D = 1 here (no coupling); the single feature is sinθ.

    Parameters
    ----------
    k3, k4 : float
        Gains [N·m/rad, N·m·s/rad], paper convention (negative for a restoring law).
    S : ndarray (2, 2), optional
        Default: Lyapunov solution with Q = diag(900, 1) + kkᵀ.
    rho_hi : float, optional
        Upper end of the bisection (default: the ray-sampled V̇ level, searched up to |θ| ≤ π).
    Other parameters as :func:`certify_linear`.

    Returns
    -------
    Certificate
        state_order ["theta", "thetadot"], controller "locked_wheel".
    """
    params = params or TwmrParams()
    t0 = time.perf_counter()
    law = LockedWheelLaw(float(k3), float(k4))
    c = params.c
    mgl = params.pendulum_mass * params.gravity * params.com_distance
    A_cl = np.array([[0.0, 1.0], [(mgl + k3) / c, k4 / c]])
    lyap = "given"
    if S is None:
        k = np.array([k3, k4])
        S = lyapunov_matrix(A_cl, np.diag([900.0, 1.0]) + np.outer(k, k))
        lyap = "A_cl^T S + S A_cl = -(diag(900, 1) + k k^T)"
    S = np.asarray(S, dtype=float)
    Sinv = np.linalg.inv(S)
    if rho_hi is None:
        rho_hi = ray_level(
            S, law, params=params, rho_max=math.pi**2 / Sinv[0, 0], n_directions=2000, n_radii=2000
        )
    sigma = np.sqrt(rho_hi * np.diag(Sinv))
    prog = MathematicalProgram()
    z = prog.NewIndeterminates(2, "z")
    zv = Variables(z)
    X = [float(sigma[0]) * z[0], float(sigma[1]) * z[1]]
    grad = [2.0 * (S[i, 0] * X[0] + S[i, 1] * X[1]) for i in range(2)]
    u = -(k3 * X[0] + k4 * X[1])
    p0 = grad[0] * X[1] - grad[1] * u / c
    loop = TrigPolynomialLoop(
        z=z,
        theta_index=0,
        theta_scale=float(sigma[0]),
        p0=Polynomial(p0, zv),
        features={"sin": Polynomial((mgl / c) * grad[1], zv)},
        V=Polynomial(sum(S[i, j] * X[i] * X[j] for i in range(2) for j in range(2)), zv),
        theta_sq_per_level=float(Sinv[0, 0]),
        d_max=lambda th: 1.0,
    )
    search = LevelSearch(pieces=[((), loop)], degree=degree, eps=eps, solver=solver)
    res = search.maximize(rho_hi, rel_tol=rel_tol)
    rho = res["rho"]
    Shat = np.diag(sigma) @ S @ np.diag(sigma)
    decay = eps * search.margin / float(np.linalg.eigvalsh(Shat).max()) if rho > 0 else 0.0
    details = {
        "rho_sos": rho,
        "rho_ray": rho_hi,
        "limited_by": "ray-sampled level" if res["capped"] else "sos",
        "theta_max": math.sqrt(rho * Sinv[0, 0]),
        "decay_rate": decay,
        "lyapunov": lyap,
        "solves": res["solves"],
        "eps": eps,
        "margin": search.margin,
    }
    return Certificate(
        controller="locked_wheel",
        assumptions=_assumptions(
            None,
            degree,
            {
                "model": "equation (2) with the wheel locked (xdot = 0): c theta'' = m_p g l "
                "sin(theta) - u; "
                "exact sin with rigorous remainder enclosure"
            },
        ),
        state_order=["theta", "thetadot"],
        equilibrium=np.zeros(2),
        S=S,
        rho=float(rho),
        solve_time_s=time.perf_counter() - t0,
        solver=make_solver(solver).solver_id().name(),
        status=res["status"],
        controller_parameters=law.to_dict(),
        details=details,
    )


# ---------------------------------------------------------------------------------------------
# by name
# ---------------------------------------------------------------------------------------------
def certify(
    controller: str,
    *,
    torque_limit=None,
    params: TwmrParams | None = None,
    degree: int | None = None,
    solver: str = "csdp",
    rel_tol: float = 0.01,
) -> Certificate:
    """The certificate of a controller by CLI name (:data:`CONTROLLERS`).

    Parameters
    ----------
    controller : str
        lqr, linear_k, linear_2k, flc or flc_lqr.
    torque_limit : float or None
        u_max [N·m].
    params : TwmrParams, optional
    degree : int or None
        SOS degree; None: 6 for the linear laws, 4 for the FLC (see :func:`certify_flc`).
    solver : str
        csdp, clarabel or scs.
    rel_tol : float
        Bisection tolerance (relative).

    Raises
    ------
    KeyError
        For ``ftpc`` / ``smc`` (see :data:`UNAVAILABLE`) and unknown names.
    CertificateError
        For a bad torque limit, degree or solver (a ``ValueError``).
    """
    if controller in UNAVAILABLE:
        raise KeyError(f"{controller}: {UNAVAILABLE[controller]}")
    if controller not in CONTROLLERS:
        raise KeyError(
            f"unknown controller {controller!r}; choose one of {CONTROLLERS + tuple(UNAVAILABLE)}"
        )
    kw = dict(params=params, torque_limit=torque_limit, solver=solver, rel_tol=rel_tol)
    if degree is not None:
        kw["degree"] = int(degree)
    try:
        return _certify(controller, kw, params)
    except ValueError as err:  # e.g. the SOS layer's unknown solver or odd degree
        if isinstance(err, TwmrError):
            raise
        raise CertificateError(str(err)) from None


def _certify(controller: str, kw: dict, params) -> Certificate:
    config = controller_config(controller, params=params)
    if isinstance(config, Linear):
        if config.gains is None:
            return certify_lqr(**kw)
        return certify_linear(config.gains, name=controller, **kw)
    return certify_flc(config.gains, config.ranges, name=controller, **kw)


# ---------------------------------------------------------------------------------------------
# a given config (a searched rule base)
# ---------------------------------------------------------------------------------------------
#: Relative size of the triple coefficients below which a rule base counts as vertex-matched.
SEPARABLE_TOLERANCE = 1e-9


def certify_rule_base(
    output_parameters,
    ranges=PAPER_RANGES,
    *,
    name: str = "flc_rule_base",
    S=None,
    params: TwmrParams | None = None,
    degree: int = 8,
    **options,
) -> Certificate:
    """Certify the T–S FLC (5)–(6) with any output parameters n₁..n₈ on the continuous exact loop.

    On each orthant of the box |e_j| ≤ m_j the rule base is a polynomial of degree 6
    (:class:`~twmr_drake.analysis.roa.loop.RuleBaseLaw`), so D·V̇ has degree 7 and the SOS degree
    must be at least 8; as in :func:`certify_flc` the odd symmetry leaves 8 orthant programs, the
    level is capped so that the ellipsoid lies in the box and, with a torque limit, so that the
    bound of :meth:`RuleBaseLaw.torque_bound` on |u| stays ≤ u_max.  ``S`` defaults to the Lyapunov
    solution of the linearization with Bryson weights, as in :func:`certify_flc`.  Other parameters
    as :func:`certify_linear`.
    """
    params = params or TwmrParams()
    law = RuleBaseLaw(output_parameters, ranges)
    if int(degree) < 8:
        raise CertificateError(
            f"degree must be >= 8 for a general rule base (D*Vdot has degree 7), got {degree!r}"
        )
    lyapunov = "given"
    if S is None:
        u_ref = float(np.sum(np.abs(list(law.coefficients.values()))))
        S, _, _ = _lyapunov_for_gain(
            law.linear_gains, params, q=tuple(1.0 / law.ranges**2), r=1.0 / u_ref**2
        )
        lyapunov = (
            "A_cl^T S + S A_cl = -(diag(1/m_j^2) + k k^T/u_ref^2), k the rule base's "
            f"linearization gain, u_ref = sum |c_A| = {u_ref:.4g} N*m"
        )
    S = np.asarray(S, dtype=float)
    if np.any(np.linalg.eigvalsh(0.5 * (S + S.T)) <= 0):
        raise CertificateError(
            "S must be positive definite: the rule base's linearization (gains "
            f"{np.round(law.linear_gains, 4).tolist()}) is not stable, so no Lyapunov V exists"
        )
    rho_box = float(np.min(law.ranges**2 / np.diag(np.linalg.inv(S))))

    def rho_torque(u_max):
        d = np.diag(np.linalg.inv(S))
        # no torque cap when the bound holds on the whole box-limited set (the box binds first)
        if u_max is None or law.torque_bound(np.sqrt(rho_box * d)) <= u_max:
            return None
        lo, hi = 0.0, rho_box
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if law.torque_bound(np.sqrt(mid * d)) <= u_max else (lo, mid)
        return lo

    cert = _search(
        name,
        law,
        S,
        params,
        degree=int(degree),
        rho_torque=rho_torque,
        rho_box=rho_box,
        lyapunov=lyapunov,
        **options,
    )
    cert.assumptions["law_form"] = (
        "inside the box |e_j| <= m_j the rule base (6) equals, on each orthant, "
        "u = sum_A c_A prod_{j in A} (2 e_j/m_j - sign_j e_j^2/m_j^2) over the single and triple "
        "input subsets A (RuleBaseLaw); the set lies in the box"
    )
    cert.details["box_half_widths"] = law.ranges.tolist()
    return cert


def certify_config(config, *, name: str = "flc_synth", **options) -> Certificate:
    """The certificate of a controller config (:mod:`twmr_drake.control.configs`), not a name.

    A :class:`~twmr_drake.control.configs.Linear` goes to :func:`certify_lqr` or
    :func:`certify_linear`;
    a :class:`~twmr_drake.control.configs.Fuzzy` with vertex-matched outputs (no triple terms, see
    :class:`~twmr_drake.analysis.roa.loop.RuleBaseLaw`) to :func:`certify_flc` with its gains, any
    other to :func:`certify_rule_base`.  ``options`` as :func:`certify` (torque_limit, params,
    degree, solver, rel_tol).  CertificateError for another config type or bad options.
    """
    options = {k: v for k, v in options.items() if v is not None or k == "torque_limit"}
    try:
        if isinstance(config, Linear):
            if config.gains is None:
                return certify_lqr(**options)
            return certify_linear(config.gains, name=name, **options)
        if not isinstance(config, Fuzzy):
            raise CertificateError(
                f"controller config {type(config).__name__}: only Linear and Fuzzy configs have "
                "certificates"
            )
        if config.output_parameters is None:
            return certify_flc(config.gains, config.ranges, name=name, **options)
        law = RuleBaseLaw(config.output_parameters, config.ranges)
        scale = max(1e-12, float(np.sum(np.abs(list(law.coefficients.values())))))
        if law.triple_weight <= SEPARABLE_TOLERANCE * scale:
            gains = [-law.coefficients[(j,)] / law.ranges[j] for j in range(4)]  # c_j = -k_j m_j
            return certify_flc(gains, config.ranges, name=name, **options)
        return certify_rule_base(config.output_parameters, config.ranges, name=name, **options)
    except ValueError as err:
        if isinstance(err, TwmrError):
            raise
        raise CertificateError(str(err)) from None
