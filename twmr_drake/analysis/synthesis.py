"""Synthesis of the T–S fuzzy controller's free parameters (issue 14): a seeded, resumable search.

The structure stays the paper's (S/Z memberships (5), product AND, the weighted average (6),
Table I); searched are the numbers:

* ``rules="symmetric"`` (default): the output parameters n_1..n_8 under the skew symmetry
  τ_{17−i} = −τ_i (:attr:`~twmr_drake.control.configs.Fuzzy.output_parameters`), each in
  [−:data:`OUTPUT_BOUND`, :data:`OUTPUT_BOUND`] N·m, and the ranges m_1..m_4, log-uniform in
  :data:`RANGE_BOUNDS` (which hold the paper's, :data:`~twmr_drake.model.paper.PAPER_RANGES`):
  12 numbers;
* ``rules="all16"``: the 16 rule outputs τ_1..τ_16 free (:attr:`Fuzzy.rule_outputs`) and the
  ranges: 20 numbers.

The first three trials are the starting points (:func:`starting_points`): the vertex rule
(Section IV-B) of the paper's k (:data:`~twmr_drake.model.paper.EXPERIMENTAL_GAINS`, the
controller ``flc``) and of the LQR gains (``flc_lqr``), both with the paper's ranges, and
``flc_lqr_matched``: the vertex rule of half the LQR gains on the wide ranges
:data:`MATCHED_RANGES`, whose gain at e = 0 is the LQR's (the rule base's is twice its vertex
law's, Fig. 18) and stays within 75 % of it wherever |e_j| ≤ m_j/2, i.e. over the box and along
the LQR's own recoveries from it.  The optimizer is optuna's CMA-ES sampler (seeded with ``seed``,
started at the ``flc_lqr_matched`` point with the step :data:`SIGMA0`; the ``cmaes`` package);
``workers`` trials are asked for at a time and evaluated in parallel processes, whole.
Every trial is stored in an optuna journal file in the output directory, so a second call with the
same directory continues to the budget (the trials already run are kept, and CMA-ES restores its
state from them; the sampler's random state is not stored, so a resumed search may draw other
trials than an uninterrupted one from then on).

The loop the objectives measure (:data:`SEARCH_PROFILES`, :func:`search_motor`): the paper's
nominal plant in its sampled-data loop (100 Hz zero-order hold, ideal sensing) with the command
saturated at the hardware profile's current limit (17.85 N·m at the wheel) and, under the default
``envelope``, the driver's back-EMF voltage limit as well
(:func:`~twmr_drake.hardware.drivetrain.torque_envelope`: the torque falls to zero at the no-load
wheel rate 4.375 rad/s, 0.35 m/s), all evaluated by the batch evaluator
(:class:`~twmr_drake.analysis.batch.BatchLoop` with ``motor``).  :func:`search_hardware` is the
same condition as a Drake hardware profile (actuation on, sensing off, no backlash, no current
lag), for re-simulation in the diagram.

Objectives
----------
``roa`` (maximize)
    The fraction of :func:`roa_states` (``n_states`` states uniform in the box
    :data:`ROA_BOX_HALF_WIDTHS`, seeded) from which the loop settles within :data:`DURATION`
    (the batch evaluator's band: 2 cm, 0.01 rad over the final second), ties broken by the
    wheel's speed headroom (:func:`roa_score`): the score is the fraction less at most half a
    state's worth, so it orders trials by the fraction first and, among equal fractions, favours
    recoveries that keep the relative wheel rate |ẋ/r − θ̇| further below the motor's no-load
    rate (the box's outer states fall under every controller tried, so many trials share the top
    fraction; a recovery that runs the wheel near its no-load speed has no torque left there, and
    the hardware's drive and rolling friction take some of what the search's loop has:
    docs/synthesis/).  The fraction itself is kept beside the score (``fraction``).
``push`` (maximize)
    The largest impulse [N·s] of a 0.1 s push at t = 1 s (:func:`push_of`), from rest at the
    origin, that the loop recovers from (:func:`recovered`) for both push directions within
    :data:`PUSH_RUN`, by the push protocol :func:`push_tolerance`: a 16-ary bisection, each round
    evaluating 16 impulses of the bracket and both signs in one batch (:data:`PUSH_ROUNDS` rounds
    over [0, :data:`PUSH_MAX_IMPULSE`]).  The held-out validation
    (:mod:`twmr_drake.analysis.synthesis_eval`) measures its push tolerance in the Drake diagram
    by the same protocol and rule (bisection, one run at a time).
``tracking`` (minimize)
    The time [s] after which the wheel stays within 2 cm of x_d (:func:`tracking_time`) under
    fig16's modified reference (15) (x_d = 1.5 m), plus the penalty :data:`BACKWARD_WEIGHT` per
    metre of backward motion beyond :data:`BACKWARD_TOLERANCE` (x below its running maximum; the
    wheel must first roll back to lean the body forward, so some is unavoidable).  A run still
    outside the band at the end scores its duration plus 1 s per cm to go; a fall
    :data:`TRACKING_PENALTY`.  The batch evaluator runs constant references only, so this
    objective is one Drake diagram run (:func:`~twmr_drake.sim.runner.simulate` under
    :func:`search_hardware`) per trial.  The validation's tracking time is the same rule.

Constraints: the torque limit holds by construction (the command is saturated at it and clipped
into the envelope); a state counts as recovered only if its largest applied command is within the
limit and, under ``torque_limit`` (no voltage envelope to bound the motor speed), its relative
wheel rate |ẋ/r − θ̇| stayed at or below the motor's no-load rate while upright (rejection: the
state counts as not recovered).  Under ``envelope`` and ``rotor`` the envelope itself bounds the
speed.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import io
import json
import math
import time
import warnings
from importlib import resources
from pathlib import Path

import numpy as np
import optuna
from optuna.storages.journal import JournalFileBackend
from pydrake.common.yaml import yaml_dump_typed
from tqdm.auto import tqdm

from twmr_drake.analysis.batch import (
    SETTLED,
    BatchLoop,
    BatchPool,
    regulation_scenario,
    sample_box,
)
from twmr_drake.analysis.pool import spawn_pool
from twmr_drake.control.configs import Fuzzy, Linear
from twmr_drake.control.design import design_lqr
from twmr_drake.control.rulebase import output_parameters, rule_outputs
from twmr_drake.errors import OutputError, SweepConfigError
from twmr_drake.files import write_text
from twmr_drake.hardware.drivetrain import GearboxConfig, MotorConfig
from twmr_drake.hardware.system import HardwareConfig, load_profile
from twmr_drake.model.paper import EXPERIMENTAL_GAINS, PAPER_RANGES
from twmr_drake.model.params import TwmrParams
from twmr_drake.scenarios import Push, dump_scenario, load_scenario, validate_scenario
from twmr_drake.sim.runner import simulate

__all__ = [
    "OBJECTIVES",
    "SEARCH_PROFILES",
    "RULE_MODES",
    "ROA_BOX_HALF_WIDTHS",
    "DEFAULT_BUDGET",
    "DEFAULT_STATES",
    "search_motor",
    "search_hardware",
    "search_scenario",
    "roa_states",
    "recovered",
    "push_of",
    "push_tolerance",
    "starting_configs",
    "starting_points",
    "roa_score",
    "config_from_params",
    "evaluate",
    "synthesize",
    "controller_yaml",
]

#: The objectives and the direction optuna optimizes them in.
OBJECTIVES = {"roa": "maximize", "push": "maximize", "tracking": "minimize"}
#: The loops a search can measure (module docstring).
SEARCH_PROFILES = ("envelope", "torque_limit", "rotor")
#: What is searched: n_1..n_8 with the skew symmetry, or all 16 rule outputs.
RULE_MODES = ("symmetric", "all16")
#: Half-widths of the box of initial states [x m, ẋ m/s, θ rad, θ̇ rad/s] of the roa objective,
#: centred on the upright origin.  Chosen so that the LQR loop under the ``envelope`` profile
#: settles from 50–90 % of it (76.2 % of the default 256 states, seed 0; summary.json records it).
ROA_BOX_HALF_WIDTHS = (0.5, 0.3, 0.4, 1.0)
#: Simulated time of each regulation run [s].
DURATION = 8.0
#: Default number of search states (roa).
DEFAULT_STATES = 256
#: Default number of trials per objective (the roa default simulates about 39 000 loops of 8 s,
#: most of them in the voltage-limited periods' short steps).
DEFAULT_BUDGET = {"roa": 150, "push": 100, "tracking": 30}
#: |n_i| (or |τ_i|) ≤ this [N·m]: beyond about three times the 17.85 N·m limit a rule output only
#: saturates.
OUTPUT_BOUND = 60.0
#: The ranges m_j [m, m/s, rad, rad/s] are searched log-uniformly in these bounds: a fifth of the
#: paper's (PAPER_RANGES) up to several times what a recovery from the box reaches (the LQR's
#: reach |x| 0.66 m, |ẋ| 0.36 m/s, |θ| 0.40 rad, |θ̇| 3.3 rad/s): beyond m_j the rule base stops
#: growing in e_j, so the paper's m₄ = 0.2 rad/s (or five times it) caps the damping the rules can
#: give a falling body.
RANGE_BOUNDS = ((0.1, 2.5), (0.07, 1.75), (0.1, 2.6), (0.04, 10.0))
#: The ranges of the ``flc_lqr_matched`` starting point [m, m/s, rad, rad/s]: twice the box's
#: half-widths in x, ẋ and θ, and in θ̇ about twice the largest |θ̇| of the LQR's recoveries from
#: the box (tests/test_synthesis.py checks both against the box and a batch run).
MATCHED_RANGES = (1.0, 0.6, 0.8, 6.0)
#: CMA-ES's initial step, in the search space normalized to [0, 1] per parameter (optuna): 3.6 N·m
#: for a rule output, a factor 1.1–1.18 for a range.
SIGMA0 = 0.03
#: The push protocol (:func:`push_of`, :func:`push_tolerance`): the pulse's length and start.
PUSH_DURATION = 0.1  # [s]
PUSH_START = 1.0  # [s]
PUSH_RUN = 6.0  # [s] simulated (the push's recovery must settle by then)
PUSH_MAX_IMPULSE = 10.0  # [N·s], the top of the bisection's range
PUSH_ROUNDS = 3
PUSH_POINTS = 16
#: The tracking objective's score when the run falls [s].
TRACKING_PENALTY = 1000.0
#: Seconds added per metre of backward motion beyond :data:`BACKWARD_TOLERANCE` (penalty).
BACKWARD_WEIGHT = 100.0
TRACKING_SCENARIO = "fig16"
TRACKING_BAND = 0.02  # [m]
BACKWARD_TOLERANCE = 0.01  # [m]

_JOURNAL = "study.journal"


# --------------------------------------------------------------------------------- the loop
def _check_choice(name: str, value, options) -> None:
    if value not in options:
        raise SweepConfigError(f"{name} must be one of {', '.join(options)}, got {value!r}")


def search_motor(profile: str = "envelope") -> MotorConfig:
    """The driver and motor of a search profile: the hardware profile's motor figures with no
    current lag; the voltage limit on except under ``torque_limit``; the rotor inertia reflected
    only under ``rotor``."""
    _check_choice("profile", profile, SEARCH_PROFILES)
    motor = copy.deepcopy(load_profile("hardware").motor)
    return dataclasses.replace(
        motor,
        limit_current=True,
        current_time_constant=0.0,
        limit_voltage=profile != "torque_limit",
        reflect_rotor_inertia=profile == "rotor",
    )


def search_hardware(profile: str = "envelope") -> HardwareConfig:
    """The search profile as a Drake hardware profile (actuation: the motor of
    :func:`search_motor`; no sensing, backlash, friction or current lag)."""
    return HardwareConfig(
        actuation=True, motor=search_motor(profile), gearbox=GearboxConfig(backlash=False)
    ).validate()


def search_scenario(
    config, *, profile: str = "envelope", duration: float | None = None, push: Push | None = None
):
    """A regulation scenario (x_r = 0, flat) with controller ``config`` and the profile's torque
    limit; ``duration`` [s] (None: :data:`DURATION`)."""
    motor = search_motor(profile)
    duration = DURATION if duration is None else duration
    s = regulation_scenario(
        "flc", duration=duration, torque_limit=motor.torque_limit, push=push, name="synthesis"
    )
    return validate_scenario(dataclasses.replace(s, controller=copy.deepcopy(config)))


def roa_states(n_states: int = DEFAULT_STATES, seed: int = 0) -> np.ndarray:
    """The search states (n, 4) [m, m/s, rad, rad/s]: uniform in :data:`ROA_BOX_HALF_WIDTHS`,
    from ``numpy.random.default_rng(seed)``."""
    hw = np.asarray(ROA_BOX_HALF_WIDTHS, dtype=float)
    return sample_box(int(n_states), -hw, hw, np.random.default_rng(seed))


def recovered(outcome, max_abs_torque, max_abs_rate, motor: MotorConfig | None) -> np.ndarray:
    """The search's rule for "recovered" (module docstring), elementwise: the run settled
    (``outcome`` codes of :data:`~twmr_drake.analysis.batch.OUTCOMES`), its largest applied
    command ``max_abs_torque`` [N·m] is within the motor's torque limit and, when the motor has no
    voltage envelope, its largest relative wheel rate ``max_abs_rate`` |ẋ/r − θ̇| [rad/s] while
    upright is at most the no-load rate.  ``motor`` None (no drive model): settled alone."""
    ok = np.asarray(outcome) == SETTLED
    if motor is None:
        return ok
    if motor.torque_limit is not None:
        ok = ok & (np.asarray(max_abs_torque, float) <= motor.torque_limit + 1e-9)
    if not motor.limit_voltage:
        ok = ok & (np.asarray(max_abs_rate, float) <= motor.no_load_wheel_rate)
    return ok


def tracking_time(t, x, x_d: float) -> float | None:
    """The tracking rule: the first sample time [s] from which the wheel position ``x`` [m] stays
    within :data:`TRACKING_BAND` of ``x_d`` to the end of the run; None if it is outside at the
    end (or there are no samples)."""
    x = np.asarray(x, dtype=float)
    if not len(x):
        return None
    inside = np.abs(x - x_d) <= TRACKING_BAND
    if not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(np.asarray(t, dtype=float)[0 if outside.size == 0 else int(outside[-1]) + 1])


def push_of(impulse: float) -> Push:
    """The push of the push protocol: a :data:`PUSH_DURATION` pulse at :data:`PUSH_START` whose
    impulse F·Δt is ``impulse`` [N·s] (negative: leftward)."""
    return Push(start=PUSH_START, force=float(impulse) / PUSH_DURATION, duration=PUSH_DURATION)


def push_tolerance(
    recovered_of,
    *,
    max_impulse: float = PUSH_MAX_IMPULSE,
    points: int = PUSH_POINTS,
    rounds: int = PUSH_ROUNDS,
) -> dict:
    """The push protocol: the largest impulse [N·s] in [0, ``max_impulse``] recovered from, by a
    ``points``-ary bisection over ``rounds`` rounds (recovery is taken to be monotone in the
    impulse).

    Each round evaluates the ``points`` impulses ``lo + (hi − lo)·k/points`` (k = 1..points; once
    ``hi`` is known not to be recovered from, k < points); the first one not recovered from becomes
    ``hi``, the one before it ``lo``.  ``points=2`` is plain bisection (the Drake validation, one
    run at a time); the search evaluates :data:`PUSH_POINTS` at once in one batch.

    Parameters
    ----------
    recovered_of : callable
        ndarray (k,) of impulses [N·s], ascending → bool ndarray (k,): recovered from the push of
        each impulse in both directions (:func:`push_of`, :func:`recovered`).  A serial evaluator
        may stop at its first failure and report the rest False (only the first one counts).

    Returns
    -------
    dict
        ``impulse`` (the tolerance, ``lo``), ``bracket`` [lo, hi], ``closed`` (False: every
        impulse up to ``max_impulse`` was recovered from, the tolerance is a lower bound) and
        ``trials`` [(impulse, recovered), ...].
    """
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise SweepConfigError(f"push points must be an integer >= 2, got {points!r}")
    if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 1:
        raise SweepConfigError(f"push rounds must be an integer >= 1, got {rounds!r}")
    lo, hi, hi_failed, trials = 0.0, float(max_impulse), False, []
    for _ in range(rounds):
        k = np.arange(1, points if hi_failed else points + 1)
        grid = lo + (hi - lo) * k / points
        ok = np.asarray(recovered_of(grid), dtype=bool).reshape(-1)
        trials += [(float(g), bool(o)) for g, o in zip(grid, ok, strict=True)]
        bad = np.flatnonzero(~ok)
        if bad.size == 0:
            lo = float(grid[-1])
            if not hi_failed:  # recovered at max_impulse itself
                hi = lo
                break
            continue
        j = int(bad[0])  # the first impulse not recovered from
        lo, hi, hi_failed = (float(grid[j - 1]) if j > 0 else lo), float(grid[j]), True
    return {"impulse": lo, "bracket": [lo, hi], "closed": hi_failed, "trials": trials}


# ------------------------------------------------------------------------------- parameters
def _range_names():
    return [f"m{j + 1}" for j in range(4)]


def _output_names(rules: str):
    return (
        [f"n{i + 1}" for i in range(8)]
        if rules == "symmetric"
        else [f"tau{i + 1}" for i in range(16)]
    )


def config_from_params(params: dict, rules: str = "symmetric") -> Fuzzy:
    """The ``!Fuzzy`` config of one trial's parameters (``n1``.. or ``tau1``.., ``m1``..``m4``)."""
    _check_choice("rules", rules, RULE_MODES)
    outputs = [float(params[k]) for k in _output_names(rules)]
    ranges = [float(params[k]) for k in _range_names()]
    if rules == "symmetric":
        return Fuzzy(ranges=ranges, output_parameters=outputs)
    return Fuzzy(ranges=ranges, rule_outputs=outputs)


