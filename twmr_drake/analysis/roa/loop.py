"""Control laws and the exact continuous closed loop, vectorized over many states.

The region-of-attraction certificates (:mod:`twmr_drake.analysis.roa.certificates`) are about the
continuous closed loop ẋ = f(x, u(x)) of the paper's model (1)–(2) on flat ground (φ = 0), without
resistance or push, state order [x, ẋ, θ, θ̇] (m, m/s, rad, rad/s), equilibrium at the origin.  This
module holds

* the control laws as small frozen dataclasses (:class:`LinearLaw` for u = −kᵀx, (8) of the paper,
  and :class:`FuzzyLaw` for the 16-rule T–S controller (5)–(6) with vertex-matched outputs of
  Section IV-B), each with the controller's own vectorized law as its float torque and a symbolic
  (per-orthant polynomial) form for the SOS certificates;
* the exact closed-loop derivative on float arrays (one call of
  :func:`twmr_drake.model.dynamics.accelerations` for all states at once), an RK4 integrator
  (:func:`integrate_closed_loop`; saturation and the optional hold are the sampled loop's rules,
  :mod:`twmr_drake.control.loop_rules`), sampling of ellipsoids, and the ray-sampled level where V̇
  first becomes non-negative.

Everything numeric here is vectorized over the leading axis (N states); nothing loops over samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from twmr_drake.control.controllers.linear import linear_law
from twmr_drake.control.loop_rules import SampledLoopRules, saturate
from twmr_drake.control.rulebase import RULE_LABELS, FuzzyRuleBase, rule_outputs
from twmr_drake.model import dynamics
from twmr_drake.model.paper import PAPER_RANGES
from twmr_drake.model.params import TwmrParams

__all__ = [
    "LinearLaw",
    "FuzzyLaw",
    "RuleBaseLaw",
    "LockedWheelLaw",
    "GROUND_CONTACT_ANGLE",
    "closed_loop_derivatives",
    "integrate_closed_loop",
    "SimulationSummary",
    "sample_ellipsoid",
    "ray_level",
]


#: |θ| [rad] at which the body reaches the ground: the certificate checks count a trajectory beyond
#: it as fallen (and freeze it).  Not a scenario's ``fall_angle_deg``, which ends a run earlier.
GROUND_CONTACT_ANGLE = math.pi / 2

#: The triple subsets of the four inputs: the odd products beyond the linear ones in a rule base.
_TRIPLES = ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3))


def _vector(value, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (4,) or not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{name} must be 4 finite numbers [x, xdot, theta, thetadot], got {value!r}"
        )
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class LinearLaw:
    """The linear state feedback u = −kᵀx [N·m] of (8), k in the paper's sign convention.

    Parameters
    ----------
    gains : array_like, shape (4,)
        k = [k₁ N·m/m, k₂ N·m·s/m, k₃ N·m/rad, k₄ N·m·s/rad] (negative numbers in the paper).
    """

    gains: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "gains", _vector(self.gains, "gains"))

    @property
    def linear_gains(self) -> np.ndarray:
        """The gain of the linearization at the origin (k itself)."""
        return np.array(self.gains)

    def torque(self, states: np.ndarray) -> np.ndarray:
        """u [N·m] for float states of shape (N, 4): the controller's law (``linear_law``)."""
        return linear_law(self.gains, np.moveaxis(np.asarray(states, dtype=float), -1, 0))

    def pieces(self):
        """One polynomial piece valid everywhere: [((), u(x))] as (sign constraints, law)."""
        return [((), lambda x: -sum(float(self.gains[j]) * x[j] for j in range(4)))]

    def to_dict(self) -> dict:
        return {"type": "linear", "gains": self.gains.tolist(), "law": "u = -k . x"}


