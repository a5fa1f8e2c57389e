"""Reference trajectories of the wheels: equations (3), (4) and (15) of the paper.

The reference of the state ``x = [x, ẋ, θ, θ̇]`` is ``r = [x_r, v_r, θ_r, 0]`` (Section III-B):

* ``v_r(t)``, equation (3): a trapezoidal velocity profile, a linear ramp up to ``v_m`` during
  ``(0, t₁)``, the cruise ``v_m`` during ``[t₁, t₂]``, a linear ramp down during ``[t₂, t₃]`` and 0
  for ``t ≥ t₃`` (the paper defines (3) up to ``t_s``; it stays 0 afterwards, and it is 0 for
  ``t ≤ 0``).
* ``x_r``, equation (4): the sampled integral of (3), ``x_r(t + T_s) = x_r(t) + v_r(t) T_s`` while
  ``x_r(t) < x_d`` and ``x_d`` afterwards, from ``x_r(0) = 0``.
* ``x_{r,n}``, equation (15) (Section V-B): the modified reference that restarts from the measured
  wheel position ``x₁`` whenever the robot is ahead of it, so that the robot is never asked to move
  backwards.
* ``θ_r``: the pendulum reference angle, a constant (0 on a flat surface, the equilibrium ``θ_e`` of
  (11) on a slope).

With the defaults of Fig. 3 (t₁ = 1 s, t₂ = 15 s, t₃ = 16 s, v_m = 0.1 m/s) the area under (3) is
``v_m (t₂ + t₃ − t₁)/2 = 1.5 m = x_d``, so ``x_r`` reaches ``x_d`` at ``t₃ = 16 s`` exactly, when
``v_r`` has just come back to 0.

Timing convention
-----------------
All systems here update periodically every ``T_s`` with offset 0, at ``t_k = k T_s``.  Drake applies
simultaneous discrete updates against the *pre-update* values: a controller updating at ``t_k``
reads the reference's state that was held during ``[t_{k−1}, t_k)``.  So that such a controller uses
exactly ``r(t_k)``:

* the initial (default-context) state, held before the first update, is ``r(t₀) = r(0)``;
* the update at ``t_k`` computes and stores the reference of the **next** sample, ``r(t_{k+1})``;
* hence the value held during ``[t_k, t_{k+1})`` is ``r(t_{k+1})``, and whatever samples the
  reference at ``t_{k+1}`` *before* the updates at ``t_{k+1}`` — another system's periodic discrete
  update, a ``ZeroOrderHold``, a periodic publish such as
  ``LogVectorOutput(..., publish_period=T_s)`` — gets exactly ``r(t_{k+1})``.

:func:`held_reference_time` maps a reading time to the sample time the value belongs to:
``ceil(t / T_s) T_s`` (for ``t ≥ 0``).  In Drake terms, after ``Simulator.AdvanceTo(t)`` with
``t > 0`` the context holds the value for ``held_reference_time(t)`` (the update at a sample time
``t`` itself is processed at the start of the next step); a log with ``publish_period = T_s`` has
``r(t_k)`` at its sample ``t_k``.  (Drake's ``AdvanceTo(0)`` processes the updates at 0, after which
the context holds ``r(t₁)``.)

For equation (15) the update at ``t_k`` reads the "position" input at ``t_k`` (``x₁(t_k)``: the
plant's state at ``t_k``, or the pre-update value of a sampled estimator) and its own state
``x_{r,n}(t_k)``, and stores ``x_{r,n}(t_{k+1})`` together with ``v_r(t_{k+1})``.

The output port is a state output port (``DeclareStateOutputPort``), so the only Python callback
is the periodic update (one per ``T_s``).  For T == float that callback is a closure with what it
needs bound as locals (:meth:`_ReferenceSystem._make_float_update`): the same steps (4) / (15) on
the same floats, without the scalar-type plumbing (``tests/test_controller_fast_paths.py`` compares
it with the AutoDiffXd system bit for bit).

Floating point: the sum of 1600 increments ``v_r T_s`` of Fig. 3 is ``1.5 − 5·10⁻¹⁴`` m in double
precision, not 1.5, and (4) read literally would then never switch to ``x_d``.  The comparisons
"``≥ x_d``" of (4) and (15) are therefore made with the tolerance :data:`SETPOINT_TOLERANCE`
(1 nm, far below the encoder's 7.6 µm resolution): ``x ≥ x_d − SETPOINT_TOLERANCE``.
"""

