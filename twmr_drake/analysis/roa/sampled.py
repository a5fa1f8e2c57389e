"""Sampled region-of-attraction maps of the 100 Hz closed loops: outcomes over grids and random
samples.

A certificate (:mod:`twmr_drake.analysis.roa.certificates`) proves a region for the *continuous*
loop; a sampled map shows what the real sampled-data loop does from each initial state: every grid
point (or random sample) is simulated for ``duration`` seconds and classified as ``settled``,
``not_settled`` or ``fell`` (:mod:`twmr_drake.analysis.batch`, whose rule is: upright, and within 2
cm / 0.01 rad of the target during the last second).

Slices (the other two coordinates held at ``base_state``, the upright origin by default):

* ``theta_thetadot``: θ₀ [rad] × θ̇₀ [rad/s] at x₀ = ẋ₀ = 0;
* ``x_theta``: x₀ [m] × θ₀ [rad] at ẋ₀ = θ̇₀ = 0.

Backends: the nominal model runs on :func:`twmr_drake.analysis.batch.batch_simulate` (vectorized,
thousands of trajectories per second); a hardware profile (sensors, estimator, motor current limit,
backlash: effects that exist only in the Drake diagram) runs :func:`twmr_drake.sim.runner.simulate`
per point (tens of trajectories per second at best: use small grids, e.g. 9 × 9).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twmr_drake import files
from twmr_drake.analysis import batch
from twmr_drake.analysis.batch import OUTCOMES, SettleCriteria
from twmr_drake.control.registry import SELECTABLE_CONTROLLER_NAMES
from twmr_drake.hardware.system import load_profile
from twmr_drake.model.plant import STATE_NAMES, STATE_UNITS
from twmr_drake.model.serialize import json_text
from twmr_drake.sim.runner import simulate

__all__ = [
    "SLICES",
    "SLICE_HALF_WIDTHS",
    "RoaMap",
    "SampleMap",
    "slice_axes",
    "grid_map",
    "random_map",
    "controller_maps",
    "save_json",
]

_SETTLE = SettleCriteria()  # the default settling rule

#: The two standard slices: name → (horizontal state index, vertical state index).
SLICES = {"theta_thetadot": (2, 3), "x_theta": (0, 2)}
#: Half-widths of the slice ranges per controller [m, m/s, rad, rad/s] (θ stops short of the 80°
#: fall angle); chosen so that each map shows the controller's boundary where it has one (the FLC's
#: is close to the origin).
SLICE_HALF_WIDTHS = {c: (3.0, 2.0, 1.35, 12.0) for c in SELECTABLE_CONTROLLER_NAMES} | {
    "flc": (0.6, 0.4, 0.15, 0.8)
}


def slice_axes(slice_name: str) -> tuple[int, int]:
    """(i, j) state indices of a named slice (:data:`SLICES`)."""
    if slice_name not in SLICES:
        raise ValueError(f"unknown slice {slice_name!r}; known: {', '.join(SLICES)}")
    return SLICES[slice_name]


@dataclass
class RoaMap:
    """Outcomes over a grid in one plane of the state space.

    Attributes
    ----------
    controller, profile : str
    slice_name : str
        Key of :data:`SLICES` (or "custom").
    axes : tuple of int
        State indices (i, j) of the horizontal and vertical axes.
    xs, ys : ndarray
        Grid coordinates along the axes [units of :data:`STATE_UNITS`].
    base_state : ndarray (4,)
        The state the other coordinates are held at.
    outcome : ndarray (len(ys), len(xs)) of int8
        Codes into :data:`twmr_drake.analysis.batch.OUTCOMES`; ``outcome[r, c]`` is the point
        (xs[c], ys[r]).
    fell_at, settling_time : ndarray like ``outcome``
        [s], NaN where not applicable.
    duration : float
        [s].
    torque_limit : float or None
        [N·m] (the controller's saturation; a hardware profile adds its own current limit).
    computation_delay : bool
    method : str
        "batch" (vectorized nominal model) or "drake" (the diagram, per point).
    wall_time : float
        [s].
    criteria : dict
        The settling rule.
    """

    controller: str
    profile: str
    slice_name: str
    axes: tuple
    xs: np.ndarray
    ys: np.ndarray
    base_state: np.ndarray
    outcome: np.ndarray
    fell_at: np.ndarray
    settling_time: np.ndarray
    duration: float
    torque_limit: float | None
    computation_delay: bool
    method: str
    wall_time: float
    criteria: dict = field(default_factory=dict)

    @property
    def axis_labels(self) -> tuple[str, str]:
        i, j = self.axes
        return f"{STATE_NAMES[i]}0 [{STATE_UNITS[i]}]", f"{STATE_NAMES[j]}0 [{STATE_UNITS[j]}]"

    def fractions(self) -> dict:
        """Fraction of grid points per outcome."""
        n = self.outcome.size
        return {name: float(np.sum(self.outcome == code)) / n for code, name in enumerate(OUTCOMES)}

    def states(self) -> np.ndarray:
        """The initial states of the grid points, (len(ys)·len(xs), 4), row-major like
        ``outcome``."""
        return _grid_states(self.axes, self.xs, self.ys, self.base_state)

    def to_dict(self) -> dict:
        """JSON-ready (NaN → None)."""

        def arr(a):
            return [
                [None if not np.isfinite(v) else float(v) for v in row]
                for row in np.asarray(a, float)
            ]

        return {
            "controller": self.controller,
            "profile": self.profile,
            "slice": self.slice_name,
            "axes": [STATE_NAMES[i] for i in self.axes],
            "units": [STATE_UNITS[i] for i in self.axes],
            "xs": [float(v) for v in self.xs],
            "ys": [float(v) for v in self.ys],
            "base_state": [float(v) for v in self.base_state],
            "outcome_names": list(OUTCOMES),
            "outcome": np.asarray(self.outcome, int).tolist(),
            "fell_at": arr(self.fell_at),
            "settling_time": arr(self.settling_time),
            "fractions": self.fractions(),
            "duration": self.duration,
            "torque_limit": self.torque_limit,
            "computation_delay": self.computation_delay,
            "method": self.method,
            "wall_time": self.wall_time,
            "criteria": dict(self.criteria),
        }

    @classmethod
    def from_dict(cls, d: dict) -> RoaMap:
        """Inverse of :meth:`to_dict`."""

        def arr(a):
            return np.array([[np.nan if v is None else v for v in row] for row in a], dtype=float)

        axes = tuple(STATE_NAMES.index(a) for a in d["axes"])
        return cls(
            controller=d["controller"],
            profile=d["profile"],
            slice_name=d["slice"],
            axes=axes,
            xs=np.asarray(d["xs"], float),
            ys=np.asarray(d["ys"], float),
            base_state=np.asarray(d["base_state"], float),
            outcome=np.asarray(d["outcome"], np.int8),
            fell_at=arr(d["fell_at"]),
            settling_time=arr(d["settling_time"]),
            duration=float(d["duration"]),
            torque_limit=d["torque_limit"],
            computation_delay=bool(d["computation_delay"]),
            method=d["method"],
            wall_time=float(d["wall_time"]),
            criteria=dict(d.get("criteria", {})),
        )


@dataclass
class SampleMap:
    """Outcomes of random initial states (uniform in a box)."""

    controller: str
    profile: str
    states: np.ndarray  # (N, 4) [m, m/s, rad, rad/s]
    outcome: np.ndarray  # (N,) int8 codes
    fell_at: np.ndarray  # (N,) [s]
    low: np.ndarray
    high: np.ndarray
    seed: int
    duration: float
    method: str
    wall_time: float

    def fractions(self) -> dict:
        n = max(1, len(self.outcome))
        return {name: float(np.sum(self.outcome == code)) / n for code, name in enumerate(OUTCOMES)}

    def to_dict(self) -> dict:
        return {
            "controller": self.controller,
            "profile": self.profile,
            "states": self.states.tolist(),
            "outcome": np.asarray(self.outcome, int).tolist(),
            "outcome_names": list(OUTCOMES),
            "fell_at": [None if not np.isfinite(v) else float(v) for v in self.fell_at],
            "low": self.low.tolist(),
            "high": self.high.tolist(),
            "seed": self.seed,
            "duration": self.duration,
            "method": self.method,
            "wall_time": self.wall_time,
            "fractions": self.fractions(),
        }


def _grid_states(axes, xs, ys, base_state) -> np.ndarray:
    i, j = axes
    X, Y = np.meshgrid(xs, ys)  # (len(ys), len(xs))
    states = np.tile(np.asarray(base_state, float), (X.size, 1))
    states[:, i] = X.ravel()
    states[:, j] = Y.ravel()
    return states


def _evaluate(
    controller: str,
    states: np.ndarray,
    *,
    profile: str = "nominal",
    duration: float = 10.0,
    torque_limit: float | None = None,
    computation_delay: bool = False,
    criteria: SettleCriteria = _SETTLE,
    scenario=None,
    pool=None,
    seed: int = 0,
    progress=None,
    motor=None,
):
    """(outcome codes, fell_at, settling_time, info) for initial states (N, 4); ``motor`` (a
    :class:`~twmr_drake.hardware.drivetrain.MotorConfig`, batch evaluator only) clips the command
    into the drive's torque–speed envelope.

    ``info`` holds the map fields that describe the run: profile, duration, torque_limit,
    computation_delay, criteria (a dict), method ("batch" or "drake") and wall_time [s].
    """
    start = time.perf_counter()
    info = dict(
        profile=profile or "nominal",
        duration=float(duration),
        torque_limit=torque_limit,
        computation_delay=bool(computation_delay),
        criteria=dataclasses.asdict(criteria),
    )
    if scenario is None:
        scenario = batch.regulation_scenario(
            controller,
            duration=duration,
            torque_limit=torque_limit,
            computation_delay=computation_delay,
        )
    if motor is not None and profile not in (None, "nominal"):
        raise ValueError("grid_map: motor applies to the batch evaluator (profile nominal) only")
    run = _outcomes(scenario, states, profile, criteria, pool, seed, progress, motor)
    codes, fell, settle, info["method"] = run
    info["wall_time"] = time.perf_counter() - start
    return codes, fell, settle, info


def _outcomes(s, states, profile, criteria, pool, seed, progress, motor=None):
    """(outcome codes, fell_at, settling_time, method) of scenario s from initial states."""
    if profile in (None, "nominal"):
        r = batch.batch_simulate(s, states, criteria=criteria, pool=pool, motor=motor)
        return r.outcome, r.fell_at, r.settling_time, "batch"

    hw = load_profile(profile)
    n = len(states)
    codes = np.empty(n, dtype=np.int8)
    fell = np.full(n, np.nan)
    settle = np.full(n, np.nan)
    for k, x0 in enumerate(states):
        sk = dataclasses.replace(s, initial_state=[float(v) for v in x0], seed=int(seed) + k)
        res = simulate(sk, hardware=hw, compute_metrics=False)
        name, ts = batch.classify_result(res, criteria)
        codes[k] = OUTCOMES.index(name)
        if res.fell_at is not None:
            fell[k] = res.fell_at
        if ts is not None:
            settle[k] = ts
        if progress is not None:
            progress(k + 1, n)
    return codes, fell, settle, "drake"


def grid_map(
    controller: str,
    slice_name: str = "theta_thetadot",
    *,
    n: int = 41,
    ranges: Sequence[Sequence[float]] | None = None,
    base_state=None,
    **run,
) -> RoaMap:
    """Outcomes over an n × n grid in a slice of the initial-state space.

    Parameters
    ----------
    controller : str
        A controller of ``twmr-drake compare`` (lqr, linear_k, linear_2k, flc, ftpc, smc).
    slice_name : str
        ``theta_thetadot`` or ``x_theta`` (:data:`SLICES`).
    n : int
        Points per axis (an odd n puts a point on the origin).
    ranges : ((lo, hi), (lo, hi)), optional
        Axis ranges [units of the axes]; default ± :data:`SLICE_HALF_WIDTHS` of the controller.
    base_state : array_like (4,), optional
        The state the other two coordinates are held at (default zeros).
    profile : str
        "nominal" (batch evaluator) or a hardware profile name/path (Drake diagram per point).
    duration : float
        Simulated time per point [s].
    torque_limit : float or None
        Controller saturation [N·m].
    computation_delay : bool
    criteria : SettleCriteria
    motor : MotorConfig, optional
        The drive's torque–speed envelope on the batch evaluator's command (profile nominal).
    scenario : Scenario, optional
        Use this regulation scenario instead of
        :func:`twmr_drake.analysis.batch.regulation_scenario`.
    pool : BatchPool, optional
        Worker processes for the batch evaluator.
    progress : callable(done, total), optional
        Called after each Drake run (hardware profiles).
    """
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"grid_map: n must be an integer >= 2, got {n!r}")
    axes = slice_axes(slice_name)
    if ranges is None:
        hw = SLICE_HALF_WIDTHS.get(controller)
        if hw is None:
            raise ValueError(
                f"grid_map: no default ranges for controller {controller!r}; pass ranges"
            )
        ranges = [(-hw[axes[0]], hw[axes[0]]), (-hw[axes[1]], hw[axes[1]])]
    (x0, x1), (y0, y1) = ranges
    xs = np.linspace(float(x0), float(x1), int(n))
    ys = np.linspace(float(y0), float(y1), int(n))
    base = np.zeros(4) if base_state is None else np.asarray(base_state, dtype=float).reshape(4)
    codes, fell, settle, info = _evaluate(controller, _grid_states(axes, xs, ys, base), **run)
    shape = (len(ys), len(xs))
    return RoaMap(
        controller=controller,
        slice_name=slice_name,
        axes=axes,
        xs=xs,
        ys=ys,
        base_state=base,
        outcome=codes.reshape(shape),
        fell_at=fell.reshape(shape),
        settling_time=settle.reshape(shape),
        **info,
    )


def random_map(
    controller: str,
    n: int = 2000,
    *,
    low=None,
    high=None,
    seed: int = 0,
    **run,
) -> SampleMap:
    """Outcomes of n random initial states, uniform in a box (default
    :func:`twmr_drake.analysis.batch.default_box`).

    ``run``: profile, duration, torque_limit, computation_delay, criteria, pool and progress, as
    for :func:`grid_map`; ``seed`` also seeds the hardware runs.
    """
    if low is None or high is None:
        lo, hi = batch.default_box(controller)
        low = lo if low is None else low
        high = hi if high is None else high
    low = np.asarray(low, float).reshape(4)
    high = np.asarray(high, float).reshape(4)
    states = batch.sample_box(n, low, high, np.random.default_rng(seed))
    codes, fell, _, info = _evaluate(controller, states, seed=seed, **run)
    kept = {key: info[key] for key in ("profile", "duration", "method", "wall_time")}
    fields = dict(states=states, outcome=codes, fell_at=fell, low=low, high=high, seed=int(seed))
    return SampleMap(controller, **fields, **kept)


def controller_maps(
    controllers: Sequence[str],
    slice_name: str = "theta_thetadot",
    *,
    n: int = 41,
    ranges=None,
    **kwargs,
) -> dict:
    """{controller: RoaMap} on one common grid (``ranges`` default: the widest of the
    controllers')."""
    axes = slice_axes(slice_name)
    if ranges is None:
        hw = np.max([SLICE_HALF_WIDTHS[c] for c in controllers], axis=0)
        ranges = [(-hw[axes[0]], hw[axes[0]]), (-hw[axes[1]], hw[axes[1]])]
    return {c: grid_map(c, slice_name, n=n, ranges=ranges, **kwargs) for c in controllers}


def save_json(maps, path) -> None:
    """Write maps (a RoaMap, a list, or a dict of them) as JSON (NaN-free)."""

    if isinstance(maps, RoaMap):
        data = maps.to_dict()
    elif isinstance(maps, dict):
        data = {k: v.to_dict() for k, v in maps.items()}
    else:
        data = [m.to_dict() for m in maps]
    files.write_text(Path(path), json_text(data, indent=1))