@dataclass(frozen=True)
class FuzzyLaw:
    """The T–S fuzzy controller (5)–(6) with outputs vertex-matched to gains k (Section IV-B).

    Inside the box |e_j| ≤ m_j its output is the separable polynomial (NOTES.md) u = −Σ_j k_j m_j
    S(e_j/m_j), S(z) = 2z − z|z|, i.e. on the orthant with signs σ_j of e_j u = −Σ_j k_j (2e_j − σ_j
    e_j²/m_j): quadratic, with gain 2k at the origin.  :meth:`torque` evaluates the rule base itself
    (:class:`twmr_drake.control.rulebase.FuzzyRuleBase`), not this identity.

    Parameters
    ----------
    gains : array_like, shape (4,)
        The linear law k the rule outputs are matched to.
    ranges : array_like, shape (4,)
        m = [m₁ m, m₂ m/s, m₃ rad, m₄ rad/s].
    """

    gains: np.ndarray
    ranges: np.ndarray = field(default=PAPER_RANGES)

    def __post_init__(self):
        object.__setattr__(self, "gains", _vector(self.gains, "gains"))
        m = _vector(self.ranges, "ranges")
        if np.any(m <= 0):
            raise ValueError(f"ranges must be > 0, got {m.tolist()}")
        object.__setattr__(self, "ranges", m)
        object.__setattr__(self, "_rule_base", FuzzyRuleBase.from_gains(self.gains, m))

    @property
    def rule_base(self) -> FuzzyRuleBase:
        """The 16-rule base with n = output_parameters(k, m)."""
        return self._rule_base

    @property
    def linear_gains(self) -> np.ndarray:
        """The gain of the linearization at the origin: 2k (S′(0) = 2)."""
        return 2.0 * np.array(self.gains)

    def torque(self, states: np.ndarray) -> np.ndarray:
        """u_flc [N·m] of the rule base (6) for float states (N, 4) (e = x: regulation to 0)."""
        return self._rule_base.torque(np.asarray(states, dtype=float))

    def separable_torque(self, states: np.ndarray) -> np.ndarray:
        """The separable identity −Σ_j k_j m_j S(e_j/m_j) (NOTES.md), for checks."""
        z = np.asarray(states, dtype=float) / self.ranges
        s = np.where(np.abs(z) <= 1.0, 2.0 * z - z * np.abs(z), np.sign(z))
        return -(s * self.ranges) @ self.gains

    def torque_bound(self, half_widths) -> float:
        """max |u_flc| over the box |e_j| ≤ half_widths_j [N·m]: Σ_j |k_j| m_j S(min(h_j/m_j,
        1))."""
        z = np.minimum(np.asarray(half_widths, dtype=float) / self.ranges, 1.0)
        return float(np.sum(np.abs(self.gains) * self.ranges * (2.0 * z - z * z)))

    def pieces(self):
        """The 8 orthant polynomials with e₁ ≥ 0 (the other 8 follow by the odd symmetry u(−e) =
        −u(e)).

        Returns a list of (constraints, law): constraints is a tuple of (sign σ_j, index j) meaning
        σ_j e_j ≥ 0; law(x) gives u = −Σ_j k_j (2x_j − σ_j x_j²/m_j) for symbolic x.
        """
        out = []
        k = [float(v) for v in self.gains]
        m = [float(v) for v in self.ranges]
        for bits in range(8):
            signs = (1, 1 if bits & 1 else -1, 1 if bits & 2 else -1, 1 if bits & 4 else -1)

            def law(x, signs=signs):
                return -sum(k[j] * (2.0 * x[j] - signs[j] * x[j] * x[j] / m[j]) for j in range(4))

            out.append((tuple((signs[j], j) for j in range(4)), law))
        return out

    def to_dict(self) -> dict:
        return {
            "type": "fuzzy",
            "gains": self.gains.tolist(),
            "ranges": self.ranges.tolist(),
            "output_parameters": self._rule_base.output_parameters.tolist(),
            "law": "16-rule T-S weighted average (6), vertex-matched outputs (Section IV-B)",
        }