import copy
import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from twmr_drake.model import scalar
from twmr_drake.model.paper import CONTROLLER_PERIOD
from twmr_drake.model.params import validate_finite

__all__ = [
    "SETPOINT_TOLERANCE",
    "REFERENCE_NAMES",
    "TrajectoryParams",
    "reference_velocity",
    "reference_position_step",
    "modified_reference_position_step",
    "reference_positions",
    "modified_reference_positions",
    "sample_times",
    "held_reference_time",
    "planned_distance",
    "arrival_time",
    "constant_reference_vector",
    "ReferenceTrajectory",
    "ReferenceTrajectory_",
    "ModifiedReferenceTrajectory",
    "ModifiedReferenceTrajectory_",
]

#: Tolerance [m] of the comparisons with the setpoint in (4) and (15) (absorbs the sum's round-off).
SETPOINT_TOLERANCE = 1e-9

#: Order of the reference vector on every "reference" output port: [x_r, v_r, θ_r, 0].
REFERENCE_NAMES = ("x_r", "v_r", "theta_r", "thetadot_r")


@dataclass
class TrajectoryParams:
    """Parameters of the reference trajectory (3)–(4), defaults from Fig. 3 of the paper.

    The paper's motion is forward: ``v_m > 0`` and ``x_d > 0`` are required.  The times must satisfy
    ``0 < t₁ ≤ t₂ ≤ t₃ ≤ t_s`` and every value must be finite; ``T_s > 0``.  A bad value raises
    ``ValueError`` naming the field(s) and the value(s).  Validation runs in ``__post_init__`` and
    again in :meth:`validate` (which the systems call, since YAML loading sets fields one by one).
    """

    ramp_up_end: float = 1.0  # t₁ [s], end of the velocity ramp up
    cruise_end: float = 15.0  # t₂ [s], end of the cruise at v_m
    ramp_down_end: float = 16.0  # t₃ [s], end of the ramp down; v_r = 0 afterwards
    stop_time: float = 20.0  # t_s [s], end of the planned motion, the horizon of Fig. 3
    max_velocity: float = 0.1  # v_m [m/s], cruise velocity
    setpoint: float = 1.5  # x_d [m], desired wheel position
    period: float = CONTROLLER_PERIOD  # T_s [s], sampling time of (4), (15) and of the systems

    def __post_init__(self):
        self.validate()

    def validate(self) -> "TrajectoryParams":
        """Check every field (converting it to float); return self, or raise ValueError."""
        owner = "TrajectoryParams"
        for f in dataclasses.fields(self):
            setattr(self, f.name, validate_finite(owner, f.name, getattr(self, f.name)))
        for name in ("ramp_up_end", "max_velocity", "setpoint", "period"):
            value = getattr(self, name)
            if not value > 0.0:
                raise ValueError(f"{owner}.{name} must be positive, got {value!r}")
        order = ("ramp_up_end", "cruise_end", "ramp_down_end", "stop_time")
        for a, b in zip(order[:-1], order[1:]):
            va, vb = getattr(self, a), getattr(self, b)
            if not va <= vb:
                raise ValueError(
                    f"{owner} requires 0 < ramp_up_end <= cruise_end <= ramp_down_end "
                    f"<= stop_time: {a} = {va!r} > {b} = {vb!r}"
                )
        return self

    def replace(self, **changes) -> "TrajectoryParams":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @property
    def n_samples(self) -> int:
        """Number of samples ``t_k = k T_s`` in ``[0, t_s]`` (both ends included)."""
        return int(math.floor(self.stop_time / self.period + 1e-9)) + 1