def _lqr_gains() -> list[float]:
    """The LQR gains of the paper's plant (Section V-A), flat ground."""
    return design_lqr(TwmrParams()).K.tolist()


def starting_configs() -> dict[str, Fuzzy]:
    """{name: ``!Fuzzy``} of the starting points (module docstring): ``flc`` (the paper's k),
    ``flc_lqr`` (the LQR gains), both on the paper's ranges, and ``flc_lqr_matched`` (half the
    LQR gains on :data:`MATCHED_RANGES`: the LQR's gain at e = 0)."""
    half_lqr = [0.5 * k for k in _lqr_gains()]
    out = {}
    for name, gains, ranges in (
        ("flc", list(EXPERIMENTAL_GAINS), PAPER_RANGES),
        ("flc_lqr", _lqr_gains(), PAPER_RANGES),
        ("flc_lqr_matched", half_lqr, MATCHED_RANGES),
    ):
        n = output_parameters(gains, ranges)
        out[name] = Fuzzy(
            ranges=[float(m) for m in ranges], output_parameters=[float(v) for v in n]
        )
    return out


def starting_points(rules: str = "symmetric") -> dict[str, dict]:
    """{name: trial parameters} of :func:`starting_configs` (``n1``.. or ``tau1``.., ``m1``..)."""
    _check_choice("rules", rules, RULE_MODES)
    out = {}
    for name, config in starting_configs().items():
        n = config.output_parameters
        values = n if rules == "symmetric" else rule_outputs(n)
        p = dict(zip(_output_names(rules), (float(v) for v in values), strict=True))
        p.update(dict(zip(_range_names(), config.ranges, strict=True)))
        out[name] = p
    return out