@dataclass(frozen=True)
class RuleBaseLaw:
    """The T–S fuzzy controller (5)–(6) with any output parameters n₁..n₈ (a searched rule base).

    With μ_P(e_j) = (1 + s_j)/2, μ_N = (1 − s_j)/2 and s_j = S(e_j/m_j), S(z) = 2z − z|z| on
    |z| ≤ 1 (the S-shaped membership (5)), the weighted average (6) (Σμ = 1) expands into
    u = Σ_A c_A Π_{j∈A} s_j over the subsets A of the four inputs, c_A = mean_i τ_i Π_{j∈A} σ_ij
    (σ_ij the labels of Table I).  The skew symmetry τ_{17−i} = −τ_i leaves the four single and the
    four triple subsets: on each orthant of the box |e_j| ≤ m_j the law is a polynomial of degree 6
    (degree 2 for vertex-matched outputs, whose triple coefficients vanish: :class:`FuzzyLaw`).
    :meth:`torque` evaluates the rule base itself.

    Parameters
    ----------
    output_parameters : array_like, shape (8,)
        n₁..n₈ [N·m].
    ranges : array_like, shape (4,)
        m = [m₁ m, m₂ m/s, m₃ rad, m₄ rad/s].
    """

    output_parameters: np.ndarray
    ranges: np.ndarray = field(default=PAPER_RANGES)

    def __post_init__(self):
        m = _vector(self.ranges, "ranges")
        if np.any(m <= 0):
            raise ValueError(f"ranges must be > 0, got {m.tolist()}")
        rb = FuzzyRuleBase(np.asarray(self.output_parameters, dtype=float), m)
        object.__setattr__(self, "ranges", m)
        object.__setattr__(self, "output_parameters", np.array(rb.output_parameters))
        object.__setattr__(self, "_rule_base", rb)
        tau = rule_outputs(rb.output_parameters)
        subsets = [(j,) for j in range(4)] + [a for a in _TRIPLES]
        coef = {a: float(np.mean(tau * np.prod(RULE_LABELS[:, list(a)], axis=1))) for a in subsets}
        object.__setattr__(self, "coefficients", coef)

    @property
    def rule_base(self) -> FuzzyRuleBase:
        return self._rule_base

    @property
    def linear_gains(self) -> np.ndarray:
        """The gain of the linearization at the origin (u = −kᵀx): k_j = −2c_j/m_j."""
        return np.array([-2.0 * self.coefficients[(j,)] / self.ranges[j] for j in range(4)])

    @property
    def triple_weight(self) -> float:
        """Σ|c_A| over the triple subsets [N·m]: 0 for a vertex-matched rule base."""
        return float(sum(abs(self.coefficients[a]) for a in _TRIPLES))

    def torque(self, states: np.ndarray) -> np.ndarray:
        """u_flc [N·m] of the rule base (6) for float states (N, 4) (e = x: regulation to 0)."""
        return self._rule_base.torque(np.asarray(states, dtype=float))

    def polynomial_torque(self, states: np.ndarray) -> np.ndarray:
        """The expansion Σ_A c_A Π s_j (class docstring), for checks."""
        z = np.asarray(states, dtype=float) / self.ranges
        s = np.where(np.abs(z) <= 1.0, 2.0 * z - z * np.abs(z), np.sign(z))
        return sum(c * np.prod(s[..., list(a)], axis=-1) for a, c in self.coefficients.items())

    def torque_bound(self, half_widths) -> float:
        """A bound on |u_flc| over the box |e_j| ≤ half_widths_j [N·m]: Σ_A |c_A| Π S(min(h_j/m_j,
        1)) (each |s_j| ≤ S(h_j/m_j))."""
        z = np.minimum(np.asarray(half_widths, dtype=float) / self.ranges, 1.0)
        s = 2.0 * z - z * z
        return float(sum(abs(c) * np.prod(s[list(a)]) for a, c in self.coefficients.items()))

    def pieces(self):
        """The 8 orthant polynomials with e₁ ≥ 0 (u is odd: the other 8 follow by symmetry), as
        (constraints, law) like :meth:`FuzzyLaw.pieces`."""
        m = [float(v) for v in self.ranges]
        coef = dict(self.coefficients)
        out = []
        for bits in range(8):
            signs = (1, 1 if bits & 1 else -1, 1 if bits & 2 else -1, 1 if bits & 4 else -1)

            def law(x, signs=signs):
                s = [2.0 * x[j] / m[j] - signs[j] * x[j] * x[j] / (m[j] * m[j]) for j in range(4)]
                total = 0.0
                for a, c in coef.items():
                    term = c
                    for j in a:
                        term = term * s[j]
                    total = total + term
                return total

            out.append((tuple((signs[j], j) for j in range(4)), law))
        return out

    def to_dict(self) -> dict:
        return {
            "type": "rule_base",
            "output_parameters": self.output_parameters.tolist(),
            "ranges": self.ranges.tolist(),
            "linear_gains": self.linear_gains.tolist(),
            "law": "16-rule T-S weighted average (6), output parameters n1..n8 as given",
        }