def _params(params) -> TrajectoryParams:
    if params is None:
        return TrajectoryParams()
    if not isinstance(params, TrajectoryParams):
        raise TypeError(f"params must be a TrajectoryParams, got {type(params).__name__}")
    return params


def _is_numeric(t) -> bool:
    return isinstance(t, (int, float, np.number, list, tuple)) or scalar.is_array(t)


def reference_velocity(t, params: TrajectoryParams | None = None):
    """The reference wheel velocity v_r(t) [m/s], equation (3).

    ``v_m t/t₁`` for ``0 < t < t₁``, ``v_m`` for ``t₁ ≤ t ≤ t₂``, ``v_m − v_m (t − t₂)/(t₃ − t₂)``
    for ``t₂ ≤ t ≤ t₃`` and 0 for ``t ≥ t₃`` (also past ``t_s``) and for ``t ≤ 0``.  The profile is
    continuous, so the choice at the boundaries does not matter.

    ``t`` [s]: numbers and numeric arrays are evaluated with numpy (a Python/numpy scalar gives a
    float, an array an array of the same shape); AutoDiffXd and Expression use
    :func:`twmr_drake.model.scalar.where`.  ``params``: Fig. 3 defaults if None (likewise below).
    """
    p = _params(params)
    t1, t2, t3, vm = p.ramp_up_end, p.cruise_end, p.ramp_down_end, p.max_velocity
    down_slope = vm / (t3 - t2) if t3 > t2 else 0.0  # the ramp-down branch is empty when t₂ = t₃

    if _is_numeric(t):
        ta = np.asarray(t, dtype=float)
        out = np.where(
            ta <= 0.0,
            0.0,
            np.where(
                ta < t1,
                (vm / t1) * ta,
                np.where(ta <= t2, vm, np.where(ta < t3, vm - down_slope * (ta - t2), 0.0)),
            ),
        )
        return float(out) if out.ndim == 0 else out
    if isinstance(t, np.ndarray):  # object array of AutoDiffXd / Expression
        return np.vectorize(lambda s: reference_velocity(s, p), otypes=[object])(t)
    zero = 0.0 * t
    return scalar.where(
        t <= 0.0,
        zero,
        scalar.where(
            t < t1,
            (vm / t1) * t,
            scalar.where(
                t <= t2, zero + vm, scalar.where(t < t3, vm - down_slope * (t - t2), zero)
            ),
        ),
    )


def reference_position_step(x_r, v_r, params: TrajectoryParams | None = None):
    """One step of equation (4): ``x_r(t + T_s)`` from ``x_r(t)`` and ``v_r(t)``.

    ``x_r + v_r T_s`` if ``x_r < x_d`` else ``x_d`` (the comparison uses
    ``x_d − SETPOINT_TOLERANCE``).  As in (4), the step that crosses ``x_d`` may overshoot it by
    less than ``v_r T_s`` for one sample before the next step sets ``x_d``.  Scalar-generic (float,
    numpy array, AutoDiffXd, Expression).
    """
    p = _params(params)
    xd = p.setpoint
    return scalar.where(x_r < xd - SETPOINT_TOLERANCE, x_r + v_r * p.period, 0.0 * x_r + xd)


def modified_reference_position_step(x_rn, x1, v_r, params: TrajectoryParams | None = None):
    """One step of equation (15): ``x_{r,n}(t + T_s)`` from ``x_{r,n}(t)``, ``x₁(t)``, ``v_r(t)``.

    * ``x_{r,n} + v_r T_s`` if ``x₁ ≤ x_{r,n} < x_d`` (robot behind or on the reference),
    * ``x₁ + v_r T_s`` if ``x_{r,n} < x₁ < x_d`` (robot ahead: restart from the measured position),
    * ``x_d`` if ``x_{r,n} ≥ x_d`` or ``x₁ ≥ x_d``,

    with the comparisons to ``x_d`` made against ``x_d − SETPOINT_TOLERANCE``.  The three cases are
    exhaustive.  Scalar-generic (float, numpy array, AutoDiffXd, Expression).
    """
    p = _params(params)
    xd_lo = p.setpoint - SETPOINT_TOLERANCE
    moving = scalar.where(x1 <= x_rn, x_rn + v_r * p.period, x1 + v_r * p.period)
    return scalar.where(
        x_rn < xd_lo,
        scalar.where(x1 < xd_lo, moving, 0.0 * x_rn + p.setpoint),
        0.0 * x_rn + p.setpoint,
    )