def _suggest(trial, rules: str) -> dict:
    p = {k: trial.suggest_float(k, -OUTPUT_BOUND, OUTPUT_BOUND) for k in _output_names(rules)}
    for k, (lo, hi) in zip(_range_names(), RANGE_BOUNDS, strict=True):
        p[k] = trial.suggest_float(k, lo, hi, log=True)
    return p


def roa_score(recovered_mask, peak_rate, no_load_rate: float) -> tuple[float, float]:
    """(score, fraction) of the roa objective (module docstring).

    ``fraction`` is the mean of ``recovered_mask``; ``score`` is ``fraction − tie/(2n)`` with
    ``tie`` ∈ [0, 1] the mean over the n states of min(1, ``peak_rate``/``no_load_rate``) for a
    recovered state (its largest relative wheel rate |ẋ/r − θ̇| [rad/s] while upright, over the
    motor's no-load rate) and 1 for any other: below one state's worth (1/n), so a higher
    fraction always scores higher, and among equal fractions more speed headroom scores higher.
    """
    ok = np.asarray(recovered_mask, dtype=bool)
    n = ok.size
    if n == 0:
        raise SweepConfigError("roa_score needs at least one state")
    if not (math.isfinite(no_load_rate) and no_load_rate > 0.0):
        raise SweepConfigError(f"roa_score: no_load_rate must be > 0 rad/s, got {no_load_rate!r}")
    used = np.nan_to_num(np.asarray(peak_rate, float) / no_load_rate, nan=1.0)
    tie = float(np.mean(np.where(ok, np.clip(used, 0.0, 1.0), 1.0)))
    fraction = float(np.mean(ok))
    return fraction - tie / (2.0 * n), fraction