@dataclass(frozen=True)
class LockedWheelLaw:
    """A 2-state reduction: the body alone with the wheel locked to the ground (ẋ ≡ 0).

    Equation (2) with ẍ = 0 gives c θ̈ = m_p g l sinθ − u, and u = −k₃θ − k₄θ̇ [N·m]; state
    [θ rad, θ̇ rad/s].  Used to test the SOS machinery against an independently computed level.
    """

    k3: float
    k4: float

    @property
    def linear_gains(self) -> np.ndarray:
        return np.array([self.k3, self.k4])

    def torque(self, states: np.ndarray) -> np.ndarray:
        st = np.asarray(states, dtype=float)
        return -(self.k3 * st[..., 0] + self.k4 * st[..., 1])

    def to_dict(self) -> dict:
        return {
            "type": "locked_wheel",
            "gains": [self.k3, self.k4],
            "law": "u = -k3 theta - k4 thetadot",
        }


def closed_loop_derivatives(
    states: np.ndarray,
    law,
    params: TwmrParams | None = None,
    torque_limit=None,
    torque: np.ndarray | None = None,
) -> np.ndarray:
    """ẋ of the exact continuous closed loop (1)–(2), φ = 0, for float states (N, 4) (or (N, 2)).

    Parameters
    ----------
    states : ndarray, shape (N, 4)
        [x, ẋ, θ, θ̇]; for a :class:`LockedWheelLaw`, shape (N, 2) [θ, θ̇].
    law : LinearLaw, FuzzyLaw or LockedWheelLaw
    params : TwmrParams, optional
    torque_limit : float or None
        Saturation |u| ≤ torque_limit [N·m] (None: none).
    torque : ndarray (N,), optional
        A held torque (zero-order hold) instead of law(states).
    """
    params = params or TwmrParams()
    st = np.asarray(states, dtype=float)
    u = saturate(law.torque(st), torque_limit) if torque is None else torque
    if isinstance(law, LockedWheelLaw):
        mgl = params.pendulum_mass * params.gravity * params.com_distance
        return np.stack([st[:, 1], (mgl * np.sin(st[:, 0]) - u) / params.c], axis=-1)
    xdd, tdd = dynamics.accelerations(params, st[:, 1], st[:, 2], st[:, 3], u)
    return np.stack([st[:, 1], xdd, st[:, 3], tdd], axis=-1)