def sample_times(
    n_samples: int | None = None, params: TrajectoryParams | None = None
) -> np.ndarray:
    """The sample times ``t_k = k T_s`` [s], k = 0 … n−1 (``params.n_samples`` if None)."""
    p = _params(params)
    n = p.n_samples if n_samples is None else _check_n(n_samples)
    return np.arange(n) * p.period


def _check_n(n_samples) -> int:
    n = int(n_samples)
    if n != n_samples or n < 0:
        raise ValueError(f"n_samples must be a non-negative integer, got {n_samples!r}")
    return n


def reference_positions(
    n_samples: int | None = None, params: TrajectoryParams | None = None
) -> np.ndarray:
    """``x_r(t_k)`` [m] for k = 0 … n−1 by the recursion (4) from ``x_r(0) = 0``.

    ``x_r(t_{k+1}) = x_r(t_k) + v_r(t_k) T_s`` if ``x_r(t_k) < x_d`` else ``x_d``, with
    ``t_k = k T_s`` and ``v_r`` from (3).  This is what :class:`ReferenceTrajectory` holds for
    sample k (see the module's timing convention); it is computed here independently of Drake.
    ``n_samples`` defaults to ``params.n_samples`` (the samples of ``[0, t_s]``).
    """
    p = _params(params)
    n = p.n_samples if n_samples is None else _check_n(n_samples)
    v = reference_velocity(np.arange(n) * p.period, p)
    x = np.zeros(n)
    for k in range(n - 1):
        x[k + 1] = reference_position_step(float(x[k]), float(v[k]), p)
    return x


def modified_reference_positions(positions, params: TrajectoryParams | None = None) -> np.ndarray:
    """``x_{r,n}(t_k)`` [m], shape (n,), by the recursion (15) from ``x_{r,n}(0) = 0``, for the
    measured wheel positions ``positions`` = ``x₁(t_k)`` [m], shape (n,), at ``t_k = k T_s``; entry
    k+1 uses ``positions[k]``, so the last position is not used."""
    p = _params(params)
    x1 = np.asarray(positions, dtype=float).reshape(-1)
    n = x1.size
    v = reference_velocity(np.arange(n) * p.period, p)
    x = np.zeros(n)
    for k in range(n - 1):
        x[k + 1] = modified_reference_position_step(float(x[k]), float(x1[k]), float(v[k]), p)
    return x


def held_reference_time(t, period):
    """The sample time [s] of the reference value held in a context read at time ``t``.

    A reference system's update at ``t_k`` stores ``r(t_{k+1})``; a reader at ``t`` that sees the
    values before the updates scheduled at ``t`` (another system's simultaneous discrete update, a
    ``ZeroOrderHold``, a periodic publish/log, or the context after ``Simulator.AdvanceTo(t)`` with
    ``t > 0``) sees ``r(held_reference_time(t))`` with
    ``held_reference_time(t) = ceil(t / T_s) T_s`` (``t_k`` at a sample ``t_k``, ``t_{k+1}``
    strictly inside ``(t_k, t_{k+1})``), and ``r(0)`` for ``t ≤ 0``.  A relative tolerance of 10⁻⁹
    samples absorbs round-off of ``t``.  ``t``: a float or an array [s]; ``period``: T_s [s], or
    TrajectoryParams whose ``period`` is used.
    """
    if isinstance(period, TrajectoryParams):
        period = period.period
    period = float(period)
    if not (math.isfinite(period) and period > 0.0):
        raise ValueError(f"period must be positive and finite, got {period!r}")
    ta = np.asarray(t, dtype=float)
    out = np.maximum(np.ceil(ta / period - 1e-9), 0.0) * period
    return float(out) if out.ndim == 0 else out