# ------------------------------------------------------------------------------- objectives
class _Evaluator:
    """The objective of one search (its loop, states and worker pool)."""

    def __init__(self, objective, profile, states, workers):
        self.objective = objective
        self.profile = profile
        self.motor = search_motor(profile)
        self.states = states
        # whole trials run in parallel (synthesize); a single evaluate() may split its states
        self.pool = BatchPool(workers) if workers > 1 and objective == "roa" else None
        self.loops = 0  # trajectories simulated
        self.sim_time = 0.0  # wall time inside the simulations [s]

    def close(self):
        if self.pool is not None:
            self.pool.close()

    def _batch(self, scenario, states, push_scale=None):
        t0 = time.perf_counter()
        if self.pool is not None:
            r = self.pool.simulate(scenario, states, motor=self.motor, push_scale=push_scale)
        else:
            r = BatchLoop(scenario, motor=self.motor).simulate(states, push_scale=push_scale)
        self.sim_time += time.perf_counter() - t0
        self.loops += len(states)
        return r

    def _recovered(self, r) -> np.ndarray:
        return recovered(r.outcome, r.max_abs_torque, r.max_abs_rate, self.motor)

    def roa(self, config) -> dict:
        r = self._batch(search_scenario(config, profile=self.profile), self.states)
        ok = self._recovered(r)
        score, fraction = roa_score(ok, r.max_abs_rate, self.motor.no_load_wheel_rate)
        return {
            "score": score,
            "fraction": fraction,
            "recovered": int(ok.sum()),
            "counts": r.counts(),
        }

    def push(self, config) -> dict:
        s = search_scenario(config, profile=self.profile, push=push_of(1.0), duration=PUSH_RUN)

        def recovered_of(impulses):  # both signs of every impulse in one batch
            scales = np.r_[impulses, -impulses]  # push_of(1.0) is 1 N·s: the scale is the impulse
            r = self._batch(s, np.zeros((len(scales), 4)), push_scale=scales)
            ok = self._recovered(r)
            return ok[: len(impulses)] & ok[len(impulses) :]

        return {"score": push_tolerance(recovered_of)["impulse"]}

    def tracking(self, config) -> dict:
        s = load_scenario_named(TRACKING_SCENARIO)
        motor = self.motor
        s = dataclasses.replace(
            s, controller=copy.deepcopy(config), torque_limit=motor.torque_limit
        )
        t0 = time.perf_counter()
        r = simulate(validate_scenario(s), hardware=search_hardware(self.profile))
        self.sim_time += time.perf_counter() - t0
        self.loops += 1
        x = r.state[:, 0]
        x_d = s.reference.setpoint
        backward = float(np.max(np.maximum.accumulate(x) - x)) if len(x) else 0.0
        out = {"backward_motion": backward, "status": r.status}
        if r.status == "fell" or not len(x):
            return {"score": TRACKING_PENALTY, **out}
        reach = tracking_time(r.t, x, x_d)
        if reach is None:  # not there at the end: the duration plus 1 s per cm still to go
            reach = float(s.duration + 100.0 * abs(x[-1] - x_d))
        out["reach_time"] = reach
        excess = max(0.0, backward - BACKWARD_TOLERANCE)
        return {"score": reach + BACKWARD_WEIGHT * excess, **out}

    def __call__(self, config) -> dict:
        return getattr(self, self.objective)(config)


