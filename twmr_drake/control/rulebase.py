"""Takagi–Sugeno fuzzy rule base of Section IV (Xu, Guo, Lee).

Four error inputs (Table I)::

    e1 = x - x_r        [m]
    e2 = xdot - v_r     [m/s]
    e3 = theta - theta_r [rad]
    e4 = thetadot       [rad/s]

each with two fuzzy sets, P (the S-shaped membership (5), MATLAB ``smf(e, [-m, m])``) and
N = 1 - P (MATLAB ``zmf``).  Sixteen rules with product AND (Fig. 5) and constant outputs
τ_i [N·m] (Table I, with the skew symmetry τ_{17-i} = -τ_i) are aggregated by the weighted average
(6), evaluated here *with* its denominator Σμ (which equals 1 only mathematically).

The eight output parameters n_1..n_8 come from a linear law u = -kᵀe by the vertex rule of
Section IV-B: n_i = -Σ_j k_j s_ij m_j, s_ij = ±1 the label of input j in rule i
(:func:`output_parameters`, which also explains the 0.011 between its values and the paper's).

Every function is scalar-generic: ``float``, ``AutoDiffXd`` and ``symbolic.Expression`` (pass the
error vector as a list / object array of length 4; a symbolic result is a single ``if_then_else``
expression), and vectorized over float arrays of shape (N, 4) (no Python loop over samples).
There is one implementation of the math (:func:`_firing_strengths`, :func:`_weighted_average`);
the float (4,) call goes through the same numpy code, except :meth:`FuzzyRuleBase.torque` (the
controller's hot path), which evaluates one float error vector with Python floats
(:meth:`FuzzyRuleBase.torque_float`, tested equal to :func:`fuzzy_torque`).

The equivalent gains of Fig. 18 are computed by evaluating the rule base; the printed (16)–(17)
have a slip (the factor Σ n_i must be the signed sum of the rule outputs whose label for e_j is P).

The separable identity: with output parameters from the vertex rule (:func:`output_parameters`),
the 16-rule FLC collapses exactly (to rounding) into a sum of one-dimensional curves,

    u_flc(e) = −Σ_j k_j m_j S(e_j/m_j),    S(z) = 2z − z|z| for |z| ≤ 1, sign(z) beyond,

so its gain is 2k at the origin, exactly k at |e_j| = m_j, and falls off beyond (the curves of
Fig. 18).  A general rule base (arbitrary n_i) does not collapse this way: the identity is a test
oracle and the basis of the region-of-attraction certificates, not the implementation.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

import numpy as np
from pydrake.autodiffutils import AutoDiffXd

from twmr_drake.model.scalar import is_array, where

__all__ = [
    "RULE_LABELS",
    "s_membership",
    "z_membership",
    "rule_outputs",
    "output_parameters",
    "firing_strengths",
    "fuzzy_torque",
    "equivalent_gains",
    "equivalent_gain_curves",
    "FuzzyRuleBase",
]

#: Table I: rows are rules 1..16, columns e1 (x - x_r), e2 (ẋ - v_r), e3 (θ - θ_r), e4 (θ̇);
#: +1 for P, -1 for N.
RULE_LABELS = np.array(
    [
        [+1, +1, +1, +1],  # 1  PPPP  τ1 = n1
        [+1, -1, +1, +1],  # 2  PNPP  τ2 = n2
        [-1, +1, +1, +1],  # 3  NPPP  τ3 = n3
        [-1, -1, +1, +1],  # 4  NNPP  τ4 = n4
        [+1, +1, +1, -1],  # 5  PPPN  τ5 = n5
        [+1, -1, +1, -1],  # 6  PNPN  τ6 = n6
        [-1, +1, +1, -1],  # 7  NPPN  τ7 = n7
        [-1, -1, +1, -1],  # 8  NNPN  τ8 = n8
        [+1, +1, -1, +1],  # 9  PPNP  τ9 = -n8
        [+1, -1, -1, +1],  # 10 PNNP  τ10 = -n7
        [-1, +1, -1, +1],  # 11 NPNP  τ11 = -n6
        [-1, -1, -1, +1],  # 12 NNNP  τ12 = -n5
        [+1, +1, -1, -1],  # 13 PPNN  τ13 = -n4
        [+1, -1, -1, -1],  # 14 PNNN  τ14 = -n3
        [-1, +1, -1, -1],  # 15 NPNN  τ15 = -n2
        [-1, -1, -1, -1],  # 16 NNNN  τ16 = -n1
    ],
    dtype=int,
)
RULE_LABELS.setflags(write=False)

N_INPUTS = 4  # e1 … e4 (Table I), 16 = 2⁴ rules
N_PARAMETERS = 8  # n_1 … n_8; rules 9–16 are their negatives

# Gather indices for the 16-rule product: the membership table F[..., j, c] holds μ_N(e_j) at
# c = 0 and μ_P(e_j) at c = 1, so F.reshape(..., 8)[..., _GATHER] is (..., 16, 4) = μ_{A_j^i}(e_j).
# Flattened over (j, c): index 2j + c into F.reshape(..., 8).
_GATHER = 2 * np.arange(N_INPUTS) + (RULE_LABELS > 0).astype(np.intp)  # (16, 4)


# ---------------------------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------------------------
def _float_vector(value, size: int, name: str) -> np.ndarray:
    """Finite float vector of the given length, else ValueError naming ``name`` and the value."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be {size} finite numbers, got {value!r}") from exc
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {arr.shape}: {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {value!r}")
    return arr


def _validate_ranges(ranges) -> np.ndarray:
    m = _float_vector(ranges, N_INPUTS, "ranges")
    if np.any(m <= 0.0):
        raise ValueError(f"ranges must be > 0 (m1 m, m2 m/s, m3 rad, m4 rad/s), got {ranges!r}")
    return m


def _validate_parameters(parameters) -> np.ndarray:
    return _float_vector(parameters, N_PARAMETERS, "output_parameters")


def _validate_errors(errors) -> np.ndarray:
    """Float array (4,) / (N, 4), or object array (4,) / (N, 4) of AutoDiffXd / Expression."""
    try:
        arr = np.asarray(errors)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"errors must have shape (4,) or (N, 4), got {errors!r}") from exc
    if arr.dtype != object:
        if arr.dtype.kind not in "biuf":
            raise ValueError(f"errors must be numeric, AutoDiffXd or Expression, got {errors!r}")
        arr = arr.astype(float, copy=False)
        if np.isnan(arr).any():
            raise ValueError(f"errors must not contain NaN, got {errors!r}")
    if not (arr.shape == (N_INPUTS,) or (arr.ndim == 2 and arr.shape[1] == N_INPUTS)):
        raise ValueError(
            f"errors must have shape (4,) or (N, 4), got shape {arr.shape}: {errors!r}"
        )
    return arr