def planned_distance(params: TrajectoryParams | None = None) -> float:
    """∫₀^∞ v_r dt = v_m (t₂ + t₃ − t₁)/2 [m], the travel planned by (3) (1.5 m for Fig. 3).

    If it is smaller than ``x_d`` the reference (4) stops short of the setpoint (v_r is 0 after t₃).
    """
    p = _params(params)
    return p.max_velocity * (p.cruise_end + p.ramp_down_end - p.ramp_up_end) / 2.0


def arrival_time(params: TrajectoryParams | None = None) -> float:
    """The time t* [s] at which the continuous integral of (3) reaches ``x_d`` (inf if never).

    Closed form, inverting the integral ``X(t)`` of (3) piece by piece.  The sampled recursion (4)
    reaches ``x_d`` within one sample of it (at ``t₃ = 16 s`` exactly for Fig. 3, where
    ``planned_distance = x_d``).
    """
    p = _params(params)
    t1, t2, t3, vm, xd = p.ramp_up_end, p.cruise_end, p.ramp_down_end, p.max_velocity, p.setpoint
    x1 = vm * t1 / 2.0  # X(t₁)
    x2 = x1 + vm * (t2 - t1)  # X(t₂)
    x3 = x2 + vm * (t3 - t2) / 2.0  # X(t₃)
    if xd <= x1:
        return math.sqrt(2.0 * xd * t1 / vm)
    if xd <= x2:
        return t1 + (xd - x1) / vm
    if xd <= x3 and t3 > t2:
        # X(t₂ + s) = x2 + v_m s − v_m s²/(2 (t₃ − t₂)); smallest root of X = x_d.
        a = vm / (2.0 * (t3 - t2))
        rest = max(x3 - xd, 0.0)
        return t3 - math.sqrt(rest / a)
    return math.inf


def constant_reference_vector(position: float = 0.0, pendulum_reference: float = 0.0) -> np.ndarray:
    """The constant reference ``[x_r, 0, θ_r, 0]`` (x_r [m], θ_r [rad]) as a numpy 4-vector."""
    x = validate_finite("constant_reference_vector", "position", position)
    th = validate_finite("constant_reference_vector", "pendulum_reference", pendulum_reference)
    return np.array([x, 0.0, th, 0.0])


def _time_value(t) -> float:
    """Float value of a context time of any scalar type."""
    if isinstance(t, float):
        return t
    if hasattr(t, "value"):  # AutoDiffXd
        return float(t.value())
    if hasattr(t, "Evaluate"):  # symbolic Expression (the time is a constant)
        return float(t.Evaluate())
    return float(t)


def _check_angle(owner: str, value) -> float:
    return validate_finite(owner, "pendulum_reference", value)


def _vector(T, values):
    return np.array(values, dtype=float if T is float else object)