@dataclass
class SimulationSummary:
    """Per-sample results of :func:`integrate_closed_loop` (arrays of shape (N,)).

    Attributes
    ----------
    v0, v_final : V at t = 0 and at the end.
    v_max : max_t V(t).
    max_step_increase : max_k V(t_{k+1}) − V(t_k) (≤ 0 for a decreasing V).
    max_envelope_ratio : max_t V(t) / (V(0) e^{−γt}) for the decay rate γ passed in.
    max_abs_torque : max_t |u(t)| [N·m].
    fallen : |θ| exceeded :data:`GROUND_CONTACT_ANGLE` at some time (the state is then frozen;
        never for the locked-wheel reduction).
    final_states : (N, n) states at the end.
    """

    v0: np.ndarray
    v_final: np.ndarray
    v_max: np.ndarray
    max_step_increase: np.ndarray
    max_envelope_ratio: np.ndarray
    max_abs_torque: np.ndarray
    fallen: np.ndarray
    final_states: np.ndarray
    dt: float
    duration: float
    zoh_period: float | None


def integrate_closed_loop(
    states0,
    law,
    S,
    *,
    params: TwmrParams | None = None,
    torque_limit=None,
    dt: float = 1e-3,
    duration: float = 10.0,
    zoh_period: float | None = None,
    decay_rate: float = 0.0,
    equilibrium=None,
) -> SimulationSummary:
    """Integrate the exact closed loop from many states at once (classic RK4, fixed step).

    Parameters
    ----------
    states0 : ndarray, shape (N, n)
        Initial states (n = 4, or 2 for :class:`LockedWheelLaw`).
    law : LinearLaw, FuzzyLaw or LockedWheelLaw
    S : ndarray, shape (n, n)
        V(x) = (x − x*)ᵀS(x − x*) is tracked along every trajectory.
    params : TwmrParams, optional
    torque_limit : float or None
        Saturation [N·m].
    dt, duration : float
        RK4 step and horizon [s].
    zoh_period : float or None
        None: the continuous loop u = u(x(t)).  A period T_s [s] (a multiple of dt): u is computed
        at t_k = k T_s and held (the sampled loop's hold, :class:`SampledLoopRules`; the paper's
        100 Hz loop, for information).
    decay_rate : float
        γ [1/s] for the envelope ratio V(t)/(V(0)e^{−γt}).
    equilibrium : array_like, optional
        x* (zeros by default).
    """
    params = params or TwmrParams()
    x = np.array(states0, dtype=float)
    n = x.shape[1]
    S = np.asarray(S, dtype=float)
    xe = np.zeros(n) if equilibrium is None else np.asarray(equilibrium, dtype=float)
    steps = int(round(duration / dt))
    hold_every = None
    if zoh_period is not None:
        rules = SampledLoopRules(period=zoh_period, torque_limit=torque_limit)
        hold_every = rules.steps_per_period(dt)
    theta_col = 0 if n == 2 else 2
    # the locked-wheel reduction is only a mathematical test system and is never frozen
    ground = math.inf if isinstance(law, LockedWheelLaw) else GROUND_CONTACT_ANGLE

    def value(s):
        d = s - xe
        return np.einsum("ni,ij,nj->n", d, S, d)

    v0 = value(x)
    v_prev = v0.copy()
    v_max = v0.copy()
    max_inc = np.full(len(x), -np.inf)
    env = np.ones(len(x))
    safe_v0 = np.where(v0 > 0, v0, 1.0)
    down = np.zeros(len(x), dtype=bool)
    max_u = np.zeros(len(x))
    held = None
    for k in range(steps):
        if hold_every is not None and k % hold_every == 0:  # a sample t_k: a new command, held
            held = rules.saturate(law.torque(x))
        u0 = held if held is not None else saturate(law.torque(x), torque_limit)
        max_u = np.maximum(max_u, np.abs(u0))
        k1 = closed_loop_derivatives(x, law, params, torque_limit, torque=u0)
        k2 = closed_loop_derivatives(x + 0.5 * dt * k1, law, params, torque_limit, torque=held)
        k3 = closed_loop_derivatives(x + 0.5 * dt * k2, law, params, torque_limit, torque=held)
        k4 = closed_loop_derivatives(x + dt * k3, law, params, torque_limit, torque=held)
        step = (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        step[down] = 0.0
        x = x + step
        down |= np.abs(x[:, theta_col]) > ground
        v = value(x)
        max_inc = np.maximum(max_inc, v - v_prev)
        v_max = np.maximum(v_max, v)
        env = np.maximum(env, v / (safe_v0 * math.exp(-decay_rate * (k + 1) * dt)))
        v_prev = v
    return SimulationSummary(
        v0=v0,
        v_final=v_prev,
        v_max=v_max,
        max_step_increase=max_inc,
        max_envelope_ratio=env,
        max_abs_torque=max_u,
        fallen=down,
        final_states=x,
        dt=float(dt),
        duration=float(duration),
        zoh_period=zoh_period,
    )


def sample_ellipsoid(
    S, rho: float, n: int, rng: np.random.Generator, radius=(0.0, 1.0), equilibrium=None
) -> np.ndarray:
    """States with (x − x*)ᵀS(x − x*) ≤ rho: uniform in the ellipsoid, or in a shell of it.

    Parameters
    ----------
    S : ndarray (n, n), positive definite.
    rho : float
        Level (> 0).
    n : int
        Number of samples.
    rng : numpy Generator
    radius : (float, float)
        Normalized radius range r = sqrt(V/ρ): (0, 1) is uniform in the whole ellipsoid, (0.95, 1.0)
        a shell next to its boundary (uniform in volume within the shell).
    """
    S = np.asarray(S, dtype=float)
    dim = S.shape[0]
    L = np.linalg.cholesky(S)  # S = L Lᵀ, V = |Lᵀ(x − x*)|²
    d = rng.standard_normal((n, dim))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    lo, hi = radius
    r = (lo**dim + rng.random(n) * (hi**dim - lo**dim)) ** (1.0 / dim)  # uniform in volume
    y = d * (r * math.sqrt(rho))[:, None]
    x = np.linalg.solve(L.T, y.T).T
    if equilibrium is not None:
        x = x + np.asarray(equilibrium, dtype=float)
    return x


def ray_level(
    S,
    law,
    *,
    params: TwmrParams | None = None,
    rho_max: float,
    n_directions: int = 4000,
    n_radii: int = 400,
    rng: np.random.Generator | None = None,
    torque_limit=None,
    min_radius: float = 1e-3,
) -> float:
    """The level where V̇ first becomes ≥ 0 along sampled rays of the exact closed loop.

    Along n_directions rays from the origin (uniform on the ellipsoid's surface), V̇ of the exact
    dynamics is evaluated on n_radii levels up to rho_max; the result is the smallest V at which
    some ray has V̇ ≥ 0 (rho_max if none).  No certificate with this V can exceed it (up to
    sampling): it is the upper end of the bisection and the tightness reference.
    """
    rng = rng or np.random.default_rng(0)
    S = np.asarray(S, dtype=float)
    dim = S.shape[0]
    L = np.linalg.cholesky(S)
    d = rng.standard_normal((n_directions, dim))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    base = np.linalg.solve(L.T, d.T).T  # V(base) = 1
    radii = np.linspace(min_radius, 1.0, n_radii) * math.sqrt(rho_max)
    pts = (radii[:, None, None] * base[None, :, :]).reshape(-1, dim)
    f = closed_loop_derivatives(pts, law, params, torque_limit)
    vdot = 2.0 * np.einsum("ni,ij,nj->n", pts, S, f).reshape(n_radii, n_directions)
    bad = vdot >= 0.0
    if not bad.any():
        return float(rho_max)
    first = np.argmax(bad, axis=0)
    hit = bad.any(axis=0)
    return float(np.min(radii[first[hit]]) ** 2)