def load_scenario_named(name: str):
    """A built-in scenario by name (the tracking objective's fig16)."""
    return load_scenario(resources.files("twmr_drake.scenarios").joinpath(f"{name}.yaml"))


_WORKER_EVALUATORS: dict = {}


def _evaluate_in_worker(objective, profile, n_states, states_seed, config) -> dict:
    """Worker-process entry: one config's objective (the evaluator cached per process)."""
    key = (objective, profile, n_states, states_seed)
    ev = _WORKER_EVALUATORS.get(key)
    if ev is None:
        ev = _WORKER_EVALUATORS[key] = _Evaluator(
            objective, profile, roa_states(n_states, states_seed), 1
        )
    loops, sim, cpu = ev.loops, ev.sim_time, time.process_time()
    res = ev(config)
    cpu = time.process_time() - cpu
    return {**res, "_loops": ev.loops - loops, "_sim_time": ev.sim_time - sim, "_cpu": cpu}


def evaluate(
    config,
    objective: str = "roa",
    *,
    profile: str = "envelope",
    states=None,
    n_states: int = DEFAULT_STATES,
    states_seed: int = 0,
    workers: int = 1,
) -> dict:
    """One controller config's objective (module docstring): {"score", ...}.

    ``config`` is any controller config (``!Fuzzy``, ``!Linear`` …); ``states`` (n, 4) replaces
    :func:`roa_states` (``n_states``, ``states_seed``) for ``roa``.
    """
    _check_choice("objective", objective, tuple(OBJECTIVES))
    X = roa_states(n_states, states_seed) if states is None else np.asarray(states, float)
    ev = _Evaluator(objective, profile, X, workers)
    try:
        return ev(config)
    finally:
        ev.close()