# ---------------------------------------------------------------------------------------------
# membership functions (5)
# ---------------------------------------------------------------------------------------------
def _const_like(c: float, e):
    """Constant ``c`` of the scalar type of ``e`` (AutoDiffXd keeps its derivative size)."""
    if isinstance(e, AutoDiffXd):
        return AutoDiffXd(c, np.zeros(e.derivatives().size))
    return c


def _smf(e, m):
    """Equation (5) without argument checks (``m`` already validated, > 0)."""
    z = e / m  # dimensionless
    zp, zm = 1.0 + z, 1.0 - z
    lower = 0.5 * (zp * zp)  # = 2((e + m)/2m)^2,     -m <= e <= 0
    upper = 1.0 - 0.5 * (zm * zm)  # = 1 - 2((m - e)/2m)^2, 0 <= e <= m
    return where(
        e < -m,
        _const_like(0.0, e),
        where(e <= 0.0, lower, where(e <= m, upper, _const_like(1.0, e))),
    )


def _smf_float(e: float, m: float) -> float:
    """:func:`_smf` for one Python float (no dispatch): the controller's hot path."""
    if e <= -m:
        return 0.0
    if e >= m:
        return 1.0
    if e <= 0.0:
        z = 1.0 + e / m
        return 0.5 * z * z
    z = 1.0 - e / m
    return 1.0 - 0.5 * z * z


def _object_guard(e):
    """Silence floating-point flags for numpy ufuncs over object arrays (AutoDiffXd, Expression).

    numpy reports the FP status after an object loop; Drake's C++ scalar code can leave a stale
    'invalid' flag there (seen under pytest), which is meaningless for these scalar types.  Float
    arrays keep numpy's normal error reporting.
    """
    return (
        np.errstate(all="ignore") if isinstance(e, np.ndarray) and e.dtype == object else _NO_GUARD
    )