class _ReferenceSystem:
    """What the two reference LeafSystems share: state, update timing, velocity table and output.

    Mixed into ``LeafSystem_[T]``; the subclass's ``_next_position(context, x, v_now)`` is its
    equation ((4) or (15)): x(t_{k+1}) from the stored x(t_k) and v_r(t_k).  The periodic update
    (:meth:`_update`, or for T == float the closure of :meth:`_make_float_update`) reads the sample
    (:meth:`_sample`, :meth:`_velocities`), applies it and stores the result (:meth:`_store`).
    """

    def _declare_reference(self, T, owner, params, pendulum_reference, stop_at_setpoint):
        self.params = copy.deepcopy(_params(params)).validate()
        self.pendulum_reference = _check_angle(owner, pendulum_reference)
        self.stop_at_setpoint = bool(stop_at_setpoint)
        self._T = T
        # v_r(t_k) of (3) for every sample until it is 0 for good (t ≥ t₃), as Python floats: the
        # float systems look it up instead of evaluating (3) at each sample.
        n_table = int(math.ceil(self.params.ramp_down_end / self.params.period)) + 2
        self._velocity_table = [
            float(v)
            for v in reference_velocity(np.arange(n_table) * self.params.period, self.params)
        ]
        initial = [0.0, float(reference_velocity(0.0, self.params)), self.pendulum_reference, 0.0]
        self._state_index = self.DeclareDiscreteState(BasicVector_[T](np.array(initial)))
        update = self._make_float_update() if T is float else self._update
        self.DeclarePeriodicDiscreteUpdateEvent(self.params.period, 0.0, update)
        self.reference_port = self.DeclareStateOutputPort("reference", self._state_index)

    def _copy_from(self, other, converter):
        """The body of ``_construct_copy`` (TemplateSystem wants that defined on each class)."""
        self._construct(
            params=other.params,
            pendulum_reference=other.pendulum_reference,
            stop_at_setpoint=other.stop_at_setpoint,
            converter=converter,
        )

    def _sample(self, context):
        """(k, x(t_k)): the sample index k = round(t/T_s) and the stored reference position [m]."""
        k = round(_time_value(context.get_time()) / self.params.period)
        return k, context.get_discrete_state(self._state_index).GetAtIndex(0)

    def _velocities(self, k):
        """(v_r(t_k), v_r(t_{k+1})) of (3) [m/s]: table lookups for floats, (3) itself otherwise."""
        if self._T is float:
            table = self._velocity_table  # 0 for good after its end
            n = len(table)
            return (table[k] if k < n else 0.0), (table[k + 1] if k + 1 < n else 0.0)
        p = self.params
        return reference_velocity(k * p.period, p), reference_velocity((k + 1) * p.period, p)

    def _held_velocity(self, x_next, v_next):
        """v_r(t_{k+1}) as stored: 0 once x(t_{k+1}) has reached x_d with ``stop_at_setpoint``."""
        if not self.stop_at_setpoint:
            return v_next
        reached = x_next >= self.params.setpoint - SETPOINT_TOLERANCE
        return scalar.where(reached, 0.0 * x_next, 0.0 * x_next + v_next)

    def _store(self, context, discrete_state, x_next, v_next):
        """Store [x(t_{k+1}), v_r(t_{k+1}), θ_r, 0] (v_r: :meth:`_held_velocity`)."""
        r = context.get_discrete_state(self._state_index)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            _vector(
                self._T,
                [x_next, self._held_velocity(x_next, v_next), r.GetAtIndex(2), r.GetAtIndex(3)],
            )
        )

    def _update(self, context, discrete_state):
        k, x = self._sample(context)
        v_now, v_next = self._velocities(k)
        self._store(context, discrete_state, self._next_position(context, x, v_now), v_next)

    def _make_float_update(self):
        """The periodic update for T == float: :meth:`_update`'s steps with what they need bound
        as locals.  Drake hands the update the group's present value ([x(t_k), v_r(t_k), θ_r, 0],
        copied from the context), so it is read and written in place: θ_r and 0 stay."""
        period = self.params.period
        index = self._state_index
        velocities, next_position = self._velocities, self._next_position
        held_velocity = self._held_velocity

        def update(context, discrete_state):
            held = discrete_state.get_mutable_value(index)
            v_now, v_next = velocities(round(context.get_time() / period))
            x_next = next_position(context, held.item(0), v_now)
            held[0] = x_next
            held[1] = held_velocity(x_next, v_next)

        return update


