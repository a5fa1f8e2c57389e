"""A fast evaluator of many sampled-data closed loops at once (numpy, vectorized over samples).

The Drake diagram (:func:`twmr_drake.sim.diagram.make_closed_loop` +
:func:`twmr_drake.sim.runner.simulate`) is the reference implementation of a closed loop, one
trajectory at a time.  Region-of-attraction maps and robustness sweeps need 10⁴–10⁶ trajectories,
so this module evaluates the *same* loop for N initial states
(and, optionally, N parameter sets) in lock step, every operation on arrays of length N:

* the plant is :func:`twmr_drake.model.dynamics.accelerations` — the very function the Drake plant
  evaluates — called on float arrays (it is scalar-generic);
* the controller is the Drake controller object that :func:`twmr_drake.sim.diagram.make_controller`
  builds for the scenario, evaluated on arrays through its own :meth:`command` on (4, N) columns of
  states (the laws are scalar-generic and index the state by component; the T–S fuzzy law hands
  the rows to its :class:`~twmr_drake.control.rulebase.FuzzyRuleBase`), τ_s and the saturation
  included.  No Python loop over samples, for any controller (a test checks the vectorized commands
  against per-sample ``command`` calls);
* the sampled-data loop is the diagram's: hold, computation delay, saturation, push and fall are
  the scenario's :class:`~twmr_drake.control.loop_rules.SampledLoopRules`, the object the diagram's
  controller, push source and fall monitor use (samples t_k = k·T from t₀ = 0, T =
  ``scenario.controller_period``);
* between samples the plant is integrated with classic fixed-step RK4, ``substeps`` steps per period
  (:data:`DEFAULT_SUBSTEPS`), where Drake uses its error-controlled RK3 at accuracy 1e-6 with steps
  no longer than a period.

Integration accuracy (measured here; :func:`integration_error_study`, :func:`cross_validate`): the
stated tolerance is :data:`TRAJECTORY_TOLERANCE` = 1e-3, the max abs difference of any state
component [m, m/s, rad, rad/s] from the Drake diagram at the sample instants over a 10 s run that
does not fall. With :data:`DEFAULT_SUBSTEPS` = 2 RK4 steps per 10 ms period (h = 5 ms):

* from x₀ = [0.1, 0, 0.2, 0] (θ₀/20 for the FLC) the batch error against a converged RK4 (64
  substeps) is ≤ 8.7e-6 for all six controllers, the same order as Drake's own error (≤ 3.7e-6);
  1 substep gives ≤ 1.4e-4, 3 give ≤ 1.7e-6;
* on 200 random samples of the :data:`DEFAULT_BOX_HALF_WIDTHS` boxes (θ̇₀ up to 10 rad/s, torques of
  100 N·m in the first period) the largest difference from Drake is 1.5e-4 (in θ̇ during the first
  period), outcomes agreed on 200 of 200, fall times within 5 ms;
* each of the six controllers on the paper's 4.3° slope with a 5 N push, the one-sample delay and
  a torque limit it reaches (``tests/test_batch.py``, 1.5 s): the same outcomes, states within
  3.3e-5 of Drake's at the samples while upright (≤ 2.2e-6 but for linear_2k, which the delay
  leaves in a saturated limit cycle, and the FLC, which the delay makes fall), fall times within
  0.1 ms.

Outcomes (per sample, at the sample instants t_k = 0, T, …, t_K = duration, as the Drake loggers
record them):

``fell``
    The fall rule fired, |θ| > ``scenario.fall_angle_deg`` (checked after every RK4 substep;
    ``fell_at`` is the end of that substep [s]; Drake checks at the end of each integrator step, at
    most one period long, so the two fall times agree to within one period).  The sample is then
    dropped from the batch.
``settled``
    Not fallen, and at every sample of the final ``hold`` seconds (t_k ≥ duration − hold, default 1
    s) |x − x_target| ≤ 2 cm and |θ − θ_r| ≤ 0.01 rad (the band of ``twmr-drake compare``, inclusive
    like :func:`twmr_drake.sim.metrics.settling_time`).  ``settling_time`` is the first sample of
    the final stretch inside the band.
``not_settled``
    Neither: still upright at the end, but outside the band during the final ``hold`` seconds.

Scope: the nominal model (ideal sensing and actuation; a hardware profile's sensors, estimator,
current loop and backlash exist only in the Drake diagram; the driver's current and voltage limits
and the reflected rotor inertia can be added, ``BatchLoop(motor=...)``), a constant reference
(``!Regulation``), any
slope, push, drive and rolling resistance of the scenario.  Per-sample plant parameters
(``params={"pendulum_mass": array, ...}``, any :class:`~twmr_drake.model.params.TwmrParams` field
but the reflected rotor inertia) and per-sample drive friction (``drive_resistance={"viscous":
array, "coulomb": array}``) broadcast through the same equations; the controller keeps the
scenario's nominal model (LQR gains and the SMC's model are designed from ``scenario.plant.params``:
the controller does not know the plant's error).

Speed: :func:`roa_bench` measures the throughput against Drake's ``MonteCarloSimulation`` on the
same work (wall and CPU time; :class:`BatchPool` splits a call over processes).  About half of the
time is numpy's sin/cos inside ``dynamics.accelerations`` (8 calls per period, 4 each); the FTPC is
about 2× slower than the linear law (its 49 Mamdani rules are ~250 array operations per sample
instant), the fuzzy law and the SMC cost about as much.  Every controller is evaluated on arrays;
none needs a per-sample Python loop.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import MonteCarloSimulation

from twmr_drake.analysis.pool import spawn_pool
from twmr_drake.control.registry import CONTROLLER_NAMES, controller_config
from twmr_drake.errors import ScenarioError
from twmr_drake.hardware.drivetrain import MotorConfig, motor_torque
from twmr_drake.model import dynamics
from twmr_drake.model.params import ResistanceModel, TwmrParams
from twmr_drake.scenarios import (
    PlantConfig,
    Push,
    Regulation,
    Scenario,
    dump_scenario,
    load_scenario_text,
    validate_scenario,
)
from twmr_drake.sim.diagram import loop_rules, make_closed_loop, make_controller, operating_point
from twmr_drake.sim.metrics import SETTLE_BAND_THETA, SETTLE_BAND_X, SETTLE_HOLD, target_position
from twmr_drake.sim.runner import make_simulator, simulate

__all__ = [
    "MAX_BATCH_SAMPLES",
    "MAX_SUBSTEPS",
    "OUTCOMES",
    "SETTLED",
    "NOT_SETTLED",
    "FELL",
    "DEFAULT_SUBSTEPS",
    "TRAJECTORY_TOLERANCE",
    "STIFF_STEP_RATE",
    "SettleCriteria",
    "BatchResult",
    "BatchLoop",
    "batch_simulate",
    "classify_series",
    "classify_result",
    "regulation_scenario",
    "sample_box",
    "default_box",
    "cross_validate",
    "integration_error_study",
    "roa_bench",
]

#: Outcome names, indexed by the integer codes of :attr:`BatchResult.outcome`.
OUTCOMES = ("settled", "not_settled", "fell")
SETTLED, NOT_SETTLED, FELL = 0, 1, 2

#: RK4 steps per controller period (h = T/2 = 5 ms at 100 Hz): see the module docstring.
DEFAULT_SUBSTEPS = 2

#: Bounds of a batch: at most MAX_BATCH_SAMPLES initial states per call (each carries ~20 floats of
#: state and outcome: 2·10⁶ samples are ~0.3 GB; roa-map's largest grid is 1001² per slice) and
#: at most MAX_SUBSTEPS integration substeps per controller period.
MAX_BATCH_SAMPLES = 2_000_000
MAX_SUBSTEPS = 1000

#: Stated agreement with the Drake diagram (RK3, accuracy 1e-6): max |Δ| of any state component
#: [m, m/s, rad, rad/s] at the sample instants over a 10 s trajectory that does not fall.
TRAJECTORY_TOLERANCE = 1e-3

#: h·λ of the RK4 steps on a period where the motor's voltage limit binds (λ the rate of the
#: back-EMF mode, :class:`BatchLoop`).  Measured against the Drake diagram (RK3 at 1e-6) on six
#: LQR runs of 5 s from [±0.5 m, ±0.3 m/s, ±0.4 rad, ±1 rad/s], the paper's plant with the voltage
#: limit: largest state difference 0.037 at h·λ = 2, 4.2e-3 at 1, 1.1e-3 at 0.5, 5.3e-4 at 0.25
#: (each halving doubling the cost of those periods; the outcomes agreed at every value).  2 is
#: RK4's stability bound with a margin: the fastest that agrees on outcomes, which is what the
#: searches of ``analysis/synthesis.py`` count.
STIFF_STEP_RATE = 2.0

#: Parameter fields that may vary per sample (all TwmrParams fields but the reflected rotor inertia,
#: whose truth test in TwmrParams.a/b/c needs a scalar).
PER_SAMPLE_FIELDS = (
    "wheel_mass",
    "pendulum_mass",
    "wheel_inertia",
    "pendulum_inertia",
    "wheel_radius",
    "com_distance",
    "gravity",
)


# ----------------------------------------------------------------------------------------- criteria
@dataclass(frozen=True)
class SettleCriteria:
    """When a trajectory counts as settled (module docstring).

    Attributes
    ----------
    position_tolerance : float
        Band on |x − x_target| [m] (default 0.02).
    angle_tolerance : float
        Band on |θ − θ_r| [rad] (default 0.01).
    hold : float
        The band must hold at every sample of the final ``hold`` seconds [s] (default 1.0).
    """

    position_tolerance: float = SETTLE_BAND_X
    angle_tolerance: float = SETTLE_BAND_THETA
    hold: float = SETTLE_HOLD

    def __post_init__(self):
        for name in ("position_tolerance", "angle_tolerance", "hold"):
            v = getattr(self, name)
            if (
                not isinstance(v, (int, float))
                or isinstance(v, bool)
                or not math.isfinite(v)
                or v < 0
            ):
                raise ValueError(f"SettleCriteria.{name} must be a non-negative number, got {v!r}")


# ------------------------------------------------------------------------------------------ results
@dataclass
class BatchResult:
    """Per-sample outcomes of :meth:`BatchLoop.simulate` (arrays of length N, in input order).

    Attributes
    ----------
    outcome : ndarray of int8
        Codes into :data:`OUTCOMES` (0 settled, 1 not settled, 2 fell).
    fell_at : ndarray
        Time |θ| passed the fall angle [s]; NaN if it did not fall.
    settling_time : ndarray
        First sample time of the final stretch inside the band [s]; NaN if the last sample is
        outside it or the sample fell.
    final_state : ndarray (N, 4)
        State at t = duration, or at the fall [m, m/s, rad, rad/s].
    max_abs_torque : ndarray
        max_k |u_k| of the applied commands [N·m].
    duration, period : float
        Simulated time and controller period [s].
    substeps : int
        RK4 steps per period.
    wall_time : float
        [s].
    cpu_time : float
        CPU time of the process(es) that computed it [s] (for throughput on a shared machine).
    t : ndarray (K+1,) or None
        Sample times t_k [s] (``record=True``).
    states : ndarray (K+1, N, 4) or None
        States at t_k (NaN after a fall) (``record=True``).
    torque : ndarray (K+1, N) or None
        The command applied on [t_k, t_{k+1}) [N·m] (as ``SimulationResult.torque``; NaN after a
        fall).
    max_abs_rate : ndarray or None
        max_k |ẋ/r − θ̇| over the upright samples [rad/s]: the relative wheel rate the motor turns
        at (times N).
    """

    outcome: np.ndarray
    fell_at: np.ndarray
    settling_time: np.ndarray
    final_state: np.ndarray
    max_abs_torque: np.ndarray
    duration: float
    period: float
    substeps: int
    wall_time: float
    cpu_time: float = 0.0
    t: np.ndarray | None = None
    states: np.ndarray | None = None
    torque: np.ndarray | None = None
    max_abs_rate: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.outcome)

    @property
    def names(self) -> list[str]:
        """Outcome names per sample."""
        return [OUTCOMES[int(c)] for c in self.outcome]

    def counts(self) -> dict:
        """{outcome name: count}."""
        return {name: int(np.sum(self.outcome == code)) for code, name in enumerate(OUTCOMES)}

    @property
    def trajectories_per_second(self) -> float:
        """Throughput of the call [trajectories / wall s]."""
        return len(self) / self.wall_time if self.wall_time > 0 else math.inf

    @staticmethod
    def concatenate(parts: Sequence[BatchResult]) -> BatchResult:
        """Join results of consecutive chunks of one batch (wall time: the sum)."""
        first = parts[0]
        rec = first.states is not None
        return BatchResult(
            outcome=np.concatenate([p.outcome for p in parts]),
            fell_at=np.concatenate([p.fell_at for p in parts]),
            settling_time=np.concatenate([p.settling_time for p in parts]),
            final_state=np.concatenate([p.final_state for p in parts]),
            max_abs_torque=np.concatenate([p.max_abs_torque for p in parts]),
            duration=first.duration,
            period=first.period,
            substeps=first.substeps,
            wall_time=float(sum(p.wall_time for p in parts)),
            cpu_time=float(sum(p.cpu_time for p in parts)),
            t=first.t,
            states=np.concatenate([p.states for p in parts], axis=1) if rec else None,
            torque=np.concatenate([p.torque for p in parts], axis=1) if rec else None,
            max_abs_rate=None
            if first.max_abs_rate is None
            else np.concatenate([p.max_abs_rate for p in parts]),
        )


# ----------------------------------------------------------------------------------- classification
def _classify_arrays(t, x, theta, x_target, theta_r, fell, duration, criteria: SettleCriteria):
    """(outcome code, settling time or None) for one sampled series (shared by batch and Drake)."""
    if fell:
        return FELL, None
    inside = (np.abs(x - x_target) <= criteria.position_tolerance) & (
        np.abs(theta - theta_r) <= criteria.angle_tolerance
    )
    if len(inside) == 0 or not inside[-1]:
        return NOT_SETTLED, None
    outside = np.flatnonzero(~inside)
    k = 0 if outside.size == 0 else int(outside[-1]) + 1
    ts = float(t[k])
    return (SETTLED if ts <= duration - criteria.hold + 1e-9 else NOT_SETTLED), ts


def classify_series(
    t,
    states,
    *,
    x_target: float,
    theta_r: float,
    duration: float,
    fell: bool,
    criteria: SettleCriteria = SettleCriteria(),
) -> tuple[str, float | None]:
    """Outcome name and settling time [s] of one sampled trajectory.

    Parameters
    ----------
    t : array_like (K+1,)
        Sample times [s].
    states : array_like (K+1, 4)
        [x, ẋ, θ, θ̇] at the samples.
    x_target, theta_r : float
        Wheel target [m] and tilt reference [rad].
    duration : float
        Simulated time [s] (the hold window is [duration − hold, duration]).
    fell : bool
        Whether the run stopped at the fall angle.
    criteria : SettleCriteria
    """
    st = np.asarray(states, dtype=float)
    code, ts = _classify_arrays(
        np.asarray(t, float), st[:, 0], st[:, 2], x_target, theta_r, fell, duration, criteria
    )
    return OUTCOMES[code], ts


def classify_result(
    result, criteria: SettleCriteria = SettleCriteria()
) -> tuple[str, float | None]:
    """Outcome name and settling time of a Drake :class:`~twmr_drake.sim.runner.SimulationResult`.

    Uses the same rule as the batch evaluator: x_target is the regulation reference (or the
    setpoint), θ_r the reference the controller used.
    """

    s = result.scenario
    theta_r = float(result.reference[0, 2]) if len(result.reference) else 0.0
    return classify_series(
        result.t,
        result.state,
        x_target=target_position(s),
        theta_r=theta_r,
        duration=s.duration,
        fell=result.status == "fell",
        criteria=criteria,
    )


# ------------------------------------------------------------------------------------- broadcasting
def _array_params(base: TwmrParams, overrides: Mapping[str, np.ndarray], n: int) -> TwmrParams:
    """A TwmrParams whose fields named in ``overrides`` are arrays (N,): the same properties (a,
    b(θ), c, total_mass) then broadcast elementwise.  Each element is validated like a TwmrParams
    field; the instance itself bypasses ``__post_init__`` (which would convert to float)."""
    p = object.__new__(TwmrParams)
    for f in dataclasses.fields(TwmrParams):
        setattr(p, f.name, getattr(base, f.name))
    for name, values in overrides.items():
        if name not in PER_SAMPLE_FIELDS:
            raise ValueError(
                f"per-sample parameter {name!r} is not supported; choose from "
                f"{', '.join(PER_SAMPLE_FIELDS)}"
            )
        arr = np.asarray(values, dtype=float).reshape(-1)
        if arr.shape != (n,):
            raise ValueError(
                f"per-sample parameter {name} must have one value per sample ({n}), got shape "
                f"{arr.shape}"
            )
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            bad = arr[~(np.isfinite(arr) & (arr > 0))][0]
            raise ValueError(
                f"TwmrParams.{name} must be positive and finite, got {bad!r} in the per-sample "
                "values"
            )
        setattr(p, name, arr)
    return p


def _take_params(p: TwmrParams, keep: np.ndarray) -> TwmrParams:
    """The same (possibly array-valued) parameters restricted to the samples ``keep``."""
    q = object.__new__(TwmrParams)
    for f in dataclasses.fields(TwmrParams):
        v = getattr(p, f.name)
        setattr(q, f.name, v[keep] if isinstance(v, np.ndarray) else v)
    return q


class _ArrayResistance(ResistanceModel):
    """A :class:`ResistanceModel` with per-sample ``viscous`` / ``coulomb`` arrays (N,).

    Its torque is viscous·ω + coulomb·sgn_ε(ω) with sgn_ε the base class's own sign law
    (``ResistanceModel(coulomb=1, regularization=ε).torque``): the same law, scaled per sample;
    plus the base model's (scalar) stiction term τ_s·exp(−(ω/ω_s)²)·sgn_ε(ω) when it has one.
    """

    def __init__(
        self,
        viscous,
        coulomb,
        regularization: float,
        stiction: float = 0.0,
        stribeck_velocity: float = 0.05,
    ):  # no dataclass validation (arrays)
        object.__setattr__(self, "viscous", viscous)
        object.__setattr__(self, "coulomb", coulomb)
        object.__setattr__(self, "regularization", float(regularization))
        object.__setattr__(self, "stiction", float(stiction))
        object.__setattr__(self, "stribeck_velocity", float(stribeck_velocity))
        self._unit_sign = ResistanceModel(
            viscous=0.0, coulomb=1.0, regularization=float(regularization)
        )
        self._stiction = ResistanceModel(
            regularization=float(regularization),
            stiction=float(stiction),
            stribeck_velocity=float(stribeck_velocity),
        )

    @property
    def is_zero(self) -> bool:
        return False

    def torque(self, rate):
        out = self.viscous * rate + self.coulomb * self._unit_sign.torque(rate)
        if self.stiction:
            out = out + self._stiction.torque(rate)
        return out

    def take(self, keep):
        pick = lambda v: v[keep] if isinstance(v, np.ndarray) else v  # noqa: E731
        return _ArrayResistance(
            pick(self.viscous),
            pick(self.coulomb),
            self.regularization,
            self.stiction,
            self.stribeck_velocity,
        )


def _array_resistance(base: ResistanceModel | None, overrides: Mapping[str, np.ndarray], n: int):
    base = base or ResistanceModel()
    values = {}
    for name in ("viscous", "coulomb"):
        if name in overrides:
            arr = np.asarray(overrides[name], dtype=float).reshape(-1)
            if arr.shape != (n,):
                raise ValueError(
                    f"per-sample drive_resistance.{name} must have one value per sample ({n}), "
                    f"got shape {arr.shape}"
                )
            if not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise ValueError(
                    f"ResistanceModel.{name} must be non-negative and finite in the per-sample "
                    "values"
                )
            values[name] = arr
        else:
            values[name] = float(getattr(base, name))
    unknown = set(overrides) - {"viscous", "coulomb"}
    if unknown:
        raise ValueError(
            f"per-sample drive_resistance fields {sorted(unknown)} are not supported (viscous, "
            "coulomb)"
        )
    return _ArrayResistance(
        values["viscous"],
        values["coulomb"],
        base.regularization,
        base.stiction,
        base.stribeck_velocity,
    )


# ----------------------------------------------------------------------------------------- the loop
class BatchLoop:
    """A scenario's sampled-data closed loop (nominal model), evaluated for many samples at once.

    Parameters
    ----------
    scenario : Scenario
        Controller, slope, push, resistances, period, torque limit, delay, duration and fall angle
        are the scenario's; ``initial_state`` is replaced by the states passed to :meth:`simulate`.
        The reference must be a constant ``!Regulation``.
    substeps : int
        RK4 steps per controller period (default :data:`DEFAULT_SUBSTEPS`).
    criteria : SettleCriteria
        The settling rule.
    motor : MotorConfig, optional
        The driver and motor between the held command and the plant, as the Drake diagram's drive
        train applies them without backlash and current lag (``hardware/drivetrain.py``): the
        command clipped into :func:`~twmr_drake.hardware.drivetrain.torque_envelope` at the present
        relative wheel rate ψ̇ = ẋ/r − θ̇ (current limit, and the back-EMF voltage limit when
        ``limit_voltage``), evaluated at every RK4 stage (the diagram's continuous law); the plant
        carries the reflected rotor inertia ``motor.reflected_inertia`` (as
        :func:`~twmr_drake.hardware.system.resolve_plant_config` gives it).  On the voltage-limited
        part the torque falls by ``motor.back_emf_damping`` (39.8 N·m·s/rad) per rad/s, a mode with
        a time constant of about 0.25 ms without the rotor inertia, far below the RK4 step: a
        sample whose period touches that part (|ψ̇| above 95 % of the corner rate, driven in the
        direction of motion) is integrated again over that period with :attr:`stiff_substeps`
        steps (h·λ ≤ :data:`STIFF_STEP_RATE`, λ the mode's largest rate over the tilts up to the
        fall angle: 21 steps per period for the paper's plant, 4 with the rotor inertia).  A motor
        with a current loop (``current_time_constant`` > 0) is refused (ValueError): that lag is
        modelled in the Drake diagram only.

    Raises
    ------
    ValueError
        For a time-varying reference, a duration that is not a whole number of periods, or a motor
        with a current loop.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        substeps: int = DEFAULT_SUBSTEPS,
        criteria: SettleCriteria = SettleCriteria(),
        motor: MotorConfig | None = None,
    ):

        scenario = validate_scenario(scenario)
        if not isinstance(scenario.reference, Regulation):
            raise ScenarioError(
                f"BatchLoop: scenario '{scenario.name}' has a {type(scenario.reference).__name__} "
                "reference; the batch evaluator supports only a constant !Regulation reference "
                "(use simulate() for the trajectories (3)-(4) and (15))"
            )
        if (
            not isinstance(substeps, (int, np.integer))
            or isinstance(substeps, bool)
            or not 1 <= substeps <= MAX_SUBSTEPS
        ):
            raise ScenarioError(
                f"BatchLoop: substeps must be an integer in [1, {MAX_SUBSTEPS}], got {substeps!r}"
            )
        self.scenario = scenario
        self.substeps = int(substeps)
        self.criteria = criteria
        self.theta_r, self.tau_s = operating_point(scenario)
        self.controller = make_controller(scenario, self.tau_s)
        self.rules = loop_rules(scenario, self.controller)
        self.period = self.rules.period
        k = scenario.duration / self.period
        self.n_periods = int(round(k))
        if abs(k - self.n_periods) > 1e-9 * max(1.0, k):
            raise ScenarioError(
                f"BatchLoop: duration {scenario.duration} s is not a whole number of controller "
                f"periods ({self.period} s)"
            )
        self.duration = self.n_periods * self.period
        self.reference = np.array([scenario.reference.position, 0.0, self.theta_r, 0.0])
        self.x_target = float(scenario.reference.position)
        self.params = scenario.plant.params
        self.slope = scenario.slope
        dr, rr = scenario.plant.drive_resistance, scenario.plant.rolling_resistance
        self.drive_resistance = None if dr.is_zero else dr
        self.rolling_resistance = None if rr.is_zero else rr
        self.motor = None
        self.corner_rate = math.inf  # |ψ̇| below which the torque bounds do not depend on ψ̇
        self.stiff_substeps = self.substeps
        if motor is not None:
            self._set_motor(motor)

    def _set_motor(self, motor: MotorConfig) -> None:
        if not isinstance(motor, MotorConfig):
            raise ScenarioError(f"BatchLoop: motor must be a MotorConfig, got {motor!r}")
        motor = motor.validate()
        if motor.current_time_constant > 0:
            raise ScenarioError(
                "BatchLoop: motor.current_time_constant must be 0 (the current loop is modelled "
                f"in the Drake diagram only), got {motor.current_time_constant!r}"
            )
        self.motor = motor
        self.params = self.params.replace(reflected_rotor_inertia=motor.reflected_inertia)
        if not motor.limit_voltage:
            return
        lim = motor.torque_limit
        damping = motor.back_emf_damping  # N·m·s/rad at the wheel shaft
        self.corner_rate = 0.0 if lim is None else max(0.0, (motor.stall_torque - lim) / damping)
        # λ = damping · ∂ψ̈/∂τ, largest over the tilts the loop can visit (|θ| ≤ fall angle).
        theta = np.linspace(-1.0, 1.0, 201) * math.radians(self.scenario.fall_angle_deg)
        g1, g2 = dynamics.input_gains(self.params, theta, self.slope)
        rate = damping * float(np.max(np.abs(g1 / self.params.wheel_radius - g2)))
        steps = int(math.ceil(self.period * rate / STIFF_STEP_RATE))
        self.stiff_substeps = max(self.substeps, steps)

    # ------------------------------------------------------------------ the controller, vectorized
    def command(self, states: np.ndarray) -> np.ndarray:
        """u [N·m] of the scenario's controller for measured states (N, 4): the controller's own
        ``command`` on the (4, N) transposed states (law, τ_s and saturation)."""
        X = np.asarray(states, dtype=float)
        u = self.controller.command(X.T, self.reference[:, None])
        return np.broadcast_to(np.asarray(u, dtype=float), (len(X),)).copy()

    def plant_torque(self, command, velocity, angular_velocity, wheel_radius=None):
        """The torque the plant receives [N·m] for the held ``command`` at the relative wheel rate
        ẋ/r − θ̇: the command itself without a motor, else
        :func:`~twmr_drake.hardware.drivetrain.motor_torque` (no current lag: the command clipped
        into the envelope).  Arrays broadcast."""
        if self.motor is None:
            return command
        r = self.params.wheel_radius if wheel_radius is None else wheel_radius
        return motor_torque(self.motor, command, 0.0, velocity / r - angular_velocity, 0.0)

    # ------------------------------------------------------------------ one period
    def _period(self, k, state, applied, P, D, scale, nsub):
        """Integrate [t_k, t_{k+1}) with RK4, ``nsub`` steps.

        Returns (state, fell mask, fall time [s], state at the fall, stiff mask): ``stiff`` marks
        the samples whose stages reached the rate-dependent part of the motor's envelope.
        """
        x, v, th, w = state
        T = self.period
        h = T / nsub
        rules = self.rules
        slope, R = self.slope, self.rolling_resistance
        r = P.wheel_radius
        motor = self.motor
        envelope = motor is not None and motor.limit_voltage
        c_stiff = 0.95 * self.corner_rate
        n = len(x)
        fallen = np.zeros(n, dtype=bool)
        fell_t = np.full(n, np.nan)
        fell_state = np.full((n, 4), np.nan)
        stiff = np.zeros(n, dtype=bool)

        def acc(v_, th_, w_, F_):
            rate = v_ / r - w_
            if envelope:
                stiff[:] |= (rate * applied > 0.0) & (np.abs(rate) > c_stiff)
            tau = applied if motor is None else motor_torque(motor, applied, 0.0, rate, 0.0)
            return dynamics.accelerations(P, v_, th_, w_, tau, F_, slope, D, R)

        for j in range(nsub):
            t0 = k * T + j * h
            F = rules.push_force(t0 + 0.5 * h)
            if scale is not None:
                F = F * scale
            a1, b1 = acc(v, th, w, F)
            v2, th2, w2 = v + 0.5 * h * a1, th + 0.5 * h * w, w + 0.5 * h * b1
            a2, b2 = acc(v2, th2, w2, F)
            v3, th3, w3 = v + 0.5 * h * a2, th + 0.5 * h * w2, w + 0.5 * h * b2
            a3, b3 = acc(v3, th3, w3, F)
            v4, th4, w4 = v + h * a3, th + h * w3, w + h * b3
            a4, b4 = acc(v4, th4, w4, F)
            h6 = h / 6.0
            x = x + h6 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            th = th + h6 * (w + 2.0 * w2 + 2.0 * w3 + w4)
            v = v + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            w = w + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            new = rules.fallen(th) & ~fallen
            if new.any():
                fell_t[new] = t0 + h
                fell_state[new] = np.stack([x[new], v[new], th[new], w[new]], axis=1)
                fallen |= new
        return (x, v, th, w), fallen, fell_t, fell_state, stiff

    # ------------------------------------------------------------------ simulation
    def simulate(
        self,
        initial_states,
        *,
        params: Mapping[str, np.ndarray] | None = None,
        drive_resistance: Mapping[str, np.ndarray] | None = None,
        push_scale=None,
        record: bool = False,
    ) -> BatchResult:
        """Run the loop from N initial states for the scenario's duration.

        Parameters
        ----------
        initial_states : array_like (N, 4) or (4,)
            [x m, ẋ m/s, θ rad, θ̇ rad/s].
        params : mapping of str to array (N,), optional
            Per-sample plant parameters (:data:`PER_SAMPLE_FIELDS`), e.g. ``{"pendulum_mass": m}``
            [SI]; the others are the scenario's.
        drive_resistance : mapping, optional
            Per-sample ``viscous`` [N·m·s/rad] and/or ``coulomb`` [N·m] of τ_r,m (regularization:
            the scenario's); replaces the scenario's drive resistance.
        push_scale : array_like (N,), optional
            Per-sample factor on the scenario's push force (e.g. a range of impulses in one call).
        record : bool
            Keep the sampled trajectories (``t``, ``states``, ``torque``); memory (K+1)·N·5 floats.

        Returns
        -------
        BatchResult
        """
        start_wall = time.perf_counter()
        start_cpu = time.process_time()
        try:
            X0 = np.array(initial_states, dtype=float)
        except (TypeError, ValueError):
            raise ScenarioError(
                "initial_states must be numbers of shape (N, 4) [x, xdot, theta, thetadot]"
            ) from None
        if X0.ndim == 1:
            X0 = X0.reshape(1, -1)
        if X0.ndim != 2 or X0.shape[1] != 4 or not np.all(np.isfinite(X0)):
            raise ScenarioError(
                "initial_states must be finite, of shape (N, 4) [x, xdot, theta, thetadot]; got "
                f"shape {X0.shape}"
            )
        n = len(X0)
        if not 1 <= n <= MAX_BATCH_SAMPLES:
            raise ScenarioError(
                f"initial_states: {n} samples; give between 1 and {MAX_BATCH_SAMPLES} per call"
            )
        scale = None
        if push_scale is not None:
            scale = np.asarray(push_scale, dtype=float).reshape(-1)
            if scale.shape != (n,) or not np.all(np.isfinite(scale)):
                raise ScenarioError(
                    f"push_scale must be {n} finite numbers (one per sample), got shape "
                    f"{scale.shape}"
                )
            scale = scale.copy()
        P = _array_params(self.params, params, n) if params else self.params
        D = (
            _array_resistance(self.drive_resistance, drive_resistance, n)
            if drive_resistance
            else self.drive_resistance
        )
        K = self.n_periods
        T = self.period
        rules = self.rules
        crit = self.criteria
        ref = self.reference
        hold_start = self.duration - crit.hold  # samples with t_k >= this must be inside the band

        outcome = np.full(n, NOT_SETTLED, dtype=np.int8)
        fell_at = np.full(n, np.nan)
        settling = np.full(n, np.nan)
        final = np.full((n, 4), np.nan)
        umax = np.zeros(n)
        rate_max = np.zeros(n)
        last_out = np.full(n, -1, dtype=np.int64)  # last sample index outside the band
        t_rec = states_rec = torque_rec = None
        if record:
            t_rec = np.arange(K + 1) * T
            states_rec = np.full((K + 1, n, 4), np.nan)
            torque_rec = np.full((K + 1, n), np.nan)

        idx = np.arange(n)
        x, v, th, w = (X0[:, i].copy() for i in range(4))
        pending = np.full(n, rules.initial_held)  # the command kept for the next sample (delay)
        x_tol, th_tol = crit.position_tolerance, crit.angle_tolerance
        x_t, th_r = self.x_target, ref[2]
        stiff_n = self.stiff_substeps

        for k in range(K + 1):
            # ---- sample t_k: band bookkeeping, command
            outside = (np.abs(x - x_t) > x_tol) | (np.abs(th - th_r) > th_tol)
            last_out[idx[outside]] = k
            rate_max[idx] = np.maximum(rate_max[idx], np.abs(v / P.wheel_radius - w))
            applied, pending = rules.hold(pending, self.command(np.stack([x, v, th, w], axis=1)))
            if record:
                states_rec[k, idx] = np.stack([x, v, th, w], axis=1)
                torque_rec[k, idx] = applied
            if k == K:
                break
            umax[idx] = np.maximum(umax[idx], np.abs(applied))
            # ---- integrate [t_k, t_{k+1}) with the held command
            start = (x, v, th, w)
            (x, v, th, w), fallen, ft, fs, stiff = self._period(
                k, start, applied, P, D, scale, self.substeps
            )
            if stiff.any() and stiff_n > self.substeps:
                # again, with the short steps the voltage-limited mode needs (class docstring)
                sub = np.flatnonzero(stiff)
                redo = self._period(
                    k,
                    tuple(a[sub] for a in start),
                    applied[sub],
                    _take_params(P, sub) if params else P,
                    D.take(sub) if drive_resistance else D,
                    None if scale is None else scale[sub],
                    stiff_n,
                )
                for a, b in zip((x, v, th, w), redo[0], strict=True):
                    a[sub] = b
                fallen[sub], ft[sub], fs[sub] = redo[1], redo[2], redo[3]
            if fallen.any():  # drop the fallen samples from the batch
                gi = idx[fallen]
                fell_at[gi] = ft[fallen]
                final[gi] = fs[fallen]
                outcome[gi] = FELL
                keep = ~fallen
                idx = idx[keep]
                x, v, th, w, pending = x[keep], v[keep], th[keep], w[keep], pending[keep]
                if scale is not None:
                    scale = scale[keep]
                if params:
                    P = _take_params(P, keep)
                if drive_resistance:
                    D = D.take(keep)
                if len(idx) == 0:
                    break

        # ---- the survivors
        final[idx] = np.stack([x, v, th, w], axis=1)
        inside_last = last_out[idx] < K
        st = np.where(inside_last, (last_out[idx] + 1) * T, np.nan)
        settling[idx] = st
        ok = inside_last & (st <= hold_start + 1e-9)
        outcome[idx] = np.where(ok, SETTLED, NOT_SETTLED)
        return BatchResult(
            outcome=outcome,
            fell_at=fell_at,
            settling_time=settling,
            final_state=final,
            max_abs_torque=umax,
            duration=self.duration,
            period=T,
            substeps=self.substeps,
            wall_time=time.perf_counter() - start_wall,
            cpu_time=time.process_time() - start_cpu,
            t=t_rec,
            states=states_rec,
            torque=torque_rec,
            max_abs_rate=rate_max,
        )


# ---------------------------------------------------------------------------- scenarios and samples
def regulation_scenario(
    controller: str,
    *,
    duration: float = 10.0,
    torque_limit: float | None = None,
    computation_delay: bool = False,
    slope_deg: float = 0.0,
    fall_angle_deg: float = 80.0,
    push: Push | None = None,
    plant=None,
    name: str | None = None,
) -> Scenario:
    """A regulation scenario (reference x_r = 0, θ_r from the slope) for a controller of
    ``twmr-drake compare``.

    Parameters
    ----------
    controller : str
        One of :data:`twmr_drake.control.registry.CONTROLLER_NAMES`.
    duration : float
        [s].
    torque_limit : float or None
        |u| ≤ limit [N·m] (e.g. 17.85, the hardware profile's 10 A current limit at the wheel).
    computation_delay : bool
        Apply each command one sample late.
    slope_deg, fall_angle_deg : float
        [deg].
    push : Push, optional
        A push pulse (start [s], force [N], duration [s]).
    plant : PlantConfig, optional
        The plant model (the paper's if None).
    """
    s = Scenario(
        name=name or f"regulation_{controller}",
        description=f"regulation, {controller}",
        duration=float(duration),
        slope_deg=float(slope_deg),
        initial_state=[0.0, 0.0, 0.0, 0.0],
        controller=controller_config(controller),
        reference=Regulation(),
        torque_limit=None if torque_limit is None else float(torque_limit),
        computation_delay=bool(computation_delay),
        fall_angle_deg=float(fall_angle_deg),
        push=push,
        plant=plant if plant is not None else PlantConfig(),
    )
    return validate_scenario(s)


#: Boxes of initial states [x m, ẋ m/s, θ rad, θ̇ rad/s] (half-widths, centred on the upright
#: origin) that give each controller a mix of outcomes in the nominal 100 Hz loop (found with this
#: module).
DEFAULT_BOX_HALF_WIDTHS = {
    "lqr": (1.0, 1.0, 1.3, 10.0),
    "linear_k": (0.5, 0.5, 0.5, 1.5),
    "linear_2k": (0.5, 0.5, 0.8, 2.0),
    "flc": (0.05, 0.05, 0.05, 0.2),
    "ftpc": (1.0, 1.0, 1.3, 6.0),
    "smc": (0.5, 0.5, 1.0, 3.0),
}


def default_box(controller: str) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of :data:`DEFAULT_BOX_HALF_WIDTHS` for a controller [m, m/s, rad, rad/s]."""
    if controller not in DEFAULT_BOX_HALF_WIDTHS:
        raise ValueError(
            f"unknown controller {controller!r}; known: {', '.join(DEFAULT_BOX_HALF_WIDTHS)}"
        )
    hw = np.array(DEFAULT_BOX_HALF_WIDTHS[controller], dtype=float)
    return -hw, hw


def sample_box(n: int, low, high, rng: np.random.Generator) -> np.ndarray:
    """n initial states uniform in the box [low, high] (4-vectors, [m, m/s, rad, rad/s]) -> (n,
    4)."""
    lo = np.asarray(low, dtype=float).reshape(4)
    hi = np.asarray(high, dtype=float).reshape(4)
    if np.any(hi < lo):
        raise ValueError(f"box: high {hi.tolist()} must be >= low {lo.tolist()}")
    return lo + (hi - lo) * rng.random((int(n), 4))


# ---------------------------------------------------------------------------------------- processes
_WORKER_LOOPS: dict = {}


def _worker_run(
    scenario_yaml: str,
    states,
    params,
    drive,
    substeps: int = DEFAULT_SUBSTEPS,
    criteria: SettleCriteria = SettleCriteria(),
    record: bool = False,
    motor: MotorConfig | None = None,
    push_scale=None,
) -> BatchResult:
    """Worker-process entry: rebuild the loop from YAML text (cached per process), run one chunk."""
    motor_key = None if motor is None else dataclasses.astuple(motor)
    key = (scenario_yaml, substeps, dataclasses.astuple(criteria), motor_key)
    loop = _WORKER_LOOPS.get(key)
    if loop is None:
        loop = BatchLoop(
            load_scenario_text(scenario_yaml), substeps=substeps, criteria=criteria, motor=motor
        )
        if len(_WORKER_LOOPS) > 32:
            _WORKER_LOOPS.clear()
        _WORKER_LOOPS[key] = loop
    return loop.simulate(
        states, params=params, drive_resistance=drive, push_scale=push_scale, record=record
    )


def _slice_mapping(m, sl):
    return None if not m else {k: np.asarray(v)[sl] for k, v in m.items()}


class BatchPool:
    """Worker processes for :func:`batch_simulate` (``spawn``: no Drake object crosses a process).

    Use as a context manager; each call ships the scenario as YAML text and the arrays of a chunk.
    Worker processes are started with ``spawn``: a script that uses a pool must guard its entry
    point with ``if __name__ == "__main__":`` (``python -m twmr_drake`` and the ``twmr-drake``
    script do).

    Parameters
    ----------
    workers : int
        Number of processes (default 2, this machine's cores).
    """

    def __init__(self, workers: int = 2):
        if not isinstance(workers, int) or workers < 1:
            raise ValueError(f"BatchPool: workers must be a positive integer, got {workers!r}")
        self.workers = workers
        self._executor = spawn_pool(workers)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self._executor.shutdown(wait=True, cancel_futures=True)

    def warm_up(self, scenario: Scenario) -> float:
        """Start every worker and build the scenario's loop there; returns the wall time [s]."""
        start = time.perf_counter()
        x = np.zeros((2, 4))
        list(
            self._executor.map(
                _worker_run,
                [_scenario_text(scenario)] * self.workers,
                [x] * self.workers,
                [None] * self.workers,
                [None] * self.workers,
            )
        )
        return time.perf_counter() - start

    def simulate(
        self,
        scenario: Scenario,
        initial_states,
        *,
        params=None,
        drive_resistance=None,
        push_scale=None,
        chunk: int | None = None,
        **loop_options,
    ) -> BatchResult:
        """As :meth:`BatchLoop.simulate`, split into ``chunk``-sized pieces over the workers.

        ``loop_options``: ``substeps``, ``criteria``, ``motor`` and ``record``, as for
        :func:`batch_simulate`.

        Results are in input order; they equal a one-process call up to rounding (~1e-12: numpy's
        matrix product in the fuzzy law may sum in a different order for a different array length).
        """
        X = np.asarray(initial_states, dtype=float).reshape(-1, 4)
        n = len(X)
        if (
            chunk is None
        ):  # equal chunks of at most 8192 samples, a multiple of the worker count of them
            n_chunks = self.workers * max(1, -(-n // (self.workers * 8192)))
            chunk = max(1, -(-n // n_chunks))
        text = _scenario_text(scenario)
        futures = []
        for start in range(0, n, chunk):
            sl = slice(start, min(n, start + chunk))
            futures.append(
                self._executor.submit(
                    _worker_run,
                    text,
                    X[sl],
                    _slice_mapping(params, sl),
                    _slice_mapping(drive_resistance, sl),
                    push_scale=None if push_scale is None else np.asarray(push_scale)[sl],
                    **loop_options,
                )
            )
        start_wall = time.perf_counter()
        parts = [f.result() for f in futures]
        out = BatchResult.concatenate(parts)
        out.wall_time = time.perf_counter() - start_wall
        return out


def _scenario_text(scenario: Scenario) -> str:

    return dump_scenario(validate_scenario(scenario))


def batch_simulate(
    scenario: Scenario,
    initial_states,
    *,
    substeps: int = DEFAULT_SUBSTEPS,
    criteria: SettleCriteria = SettleCriteria(),
    params=None,
    drive_resistance=None,
    record: bool = False,
    workers: int = 1,
    chunk: int = 8192,
    pool: BatchPool | None = None,
    motor: MotorConfig | None = None,
    push_scale=None,
) -> BatchResult:
    """Evaluate a scenario's closed loop from many initial states (see :class:`BatchLoop`).

    Parameters
    ----------
    scenario : Scenario
    initial_states : array_like (N, 4)
        [x m, ẋ m/s, θ rad, θ̇ rad/s].
    substeps : int
        RK4 steps per controller period.
    criteria : SettleCriteria
    params, drive_resistance : mapping of str to array (N,), optional
        Per-sample plant parameters / drive friction (:meth:`BatchLoop.simulate`).
    record : bool
        Keep the sampled trajectories.
    workers : int
        1: this process, in chunks of ``chunk`` samples (cache-friendly); more: a temporary
        :class:`BatchPool` (or pass ``pool``).
    chunk : int
        Samples per array pass.
    pool : BatchPool, optional
        Worker processes to use (not closed here).
    motor : MotorConfig, optional
        The driver's limits between command and plant (:class:`BatchLoop`).
    push_scale : array_like (N,), optional
        Per-sample factor on the scenario's push force (:meth:`BatchLoop.simulate`).

    Returns
    -------
    BatchResult
    """
    X = np.asarray(initial_states, dtype=float).reshape(-1, 4)
    if pool is not None or workers > 1:
        with contextlib.nullcontext(pool) if pool is not None else BatchPool(workers) as p:
            return p.simulate(
                scenario,
                X,
                params=params,
                drive_resistance=drive_resistance,
                push_scale=push_scale,
                substeps=int(substeps),
                criteria=criteria,
                record=record,
                motor=motor,
            )
    loop = BatchLoop(scenario, substeps=substeps, criteria=criteria, motor=motor)
    start = time.perf_counter()
    parts = []
    for s0 in range(0, max(1, len(X)), chunk):
        sl = slice(s0, s0 + chunk)
        parts.append(
            loop.simulate(
                X[sl],
                params=_slice_mapping(params, sl),
                drive_resistance=_slice_mapping(drive_resistance, sl),
                push_scale=None if push_scale is None else np.asarray(push_scale)[sl],
                record=record,
            )
        )
    out = BatchResult.concatenate(parts)
    out.wall_time = time.perf_counter() - start
    return out


# --------------------------------------------------------------------------------------- validation
def _drake_run(scenario: Scenario, x0, criteria: SettleCriteria):
    """One Drake simulation of ``scenario`` from ``x0``: (outcome code, fell_at, t, states,
    torque)."""

    s = dataclasses.replace(scenario, initial_state=[float(v) for v in x0])
    r = simulate(s, compute_metrics=False)
    name, _ = classify_result(r, criteria)
    return OUTCOMES.index(name), r.fell_at, r.t, r.state, r.torque


def _upright_samples(t, fell_at, batch_states) -> int:
    """The number of leading samples at which both runs are upright (before either fall)."""
    m = len(t) if fell_at is None else int(np.sum(t < fell_at - 1e-9))
    return min(m, int(np.sum(np.isfinite(batch_states[:, 0]))))


def cross_validate(
    n: int = 200,
    *,
    controllers: Sequence[str] = CONTROLLER_NAMES,
    seed: int = 0,
    duration: float = 10.0,
    substeps: int = DEFAULT_SUBSTEPS,
    torque_limit: float | Mapping[str, float] | None = None,
    computation_delay: bool = False,
    slope_deg: float = 0.0,
    push: Push | None = None,
    criteria: SettleCriteria = SettleCriteria(),
    boxes: Mapping | None = None,
    initial_states: Mapping | None = None,
    progress=None,
) -> dict:
    """Compare the batch evaluator with the Drake diagram on ``n`` random samples.

    Each controller's :func:`regulation_scenario` has the given slope, push, delay and torque limit
    (one number for all, or ``{name: limit}``).  Samples are spread round-robin over
    ``controllers``, each drawn uniformly from the controller's :func:`default_box` (or
    ``boxes[name] = (low, high)``), unless ``initial_states[name]`` gives them ((k, 4) or (4,) [m,
    m/s, rad, rad/s]; ``n`` then does not count).  Each is simulated by
    :func:`twmr_drake.sim.runner.simulate` (the Drake diagram, RK3 at accuracy 1e-6) and by
    :class:`BatchLoop` (one call per controller, ``record=True``).

    Returns
    -------
    dict
        ``samples``, ``agree`` (count of equal outcomes), ``agreement`` (fraction),
        ``disagreements`` (list of {controller, state, drake, batch}), ``outcomes`` (Drake's
        counts), per controller: ``max_state_error`` (max abs difference [SI] of the sampled states
        over the runs that neither fell — the stated :data:`TRAJECTORY_TOLERANCE` is what it should
        stay below), ``max_upright_state_error`` (the same over the samples before the fall of every
        run, fallen or not), ``max_torque_error`` [N·m] (neither fell), ``max_fall_time_error`` [s]
        (both fell), ``max_abs_torque`` (Drake's largest command [N·m]: equal to the limit when it
        acted); and ``within_tolerance``, ``drake_wall_s``, ``batch_wall_s``.
    """
    rng = np.random.default_rng(seed)
    controllers = list(controllers)
    if initial_states is not None:
        states = {c: np.asarray(initial_states[c], dtype=float).reshape(-1, 4) for c in controllers}
    else:
        counts = {c: len(range(i, int(n), len(controllers))) for i, c in enumerate(controllers)}
        states = {
            c: sample_box(counts[c], *(boxes or {}).get(c, default_box(c)), rng)
            for c in controllers
        }
    limits = torque_limit if isinstance(torque_limit, Mapping) else {}
    keys = ("max_state_error", "max_upright_state_error", "max_torque_error")
    keys += ("max_fall_time_error", "max_abs_torque")
    out = {
        "samples": sum(len(X) for X in states.values()),
        "agree": 0,
        "disagreements": [],
        "outcomes": {k: 0 for k in OUTCOMES},
        **{k: {} for k in keys},
        "substeps": int(substeps),
        "tolerance": TRAJECTORY_TOLERANCE,
        "drake_wall_s": 0.0,
        "batch_wall_s": 0.0,
    }
    for c in controllers:
        X = states[c]
        if not len(X):
            continue
        s = regulation_scenario(
            c,
            duration=duration,
            torque_limit=limits.get(c) if limits else torque_limit,
            computation_delay=computation_delay,
            slope_deg=slope_deg,
            push=push,
        )
        t0 = time.perf_counter()
        b = BatchLoop(s, substeps=substeps, criteria=criteria).simulate(X, record=True)
        out["batch_wall_s"] += time.perf_counter() - t0
        err = dict.fromkeys(keys, 0.0)
        for j, x0 in enumerate(X):
            t0 = time.perf_counter()
            code, fell_at, t, st, u = _drake_run(s, x0, criteria)
            out["drake_wall_s"] += time.perf_counter() - t0
            out["outcomes"][OUTCOMES[code]] += 1
            if code == int(b.outcome[j]):
                out["agree"] += 1
            else:
                out["disagreements"].append(
                    {
                        "controller": c,
                        "state": x0.tolist(),
                        "drake": OUTCOMES[code],
                        "batch": OUTCOMES[int(b.outcome[j])],
                    }
                )
            m = _upright_samples(t, fell_at, b.states[:, j])
            dx = float(np.max(np.abs(st[:m] - b.states[:m, j]))) if m else 0.0
            err["max_upright_state_error"] = max(err["max_upright_state_error"], dx)
            err["max_abs_torque"] = max(err["max_abs_torque"], float(np.max(np.abs(u))))
            if fell_at is None and not np.isfinite(b.fell_at[j]):
                du = float(np.max(np.abs(u[:m] - b.torque[:m, j])))
                err["max_state_error"] = max(err["max_state_error"], dx)
                err["max_torque_error"] = max(err["max_torque_error"], du)
            elif fell_at is not None and np.isfinite(b.fell_at[j]):
                df = abs(fell_at - float(b.fell_at[j]))
                err["max_fall_time_error"] = max(err["max_fall_time_error"], df)
            if progress is not None:
                progress(f"{c}: {j + 1}/{len(X)}")
        for k in keys:
            out[k][c] = err[k]
    out["agreement"] = out["agree"] / max(1, out["samples"])
    out["within_tolerance"] = all(
        v <= TRAJECTORY_TOLERANCE for v in out["max_state_error"].values()
    )
    return out


def integration_error_study(
    controllers: Sequence[str] = CONTROLLER_NAMES,
    initial_state=(0.1, 0.0, 0.2, 0.0),
    duration: float = 10.0,
    substeps: Sequence[int] = (1, 2, 3, 4),
    reference_substeps: int = 64,
) -> dict:
    """Max abs state error [SI] over the samples, against a converged RK4 (``reference_substeps``),
    of the Drake diagram (RK3, accuracy 1e-6) and of the batch RK4 with each substep count.

    The evidence for :data:`DEFAULT_SUBSTEPS`; for the FLC, whose nominal loop falls from larger
    tilts, the initial tilt is divided by 20.
    """

    rows = {}
    for c in controllers:
        x0 = np.array(initial_state, dtype=float)
        if c == "flc":
            x0 = x0 / 20.0
        s = dataclasses.replace(
            regulation_scenario(c, duration=duration), initial_state=x0.tolist()
        )
        truth = BatchLoop(s, substeps=reference_substeps).simulate(x0, record=True).states[:, 0]
        r = simulate(s, compute_metrics=False)
        row = {"drake": float(np.max(np.abs(r.state - truth[: len(r.t)]))), "outcome": r.status}
        for n in substeps:
            b = BatchLoop(s, substeps=n).simulate(x0, record=True).states[:, 0]
            row[f"rk4x{n}"] = float(np.max(np.abs(b - truth)))
            row[f"rk4x{n}_vs_drake"] = float(np.max(np.abs(b[: len(r.t)] - r.state)))
        rows[c] = row
    return rows


# -------------------------------------------------------------------------------------------- bench
def _montecarlo(scenario: Scenario, n: int, low, high, seed: int, criteria: SettleCriteria):
    """Drake's MonteCarloSimulation over n random initial states (serial); (states, codes, wall
    [s])."""

    lo = np.asarray(low, dtype=float)
    hi = np.asarray(high, dtype=float)
    period = scenario.controller_period
    drawn, loops, falls = [], [], []

    def random_simulator(generator):
        # The random initial state, from Drake's generator (mt19937, 32-bit draws).
        u = np.array([generator() for _ in range(4)], dtype=float) / 4294967296.0
        x0 = lo + (hi - lo) * u
        drawn.append(x0)
        # compiled_plant=False: RandomSimulation resets the context to the systems' defaults after
        # make_simulator, and only the Python TwmrPlant has the scenario's initial state as its
        # default (the C++ CompiledTwmrPlant's default state is zero).
        loop = make_closed_loop(
            dataclasses.replace(scenario, initial_state=x0.tolist()), compiled_plant=False
        )
        sim, fell = make_simulator(loop)  # integrator and fall monitor as in simulate()
        loops.append(loop)
        falls.append(fell)
        return sim

    def output(system, context):
        loop = loops[-1]
        t, st = loop.series(context, "state")
        keep = t <= scenario.duration + 1e-9
        fell = "t" in falls[-1]
        if fell:
            keep &= t <= falls[-1]["t"] + 1e-9
        code, _ = _classify_arrays(
            t[keep],
            st[keep, 0],
            st[keep, 2],
            loop.scenario.reference.position,
            loop.pendulum_reference,
            fell,
            scenario.duration,
            criteria,
        )
        return float(code)

    start = time.perf_counter()
    start_cpu = time.process_time()
    results = MonteCarloSimulation(
        make_simulator=random_simulator,
        output=output,
        final_time=scenario.duration + period * 1.0000001,
        num_samples=int(n),
        generator=RandomGenerator(int(seed)),
    )
    wall = time.perf_counter() - start
    cpu = time.process_time() - start_cpu
    codes = np.array([int(r.output) for r in results], dtype=np.int8)
    return np.array(drawn), codes, wall, cpu


def roa_bench(
    samples: int = 20000,
    montecarlo_samples: int = 40,
    *,
    controller: str = "lqr",
    seed: int = 0,
    duration: float = 10.0,
    workers: int = 2,
    substeps: int = DEFAULT_SUBSTEPS,
    criteria: SettleCriteria = SettleCriteria(),
) -> dict:
    """Throughput of the batch evaluator against Drake's MonteCarloSimulation, in the same run.

    The fast side runs ``samples`` ten-second (``duration``) trajectories from random initial states
    in the controller's :func:`default_box` on ``workers`` processes (started and warmed up before
    the clock starts; their start-up time is reported separately as ``pool_startup_s``).  The Drake
    side runs ``pydrake.systems.analysis.MonteCarloSimulation`` (serial, the binding has no
    parallelism) with a ``make_simulator`` that builds the scenario's diagram
    (:func:`~twmr_drake.sim.diagram.make_closed_loop`) per sample with a random initial state drawn
    from Drake's generator, integrator and fall monitor as in
    :func:`~twmr_drake.sim.runner.simulate`; its output is the outcome code.  ``RandomSimulation``
    resets the context to the systems' default values after ``make_simulator``, so the diagram is
    built with the Python :class:`~twmr_drake.model.plant.TwmrPlant` (``compiled_plant=False``),
    whose default state is the scenario's initial state (the C++ compiled plant's default is zero;
    it is about 2× faster).  For that reason the same states are also run serially through
    :func:`~twmr_drake.sim.runner.simulate` (compiled plant): ``simulate_traj_per_s`` and
    ``ratio_vs_simulate`` compare with that faster Drake path.  The batch evaluator then reruns
    exactly the Monte Carlo initial states, and ``outcomes_agree`` is the fraction of equal
    outcomes.

    Returns
    -------
    dict
        ``fast_traj_per_s``, ``montecarlo_traj_per_s``, ``ratio``, ``samples``, ``outcomes_agree``,
        and ``fast_traj_per_cpu_s`` (per CPU-second of the workers: the rate per free core on a
        shared machine), ``montecarlo_traj_per_cpu_s``, ``ratio_per_cpu_s``,
        ``simulate_traj_per_s``, ``ratio_vs_simulate``, ``simulate_outcomes_agree``,
        ``montecarlo_samples``, ``controller``, ``duration``, ``workers``, ``substeps``,
        ``fast_wall_s``, ``montecarlo_wall_s``, ``pool_startup_s``, ``fast_outcomes``,
        ``montecarlo_outcomes``, ``load_average``.
    """
    s = regulation_scenario(controller, duration=duration)
    lo, hi = default_box(controller)
    X = sample_box(samples, lo, hi, np.random.default_rng(seed))
    startup = 0.0
    if workers > 1:
        t0 = time.perf_counter()
        pool = BatchPool(workers)
        pool.warm_up(s)
        startup = time.perf_counter() - t0
        try:
            fast = pool.simulate(s, X, substeps=substeps, criteria=criteria)
        finally:
            pool.close()
    else:
        fast = batch_simulate(s, X, substeps=substeps, criteria=criteria)
    mc_states, mc_codes, mc_wall, mc_cpu = _montecarlo(
        s, montecarlo_samples, lo, hi, seed, criteria
    )
    check = BatchLoop(s, substeps=substeps, criteria=criteria).simulate(mc_states)
    agree = float(np.mean(check.outcome == mc_codes)) if len(mc_codes) else float("nan")
    # The same states through simulate() (C++ compiled plant, serial): the faster Drake path, for
    # reference.

    t0 = time.perf_counter()
    sim_codes = []
    for x0 in mc_states:
        r = simulate(
            dataclasses.replace(s, initial_state=[float(v) for v in x0]), compute_metrics=False
        )
        sim_codes.append(OUTCOMES.index(classify_result(r, criteria)[0]))
    sim_wall = time.perf_counter() - t0
    fast_rate = samples / fast.wall_time
    fast_cpu_rate = samples / fast.cpu_time if fast.cpu_time > 0 else math.inf
    mc_rate = montecarlo_samples / mc_wall
    sim_rate = montecarlo_samples / sim_wall if sim_wall > 0 else math.inf
    try:
        load = list(os.getloadavg())
    except OSError:
        load = None
    return {
        "fast_traj_per_s": fast_rate,
        "montecarlo_traj_per_s": mc_rate,
        "ratio": fast_rate / mc_rate,
        "samples": int(samples),
        "outcomes_agree": agree,
        "montecarlo_samples": int(montecarlo_samples),
        "controller": controller,
        "duration": float(duration),
        "workers": int(workers),
        "substeps": int(substeps),
        "fast_traj_per_cpu_s": fast_cpu_rate,
        "montecarlo_traj_per_cpu_s": montecarlo_samples / mc_cpu,
        "ratio_per_cpu_s": fast_cpu_rate / (montecarlo_samples / mc_cpu),
        "simulate_traj_per_s": sim_rate,
        "ratio_vs_simulate": fast_rate / sim_rate,
        "simulate_outcomes_agree": float(np.mean(np.array(sim_codes) == mc_codes))
        if len(mc_codes)
        else float("nan"),
        "fast_wall_s": fast.wall_time,
        "montecarlo_wall_s": mc_wall,
        "pool_startup_s": startup,
        "fast_outcomes": fast.counts(),
        "montecarlo_outcomes": {
            name: int(np.sum(mc_codes == i)) for i, name in enumerate(OUTCOMES)
        },
        "load_average": load,
    }