_NO_GUARD = contextlib.nullcontext()


def _smf_object(e: np.ndarray, m) -> np.ndarray:
    """:func:`_smf` elementwise over an object array (AutoDiffXd, Expression), ``m`` broadcast.

    (``np.frompyfunc`` is avoided: it reports stale floating-point flags as RuntimeWarnings.)
    """
    m_b = np.broadcast_to(m, e.shape)
    out = np.empty(e.shape, dtype=object)
    for idx in np.ndindex(e.shape):
        out[idx] = _smf(e[idx], float(m_b[idx]))
    return out


def _check_range(m):
    if is_array(m) or isinstance(m, (int, float, np.floating, np.integer)):
        m_arr = np.asarray(m, dtype=float)
        if np.all(np.isfinite(m_arr)) and np.all(m_arr > 0.0):
            return m_arr if m_arr.ndim else float(m_arr)
    raise ValueError(f"range m must be finite and > 0, got {m!r}")


def s_membership(e, m):
    """Membership μ_P of the P set, equation (5): MATLAB ``smf(e, [-m, m])``.

    ``e``: float, AutoDiffXd, Expression or float array, in the unit of the input (m, m/s, rad or
    rad/s); ``m`` > 0 in the same unit (an array broadcasts against ``e``).  Returns, of the type of
    ``e``, 0 for e < -m, 2((e + m)/2m)² for -m <= e <= 0, 1 - 2((m - e)/2m)² for 0 <= e <= m, 1
    for e > m: C¹, with μ_P(-m) = 0, μ_P(0) = 0.5, μ_P(m) = 1 (an Expression gives one nested
    ``if_then_else``).  ValueError if ``m`` is not finite and positive, or a float ``e`` is NaN
    (the comparisons of (5) would otherwise map NaN silently to 1); ``±inf`` saturates.
    """
    m = _check_range(m)
    if isinstance(e, np.ndarray) and not is_array(e):
        return _smf_object(e, m)
    if isinstance(e, (float, int, np.ndarray, np.floating, np.integer)) and np.isnan(e).any():
        raise ValueError(f"s_membership: e must not be NaN, got {e!r}")
    return _smf(e, m)


def z_membership(e, m):
    """Membership μ_N = 1 - μ_P of the N set (Section IV-A; MATLAB ``zmf(e, [-m, m])``).

    Parameters and return as :func:`s_membership`.
    """
    mu_p = s_membership(e, m)
    with _object_guard(mu_p):
        return 1.0 - mu_p


# ---------------------------------------------------------------------------------------------
# rule base: Table I, product AND (Fig. 5), weighted average (6)
# ---------------------------------------------------------------------------------------------
def rule_outputs(output_parameters) -> np.ndarray:
    """The 16 rule torques τ_i [N·m] of Table I from n_1..n_8.

    τ_i = n_i for i = 1..8 and τ_{17-i} = -τ_i (the skew symmetry of Section IV-B), i.e.
    τ9 = -n8, ..., τ16 = -n1; shape (16,).  ValueError unless 8 finite numbers are given.
    """
    n = _validate_parameters(output_parameters)
    return np.concatenate((n, -n[::-1]))


def output_parameters(gains, ranges) -> np.ndarray:
    """FLC output parameters n_1..n_8 [N·m] by the vertex rule of Section IV-B.

    At the vertex of rule i (e_j = s_ij m_j, one rule fully fired) the rule output equals the
    linear law (8), u = -kᵀe, so n_i = -Σ_j k_j s_ij m_j; e.g. n_1 = -k₁m₁ - k₂m₂ - k₃m₃ - k₄m₄.

    With k = [-10, -0.5, -35, -1.5], m = [0.5, 0.35, π/6, 0.2] the result is
    n = [23.801, 23.451, 13.801, 13.451, 23.201, 22.851, 13.201, 12.851], all 0.011 above the
    paper's printed [23.79, 23.44, 13.79, 13.44, 23.19, 22.84, 13.19, 12.84], because the paper
    evidently used m₃ = 0.5233 (30° with π ≈ 3.14).

    ``gains``: k = [k1 N·m/m, k2 N·m·s/m, k3 N·m/rad, k4 N·m·s/rad] in the convention u = -kᵀe,
    as the paper prints them (negative numbers); ``ranges``: m = [m1 m, m2 m/s, m3 rad, m4 rad/s],
    all > 0 (ValueError otherwise, as for gains that are not 4 finite numbers).  Shape (8,).
    """
    k = _float_vector(gains, N_INPUTS, "gains")
    m = _validate_ranges(ranges)
    return -(RULE_LABELS[:N_PARAMETERS] * m) @ k