# ------------------------------------------------------------------------------------ files
def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`twmr_drake.files.write_text`)."""
    write_text(path, text)


def controller_yaml(config: Fuzzy, comment: str = "") -> str:
    """A ``!Fuzzy`` config's fields as YAML (the format of ``control/synthesized/*.yaml``), with
    ``comment`` lines on top; ``gains`` is left out when the outputs are explicit."""
    text = yaml_dump_typed(config)
    if config.output_parameters is not None or config.rule_outputs is not None:
        text = "".join(line for line in text.splitlines(True) if not line.startswith("gains:"))
    head = "".join(f"# {line}\n" if line else "#\n" for line in comment.splitlines())
    return head + text


def _trial_rows(study, rules):
    names = _output_names(rules) + _range_names()
    rows = []
    for t in study.trials:
        rows.append(
            {
                "number": t.number,
                "state": t.state.name,
                "score": t.value,
                "fraction": t.user_attrs.get("fraction"),
                "start": t.user_attrs.get("start"),
                "wall_s": t.user_attrs.get("wall_s"),
                **{k: t.params.get(k) for k in names},
            }
        )
    return rows


def _write_history(out: Path, rows) -> None:
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    _write_atomic(out / "trials.csv", buf.getvalue())
    _write_atomic(out / "trials.json", json.dumps(rows, indent=1) + "\n")


# ----------------------------------------------------------------------------------- search
def _storage(out: Path | None):
    if out is None:
        return None
    return optuna.storages.JournalStorage(JournalFileBackend(str(out / _JOURNAL)))


def synthesize(
    objective: str = "roa",
    *,
    profile: str = "envelope",
    budget: int | None = None,
    seed: int = 0,
    n_states: int = DEFAULT_STATES,
    states_seed: int = 0,
    rules: str = "symmetric",
    out=None,
    workers: int = 1,
    progress: bool = True,
) -> dict:
    """Search the FLC's free parameters for ``objective`` (module docstring).

    Parameters
    ----------
    objective : {"roa", "push", "tracking"}
    profile : {"envelope", "torque_limit", "rotor"}
        The loop measured (:func:`search_motor`).
    budget : int, optional
        Number of trials in all (default :data:`DEFAULT_BUDGET`); with ``out`` holding a study of
        the same settings, only the missing trials run.
    seed : int
        The TPE sampler's seed.
    n_states, states_seed : int
        The roa objective's states (:func:`roa_states`).
    rules : {"symmetric", "all16"}
    out : path, optional
        Directory for the journal (resume), trials.csv / trials.json (every trial, rewritten after
        each) and the winner's files (written by the caller, e.g. ``twmr-drake synthesize``).
    workers : int
        Processes for the roa objective's batches (:class:`~twmr_drake.analysis.batch.BatchPool`).
    progress : bool
        A tqdm progress bar over the trials (stderr).

    Returns
    -------
    dict
        ``objective``, ``direction``, ``profile``, ``rules``, ``budget``, ``seed``, ``n_states``,
        ``states_seed``, ``box`` (half-widths), ``duration``, ``trials`` (count), ``new_trials``,
        ``winner`` (the ``!Fuzzy`` config), ``winner_params``, ``winner_trial``, ``winner_score``,
        ``baselines`` ({name: score} of ``flc``, ``flc_lqr`` and ``lqr`` on the same objective and
        states), ``wall_time_s``, ``simulation_wall_s``, ``loops`` and ``loops_per_s`` (trajectories
        simulated per wall second inside the simulations, this call only), ``rows`` (the trial
        history).
    """
    _check_choice("objective", objective, tuple(OBJECTIVES))
    _check_choice("profile", profile, SEARCH_PROFILES)
    _check_choice("rules", rules, RULE_MODES)
    budget = DEFAULT_BUDGET[objective] if budget is None else int(budget)
    for name, value, low in (("budget", budget, 1), ("n_states", n_states, 1)):
        if not isinstance(value, (int, np.integer)) or value < low:
            raise SweepConfigError(f"{name} must be an integer >= {low}, got {value!r}")
    for name, value in (("seed", seed), ("states_seed", states_seed)):
        if not isinstance(value, (int, np.integer)) or value < 0:
            raise SweepConfigError(f"{name} must be a non-negative integer, got {value!r}")
    start = time.perf_counter()
    settings = {
        "objective": objective,
        "profile": profile,
        "rules": rules,
        "seed": int(seed),
        "n_states": int(n_states),
        "states_seed": int(states_seed),
        "box": list(ROA_BOX_HALF_WIDTHS),
        "duration": DURATION,
    }
    out = None if out is None else Path(out)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        # x0 and sigma0 are deprecated since optuna 4.9 (removed in 6: pyproject pins < 6)
        warnings.simplefilter("ignore", FutureWarning)
        sampler = optuna.samplers.CmaEsSampler(
            x0=starting_points(rules)["flc_lqr_matched"],
            sigma0=SIGMA0,
            seed=int(seed),
            warn_independent_sampling=False,
        )
    study = optuna.create_study(
        study_name="synthesize",
        storage=_storage(out),
        direction=OBJECTIVES[objective],
        sampler=sampler,
        load_if_exists=True,
    )
    stored = study.user_attrs.get("settings")
    if stored is None:
        for k, v in settings.items():
            study.set_user_attr(k, v)
        study.set_user_attr("settings", settings)
        for name, p in starting_points(rules).items():
            study.enqueue_trial(p, user_attrs={"start": name})
    elif stored != settings:
        differ = ", ".join(k for k in settings if stored.get(k) != settings[k])
        raise OutputError(
            f"{out}: holds a search with other settings ({differ}); use another --out directory"
        )
    # Trials that a previous, interrupted call asked for but never told are failed (resume).
    for t in study.trials:
        if t.state == optuna.trial.TrialState.RUNNING:
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    remaining = new_trials = max(0, budget - len(done))
    bar = tqdm(
        total=budget,
        initial=len(done),
        desc=f"synthesize {objective}",
        disable=None if progress else True,  # None: off when stderr is not a terminal
    )
    key = (objective, profile, int(n_states), int(states_seed))
    executor = spawn_pool(workers) if workers > 1 else None
    stats = {"loops": 0, "sim_time": 0.0, "cpu": 0.0}

    def evaluate_all(configs) -> list[dict]:
        """The objective of each config: one per worker process at a time (whole trials in
        parallel, the sampler asked for ``workers`` trials at once), or in this process."""
        if executor is None:
            results = [_evaluate_in_worker(*key, c) for c in configs]
        else:
            futures = [executor.submit(_evaluate_in_worker, *key, c) for c in configs]
            results = [f.result() for f in futures]
        for r in results:
            stats["loops"] += r.pop("_loops")
            stats["sim_time"] += r.pop("_sim_time")
            stats["cpu"] += r.pop("_cpu")
        return results

    try:
        while remaining > 0:
            t0 = time.perf_counter()
            trials = [study.ask() for _ in range(min(max(1, workers), remaining))]
            configs = [config_from_params(_suggest(t, rules), rules) for t in trials]
            results = evaluate_all(configs)
            wall = time.perf_counter() - t0
            for trial, res in zip(trials, results, strict=True):
                trial.set_user_attr("wall_s", wall)
                for k, v in res.items():
                    if k != "score":
                        trial.set_user_attr(k, v)
                study.tell(trial, res["score"])
            remaining -= len(trials)
            bar.update(len(trials))
            bar.set_postfix(best=f"{study.best_value:.4g}")
            if out is not None:
                _write_history(out, _trial_rows(study, rules))
        starts = starting_configs()
        names = (*starts, "lqr")
        scores = evaluate_all([*starts.values(), Linear(gains=None)])
        baselines = {n: r["score"] for n, r in zip(names, scores, strict=True)}
        fractions = {n: r.get("fraction") for n, r in zip(names, scores, strict=True)}
    finally:
        bar.close()
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    sign = -1.0 if OBJECTIVES[objective] == "maximize" else 1.0
    best = min(complete, key=lambda t: (sign * t.value, t.number))
    rows = _trial_rows(study, rules)
    if out is not None:
        _write_history(out, rows)
    sim = stats["sim_time"]
    return {
        **settings,
        "direction": OBJECTIVES[objective],
        "budget": budget,
        "trials": len(complete),
        "new_trials": new_trials,
        "winner": config_from_params(best.params, rules),
        "winner_params": dict(best.params),
        "winner_trial": best.number,
        "winner_score": float(best.value),
        # roa: the settled fraction behind the score (the score breaks its ties)
        "winner_fraction": best.user_attrs.get("fraction"),
        "baselines": baselines,
        "baseline_fractions": fractions,
        "wall_time_s": time.perf_counter() - start,
        "simulation_wall_s": sim,
        "loops": stats["loops"],
        "workers": int(workers),
        # trajectories per second of one process's simulation time (the workers run in parallel)
        "loops_per_s": stats["loops"] / sim if sim > 0 else math.nan,
        "loops_per_wall_s": stats["loops"] / (time.perf_counter() - start),
        # CPU seconds of the evaluations (all processes): what the search costs on free cores
        "cpu_time_s": stats["cpu"],
        "loops_per_cpu_s": stats["loops"] / stats["cpu"] if stats["cpu"] > 0 else math.nan,
        "rows": rows,
    }


def winner_scenario_yaml(result: dict) -> str:
    """The winner as a scenario (regulation under the search's torque limit) loadable by
    :func:`twmr_drake.scenarios.load_scenario`, its controller the ``!Fuzzy`` winner."""
    s = search_scenario(result["winner"], profile=result["profile"])
    s = dataclasses.replace(
        s,
        name=f"flc_synth_{result['objective']}",
        description=f"FLC found by twmr-drake synthesize --objective {result['objective']}",
    )
    return dump_scenario(s)


def summary_dict(result: dict, *, command: str = "") -> dict:
    """The JSON-ready summary of a :func:`synthesize` result (everything but the trial rows)."""
    skip = {"rows", "winner"}
    out = {k: v for k, v in result.items() if k not in skip}
    out["winner"] = dataclasses.asdict(result["winner"])
    out["command"] = command
    return out


def write_summary(summary: dict, out) -> None:
    """Write ``summary.json`` in ``out`` (atomically)."""
    _write_atomic(Path(out) / "summary.json", json.dumps(summary, indent=1) + "\n")


def _result_line(result: dict) -> str:
    """The winner's score against the paper's FLC and the LQR on the same objective and states;
    for roa their settled fractions, beside the winner's score (which breaks the fraction's
    ties)."""
    fractions = result.get("baseline_fractions") or {}
    if result.get("winner_fraction") is not None and fractions.get("lqr") is not None:
        return (
            f"roa: settled fraction {result['winner_fraction']:.6g}, score "
            f"{result['winner_score']:.6g} (trial {result['winner_trial']} of {result['trials']}; "
            f"settled fractions: paper FLC {fractions['flc']:.6g}, LQR {fractions['lqr']:.6g})"
        )
    base = result["baselines"]
    return (
        f"{result['objective']} = {result['winner_score']:.6g} (trial {result['winner_trial']} of "
        f"{result['trials']}; paper FLC {base['flc']:.6g}, LQR {base['lqr']:.6g})"
    )


def write_outputs(result: dict, out, *, command: str = "") -> dict:
    """Write the winner (``winner.yaml``: a scenario, ``controller.yaml``: the ``!Fuzzy`` fields)
    and ``summary.json`` in ``out``; returns the summary."""
    out = Path(out)
    summary = summary_dict(result, command=command)
    comment = (
        f"Produced by: {command}\n{_result_line(result)} under the '{result['profile']}' search "
        "profile (twmr_drake/analysis/synthesis.py)."
    )
    _write_atomic(out / "controller.yaml", controller_yaml(result["winner"], comment))
    _write_atomic(out / "winner.yaml", winner_scenario_yaml(result))
    write_summary(summary, out)
    return summary