@TemplateSystem.define("ReferenceTrajectory_")
def ReferenceTrajectory_(T):

    class Impl(_ReferenceSystem, LeafSystem_[T]):
        """The reference ``r = [x_r, v_r, θ_r, 0]`` of equations (3)–(4), updated every T_s.

        Discrete state (one group, size 4, output as it is): ``[x_r, v_r, θ_r, 0]``; the default
        (initial) state is ``r(0) = [0, 0, θ_r, 0]``.  A periodic discrete update (period T_s,
        offset 0) at ``t_k`` stores the reference of the next sample,
        ``x_r(t_{k+1})`` by (4) from ``x_r(t_k)`` and ``v_r(t_k)``, and ``v_r(t_{k+1})`` by (3);
        θ_r and the 0 are copied.  Timing: the value held during ``[t_k, t_{k+1})`` is
        ``r(t_{k+1})``, so a controller updating (or a ZeroOrderHold sampling) at ``t_k`` reads
        exactly ``r(t_k)``; see the module docstring and :func:`held_reference_time`.  The sample
        index is ``k = round(t / T_s)``, so the reference is a function of the sample times, not of
        the time the simulation started.

        No input port; output port "reference" (size 4), ``[x_r [m], v_r [m/s], θ_r [rad], 0
        [rad/s]]``, a state output port (no callback).

        ``params``: TrajectoryParams (Fig. 3 defaults if None), copied and validated (ValueError
        names a bad field); ``pendulum_reference``: θ_r [rad], the pendulum reference angle (0 on a
        flat surface, θ_e of (11) on a slope); ``stop_at_setpoint``: v_r is set to 0 once x_r has
        reached x_d (a choice the paper does not make: by default, False, v_r follows (3) whatever
        x_r).
        """

        def _construct(
            self, params=None, pendulum_reference=0.0, stop_at_setpoint=False, converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            self._declare_reference(
                T, "ReferenceTrajectory", params, pendulum_reference, stop_at_setpoint
            )

        def _construct_copy(self, other, converter=None):
            self._copy_from(other, converter)

        def _next_position(self, context, x_r, v_now):
            return reference_position_step(x_r, v_now, self.params)

    return Impl


ReferenceTrajectory = ReferenceTrajectory_[None]


@TemplateSystem.define("ModifiedReferenceTrajectory_")
def ModifiedReferenceTrajectory_(T):

    class Impl(_ReferenceSystem, LeafSystem_[T]):
        """The modified reference ``[x_{r,n}, v_r, θ_r, 0]`` of equation (15), updated every T_s.

        Discrete state (one group, size 4, output as it is): ``[x_{r,n}, v_r, θ_r, 0]``; the
        default (initial) state is ``[0, 0, θ_r, 0]``.  The periodic discrete update (period T_s,
        offset 0) at ``t_k`` reads the measured wheel position ``x₁(t_k)`` on "position" and its own
        ``x_{r,n}(t_k)`` and stores ``x_{r,n}(t_{k+1})`` by (15) (with ``v_r(t_k)`` of (3) in the
        increment) and ``v_r(t_{k+1})``.  When the robot is ahead (``x₁ > x_{r,n}``) the reference
        restarts at ``x₁ + v_r T_s``, so it is never behind the robot while moving.  Timing as in
        :class:`ReferenceTrajectory`: the value held during ``[t_k, t_{k+1})`` is ``r(t_{k+1})``.
        The output does not depend on the input directly (state output), so closing the loop
        through the plant creates no algebraic loop.

        Input port "position" (size 1): the measured wheel position x₁ [m], to be connected (or
        fixed).  Output port "reference" (size 4): ``[x_{r,n} [m], v_r [m/s], θ_r [rad], 0
        [rad/s]]``, a state output port.  Parameters as :class:`ReferenceTrajectory`.
        """

        def _construct(
            self, params=None, pendulum_reference=0.0, stop_at_setpoint=False, converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            self.position_port = self.DeclareVectorInputPort("position", 1)
            self._declare_reference(
                T, "ModifiedReferenceTrajectory", params, pendulum_reference, stop_at_setpoint
            )

        def _construct_copy(self, other, converter=None):
            self._copy_from(other, converter)

        def _next_position(self, context, x_rn, v_now):
            x1 = self.position_port.Eval(context)[0]
            return modified_reference_position_step(x_rn, x1, v_now, self.params)

    return Impl


ModifiedReferenceTrajectory = ModifiedReferenceTrajectory_[None]