def _firing_strengths(errors: np.ndarray, m: np.ndarray) -> np.ndarray:
    """μ_{R^i}, product AND (Fig. 5), for validated errors (..., 4) -> (..., 16)."""
    mu_p = _smf(errors, m) if is_array(errors) else _smf_object(errors, m)
    with _object_guard(errors):
        # (..., 8): [μ_N(e1), μ_P(e1), μ_N(e2), μ_P(e2), ...]
        table = np.stack((1.0 - mu_p, mu_p), axis=-1).reshape(mu_p.shape[:-1] + (2 * N_INPUTS,))
        return table[..., _GATHER].prod(axis=-1)


def _weighted_average(errors: np.ndarray, torques: np.ndarray, m: np.ndarray):
    """u_flc [N·m] = Σ μ_i τ_i / Σ μ_i (first form of (6)) for validated inputs."""
    w = _firing_strengths(errors, m)
    with _object_guard(errors):
        u = (w @ torques) / w.sum(axis=-1)  # N·m; Σμ is 1 only mathematically
    if errors.ndim == 1:
        return float(u) if is_array(errors) else u
    return u


def firing_strengths(errors, ranges) -> np.ndarray:
    """Firing strengths μ_{R^1}..μ_{R^16} with product AND (Fig. 5), shape (16,) or (N, 16), of
    errors and ranges as in :func:`fuzzy_torque`; their sum is 1 mathematically (the symmetry noted
    under (6))."""
    return _firing_strengths(_validate_errors(errors), _validate_ranges(ranges))


def fuzzy_torque(errors, output_parameters, ranges):
    """FLC output u_flc [N·m], the weighted average (6) with its denominator Σμ.

    ``errors`` [e1 m, e2 m/s, e3 rad, e4 rad/s]: shape (4,) of float gives a float; a list /
    object array of AutoDiffXd or Expression that type; float (N, 4) an array (N,) (vectorized).
    ``output_parameters``: n_1..n_8 [N·m] (:func:`output_parameters`); ``ranges``: m = [m1 m, m2
    m/s, m3 rad, m4 rad/s], all > 0.  ValueError for errors not of shape (4,) or (N, 4),
    non-numeric or (float) with NaN, or invalid parameters or ranges; infinite float errors are
    allowed (the memberships saturate).
    """
    e = _validate_errors(errors)
    return _weighted_average(e, rule_outputs(output_parameters), _validate_ranges(ranges))


# ---------------------------------------------------------------------------------------------
# equivalent gains (Fig. 18)
# ---------------------------------------------------------------------------------------------
def _validate_axis(axis) -> int:
    if isinstance(axis, (bool, np.bool_)) or not isinstance(axis, (int, np.integer)):
        raise ValueError(f"axis must be an int in 0..3 (0 is e1), got {axis!r}")
    if not 0 <= axis < N_INPUTS:
        raise ValueError(f"axis must be in 0..3 (0 is e1), got {axis!r}")
    return int(axis)


def _equivalent_gains(e: np.ndarray, axis: int, torques: np.ndarray, m: np.ndarray) -> np.ndarray:
    flat = e.ravel()
    errors = np.zeros((flat.size, N_INPUTS))
    errors[:, axis] = flat  # other errors zero
    u = _weighted_average(errors, torques, m)  # N·m
    k = np.empty_like(flat)
    nonzero = flat != 0.0
    k[nonzero] = -u[nonzero] / flat[nonzero]
    if not np.all(nonzero):
        # limit e -> 0: k_j(0) = -∂u/∂e_j at e = 0, by AutoDiffXd through the same rule base
        seed = np.array([AutoDiffXd(0.0, [1.0 if j == axis else 0.0]) for j in range(N_INPUTS)])
        k[~nonzero] = -_weighted_average(seed, torques, m).derivatives()[0]
    return k.reshape(e.shape)


def equivalent_gains(errors_along_axis, axis, output_parameters, ranges):
    """Equivalent feedback gain k_j(e) of Fig. 18 along one error axis.

    With the other three errors zero, k_j(e) = -u_flc(e ê_j) / e (the paper's convention
    u = -k(e)ᵀe, (7)); at e = 0 the limit, -∂u_flc/∂e_j (by AutoDiffXd), which is 2k_j for
    vertex-matched output parameters.  Computed by evaluating the rule base, not the printed
    (16)–(17), whose factor Σ n_i is a slip (it is the signed sum of the rule outputs whose label
    for e_j is P; for j = 1: n1 + n2 + n5 + n6 - n3 - n4 - n7 - n8).

    ``errors_along_axis``: float(s) e_j in the unit of that input; ``axis``: the 0-based index
    j - 1 (0: e1 … 3: e4).  Returns k_j(e) in N·m per unit of e_j, of the shape of
    ``errors_along_axis``.  ValueError for a bad axis, non-float or NaN errors, or invalid
    rule-base arguments (as :func:`fuzzy_torque`).
    """
    axis = _validate_axis(axis)
    try:
        e = np.asarray(errors_along_axis, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"errors_along_axis must be float values, got {errors_along_axis!r}"
        ) from exc
    if np.isnan(e).any():
        raise ValueError(f"errors_along_axis must not contain NaN, got {errors_along_axis!r}")
    k = _equivalent_gains(e, axis, rule_outputs(output_parameters), _validate_ranges(ranges))
    return float(k) if k.ndim == 0 else k


def equivalent_gain_curves(output_parameters, ranges, num: int = 201, extent: float = 1.0):
    """All four curves of Fig. 18: ``(errors, gains)``, each (4, num), row j the ``num`` (>= 2)
    samples of e_{j+1} on [-extent·m_j, extent·m_j] (``extent`` > 0) and k_{j+1}(e) there (N·m per
    unit of e_{j+1})."""
    if isinstance(num, (bool, np.bool_)) or not isinstance(num, (int, np.integer)) or num < 2:
        raise ValueError(f"num must be an int >= 2, got {num!r}")
    if not (
        isinstance(extent, (int, float, np.floating, np.integer))
        and np.isfinite(extent)
        and extent > 0
    ):
        raise ValueError(f"extent must be finite and > 0, got {extent!r}")
    torques = rule_outputs(output_parameters)
    m = _validate_ranges(ranges)
    errors = np.linspace(-extent, extent, int(num))[None, :] * m[:, None]
    gains = np.stack([_equivalent_gains(errors[j], j, torques, m) for j in range(N_INPUTS)])
    return errors, gains


# ---------------------------------------------------------------------------------------------
# a validated, precomputed rule base (for the Drake controller)
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FuzzyRuleBase:
    """Validated rule base: n_1..n_8 [N·m] and ranges m [m, m/s, rad, rad/s].

    The arrays are stored read-only; ``rule_torques`` (16,) is precomputed, so :meth:`torque` only
    validates the error vector's shape before evaluating (6).  A rule base with 16 free rule
    outputs (:meth:`from_rule_outputs`: τ_1..τ_16 of Table I, without the skew symmetry) passes
    ``output_parameters=None`` and ``rule_torques``; its ``output_parameters`` are then n_i = τ_i
    when the outputs happen to be skew-symmetric (τ_{17-i} = -τ_i), else None.
    """

    output_parameters: np.ndarray | None
    ranges: np.ndarray
    rule_torques: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        m = _validate_ranges(self.ranges).copy()
        if self.output_parameters is None:
            if self.rule_torques is None:
                raise ValueError("FuzzyRuleBase: give output_parameters (8) or rule_torques (16)")
            tau = _float_vector(self.rule_torques, 2 * N_PARAMETERS, "rule_outputs").copy()
            half = tau[:N_PARAMETERS]
            n = half.copy() if np.all(tau[N_PARAMETERS:] == -half[::-1]) else None
        else:
            if self.rule_torques is not None:
                raise ValueError("FuzzyRuleBase: give output_parameters or rule_torques, not both")
            n = _validate_parameters(self.output_parameters).copy()
            tau = rule_outputs(n)
        for arr in (n, m, tau):
            if arr is not None:
                arr.setflags(write=False)
        object.__setattr__(self, "output_parameters", n)
        object.__setattr__(self, "ranges", m)
        object.__setattr__(self, "rule_torques", tau)
        object.__setattr__(self, "_tau", tuple(float(v) for v in tau))
        object.__setattr__(self, "_m", tuple(float(v) for v in m))

    @classmethod
    def from_rule_outputs(cls, torques, ranges) -> FuzzyRuleBase:
        """Rule base with the 16 rule outputs τ_1..τ_16 [N·m] of Table I given directly."""
        return cls(None, ranges, torques)

    @classmethod
    def from_gains(cls, gains, ranges) -> FuzzyRuleBase:
        """Rule base with vertex-matched outputs n = :func:`output_parameters` (gains, ranges)."""
        return cls(output_parameters(gains, ranges), ranges)

    def torque(self, errors):
        """u_flc [N·m] for errors (4,) or (N, 4); see :func:`fuzzy_torque`."""
        if (
            type(errors) is np.ndarray
            and errors.dtype == np.float64
            and errors.shape == (N_INPUTS,)
        ):
            return self.torque_float(errors[0], errors[1], errors[2], errors[3])
        return _weighted_average(_validate_errors(errors), self.rule_torques, self.ranges)

    def torque_float(self, e1: float, e2: float, e3: float, e4: float) -> float:
        """u_flc [N·m] for one float error vector: the controller's 100 Hz hot path.

        The same (5)–(6) as :func:`fuzzy_torque` (a test checks them equal), evaluated with Python
        floats and factorized along Table I's order: rules 4a+b+1 (a, b = 0..3) have the (e3, e4)
        labels of pair a and the (e1, e2) labels of pair b, pairs ordered PP, PN, NP, NN, so the 16
        firing strengths are the outer product of two 4-vectors (16 products instead of 48).

        Written out (no loop, no tuples) for speed; the memberships are :func:`_smf_float` and the
        sums keep their order (num starts at 0.0 and adds the rows a = 0..3), so the value is the
        same to the last bit as the looped version (``tests/test_controller_fast_paths.py`` keeps
        that version as a reference).
        """
        if e1 != e1 or e2 != e2 or e3 != e3 or e4 != e4:
            raise ValueError(f"errors must not contain NaN, got {[e1, e2, e3, e4]!r}")
        m1, m2, m3, m4 = self._m
        smf = _smf_float  # μ_P(e_j) of (5)
        p1 = smf(e1, m1)
        p2 = smf(e2, m2)
        p3 = smf(e3, m3)
        p4 = smf(e4, m4)
        q1 = 1.0 - p1
        q2 = 1.0 - p2
        q3 = 1.0 - p3
        q4 = 1.0 - p4
        a0 = p1 * p2  # (e1, e2) labels PP, PN, NP, NN
        a1 = p1 * q2
        a2 = q1 * p2
        a3 = q1 * q2
        (t0, t1, t2, t3, t4, t5, t6, t7, t8, t9, t10, t11, t12, t13, t14, t15) = self._tau
        num = 0.0 + p3 * p4 * (t0 * a0 + t1 * a1 + t2 * a2 + t3 * a3)  # (e3, e4) = PP: rules 1-4
        num = num + p3 * q4 * (t4 * a0 + t5 * a1 + t6 * a2 + t7 * a3)  # PN: rules 5-8
        num = num + q3 * p4 * (t8 * a0 + t9 * a1 + t10 * a2 + t11 * a3)  # NP: rules 9-12
        num = num + q3 * q4 * (t12 * a0 + t13 * a1 + t14 * a2 + t15 * a3)  # NN: rules 13-16
        den = (p1 + q1) * (p2 + q2) * (p3 + q3) * (p4 + q4)  # Σμ of (6), = 1 up to rounding
        return num / den

    def equivalent_gains(self, errors_along_axis, axis):
        """k_j(e) along ``axis`` (0-based); see :func:`equivalent_gains`."""
        axis = _validate_axis(axis)
        e = np.asarray(errors_along_axis, dtype=float)
        k = _equivalent_gains(e, axis, self.rule_torques, self.ranges)
        return float(k) if k.ndim == 0 else k
