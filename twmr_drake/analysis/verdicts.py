"""Robust verdicts: an experiment's agreement with the paper as a fraction of sensor-noise seeds.

A hardware profile's sensors are noisy, so one run's verdict can hang on the seed.  Every verdict
under a noisy profile is therefore taken over :data:`DEFAULT_SEEDS` (at least five) seeds, the
scenario's own seed first (that run writes the figures), and shown as the fraction of runs that
agree: "yes (5/5)", "marginal (2/5)", "no (0/5)".  This module is the one home of the rule
(:func:`verdict_class`, thresholds :data:`AGREE_AT` and :data:`DISAGREE_AT`): a verdict *agrees*
only when at least 4 of 5 runs agree.  A profile without sensor noise (``nominal``) gives the same
run for every seed; its verdict is one run, shown "yes" or "no" (:data:`ONE_RUN_REASON`).

Each verdict must also hold when the integrator is 10× tighter (:data:`TIGHTER`): the default seed
is run again at its profile's accuracy / 10 and :func:`robust_verdict` reports whether that run's
verdict matches.

The runs are plain-data tasks (:class:`RunTask`) that a worker process turns into a plain-data
result (:func:`run_metrics`): what crosses the process boundary is names, numbers and an overlay of
the profile, never a Drake object.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import time
from dataclasses import dataclass

from twmr_drake.analysis.experiments import (
    EXPERIMENTS,
    experiment_metrics,
    has_own_scenario,
    scenario_for,
)
from twmr_drake.errors import ScenarioError
from twmr_drake.hardware.overlay import apply_overlay
from twmr_drake.hardware.system import HardwareConfig, load_profile
from twmr_drake.model.serialize import jsonable
from twmr_drake.sim.runner import DEFAULT_ACCURACY, simulate

__all__ = [
    "DEFAULT_SEEDS",
    "AGREE_AT",
    "DISAGREE_AT",
    "TIGHTER",
    "ONE_RUN_REASON",
    "RunTask",
    "profile_config",
    "is_noisy",
    "default_accuracy",
    "seeds_for",
    "default_seed",
    "experiment_duration",
    "verdict_class",
    "verdict_label",
    "agrees",
    "UNRESOLVED",
    "has_displacement_push",
    "run_metrics",
    "robust_verdict",
]

#: Sensor-noise seeds per verdict under a noisy profile (``reproduce --seeds``).
DEFAULT_SEEDS = 5
#: A verdict agrees when at least this fraction of its runs agree (4/5).
AGREE_AT = 0.8
#: A verdict is "no" when at most this fraction of its runs agree (1/5); between: "marginal".
DISAGREE_AT = 0.2
#: The tolerance check runs the default seed at the profile's integrator accuracy / TIGHTER.
TIGHTER = 10.0
#: Why a noise-free profile's verdict is one run.
ONE_RUN_REASON = (
    "the nominal profile has no sensor noise (ideal sensing, no drive train): every seed gives the "
    "same run, so its verdict is that one run"
)


@dataclass(frozen=True)
class RunTask:
    """One metrics-only run: experiment ``name`` under ``profile`` (with ``overlay``, a tuple of
    (dotted path, value) pairs, merged over it) at sensor-noise ``seed`` and integrator
    ``accuracy`` (None: the profile's).  ``role`` says what the run is for ("seed", "tolerance",
    "ablation"), ``label`` names the ablation; with ``headline`` the run also keeps what the
    headline table observes of it (``reproduce`` runs a headline run that is this run once).
    ``force`` [N], given, is the force of the scenario's displacement push as another run of the
    same experiment, profile, overlay and seed solved it: the push is not solved again.  The
    solver's trials run at the profile's accuracy whatever the run's (``make_closed_loop``), so a
    tolerance run's solve would repeat its default run's exactly; ``reproduce`` passes that
    force."""

    name: str
    profile: str
    seed: int
    accuracy: float | None = None
    overlay: tuple = ()
    role: str = "seed"
    label: str = ""
    headline: bool = False
    force: float | None = None


@functools.cache
def _loaded(profile: str) -> HardwareConfig:
    """The profile as read once per process (its YAML parse is a few ms, paid once, not per run);
    callers get a copy (:func:`profile_config`) or only read it."""
    return load_profile(profile)


def profile_config(profile: str, overlay=()) -> HardwareConfig:
    """The profile ``profile`` with ``overlay`` ((path, value) pairs or a mapping) merged over
    it (a fresh object: the caller may change it)."""
    config = copy.deepcopy(_loaded(profile))
    items = dict(overlay.items() if hasattr(overlay, "items") else overlay)
    return apply_overlay(config, items) if items else config


def is_noisy(profile: str) -> bool:
    """Whether runs under ``profile`` depend on the sensor-noise seed (its sensing is on and a
    sensor's noise is switched on)."""
    hw = _loaded(profile)
    imu = hw.imu
    return bool(hw.sensing and (imu.accelerometer.noise or imu.gyro.noise))


def default_accuracy(profile: str) -> float:
    """The integrator accuracy runs under ``profile`` use (its ``integrator_accuracy``, else
    :data:`~twmr_drake.sim.runner.DEFAULT_ACCURACY`)."""
    return _loaded(profile).integrator_accuracy or DEFAULT_ACCURACY


def seeds_for(default_seed: int, count: int) -> list[int]:
    """The seeds of one verdict: the scenario's own seed, then the next ``count`` − 1."""
    if count < 1:
        raise ValueError(f"seeds: need at least one, got {count}")
    return [int(default_seed) + i for i in range(count)]


def verdict_class(passes: int, runs: int) -> str:
    """The class of a verdict: "yes" (at least :data:`AGREE_AT` of the runs agree), "no" (at most
    :data:`DISAGREE_AT`) or "marginal" (between)."""
    if runs < 1 or not 0 <= passes <= runs:
        raise ValueError(f"verdict of {passes} passes in {runs} runs")
    fraction = passes / runs
    if fraction >= AGREE_AT - 1e-12:
        return "yes"
    if fraction <= DISAGREE_AT + 1e-12:
        return "no"
    return "marginal"


def agrees(passes: int, runs: int) -> bool:
    """Whether a verdict counts as agreeing: :func:`verdict_class` is "yes" (≥ 4/5)."""
    return verdict_class(passes, runs) == "yes"


def verdict_label(passes: int, runs: int) -> str:
    """The label of a verdict: "yes (5/5)", "marginal (2/5)", "no (0/5)"; one run: "yes"/"no"."""
    if runs == 1:
        return "yes" if passes else "no"
    return f"{verdict_class(passes, runs)} ({passes}/{runs})"


@functools.cache
def experiment_duration(name: str) -> float:
    """The simulated time [s] an experiment's margin is normalized by: its scenario's duration, 0
    for one without a scenario of its own (fig18, remark1; their checks do not use it)."""
    return 0.0 if not has_own_scenario(name) else scenario_for(name).duration


@functools.cache
def default_seed(name: str) -> int:
    """The seed of an experiment's default run: its scenario's (0 for one measured on other
    scenarios' runs, whose own seeds are 0)."""
    return 0 if not has_own_scenario(name) else scenario_for(name).seed


#: The status of a run whose push, given by its displacement, could not be solved to a force (the
#: loop moves the wheel farther than asked without any push, or no force reaches it).
UNRESOLVED = "push unresolved"


def has_displacement_push(scenario) -> bool:
    """Whether the scenario's push is given by its displacement (solved per profile and seed)."""
    return scenario.push is not None and getattr(scenario.push, "displacement", None) is not None


def _unresolved(task: RunTask, started: float, exc: Exception) -> dict:
    """A run whose push could not be solved: it cannot show the paper's outcome (it disagrees,
    with the worst margin) and says why."""
    return _task_entry(
        task,
        started,
        status=UNRESOLVED,
        fell_at=None,
        metrics={},
        agrees=False,
        margin=-1.0,
        failed_checks=[f"the push could not be solved ({exc})"],
    )


def _task_entry(task: RunTask, started: float, **outcome) -> dict:
    """A task's plain-data result: what ran (name, profile, seed, accuracy, role, label, overlay),
    its ``outcome`` fields and the wall time since ``started``."""
    return {
        "name": task.name,
        "profile": task.profile,
        "seed": task.seed,
        "accuracy": task.accuracy,
        "role": task.role,
        "label": task.label,
        "overlay": [list(p) for p in task.overlay],
        **outcome,
        "wall_time_s": time.perf_counter() - started,
    }


@functools.cache
def _scenario(name: str, profile: str):
    """The experiment's shipped scenario, read once per process (callers copy it)."""
    return scenario_for(name, profile)


def run_metrics(task: RunTask, observe=None) -> dict:
    """Simulate one task (no files) and judge it: plain data (status, fall time, metrics, verdict,
    signed margin, failed checks, wall time).  An experiment measured on other scenarios' runs
    (``Experiment.evaluate``, remark1) gets the task's seed, accuracy and profile for all of
    them.  ``observe(result)``, given, adds its plain data as ``headline``."""
    exp = EXPERIMENTS[task.name]
    config = profile_config(task.profile, task.overlay)
    started = time.perf_counter()
    if exp.evaluate is not None:
        metrics, status, fell_at = exp.evaluate(
            task.profile, seed=task.seed, accuracy=task.accuracy, hardware=config
        )
    else:
        scenario = copy.deepcopy(_scenario(task.name, task.profile))
        if task.force is not None and has_displacement_push(scenario):
            push = dataclasses.replace(scenario.push, force=float(task.force), displacement=None)
            scenario = dataclasses.replace(scenario, push=push)
        try:
            result = simulate(scenario, hardware=config, seed=task.seed, accuracy=task.accuracy)
        except ScenarioError as exc:
            if not has_displacement_push(scenario):
                raise
            return _unresolved(task, started, exc)
        # result.scenario: a push given by its displacement with the force solved for this run
        metrics = experiment_metrics(task.name, result.scenario, result)
        status, fell_at = result.status, result.fell_at
    failed = exp.failed_checks(metrics, status, fell_at)
    entry = _task_entry(
        task,
        started,
        status=status,
        fell_at=fell_at,
        metrics=jsonable(metrics),
        agrees=not failed,
        margin=exp.margin(metrics, status, fell_at, experiment_duration(task.name)),
        failed_checks=failed,
    )
    if observe is not None and exp.evaluate is None:
        entry["headline"] = observe(result)
    return entry


def robust_verdict(runs: list[dict], tolerance: dict | None = None) -> dict:
    """The verdict over ``runs`` (each with "agrees", "seed", and optionally "margin"; the default
    seed first) and, with ``tolerance`` (the default seed at the tighter accuracy), whether that
    run's verdict matches the default seed's.

    Returns ``passes``, ``runs``, ``seeds``, ``per_seed`` (agrees per seed), ``margins``, ``class``
    ("yes"/"marginal"/"no"), ``label``, ``agrees`` and, with a tolerance run, ``tolerance``
    (``accuracy``, ``agrees``, ``matches``, ``margin``).
    """
    if not runs:
        raise ValueError("a verdict needs at least one run")
    passes = sum(bool(r["agrees"]) for r in runs)
    out = {
        "passes": passes,
        "runs": len(runs),
        "seeds": [r.get("seed") for r in runs],
        "per_seed": [bool(r["agrees"]) for r in runs],
        "margins": [r.get("margin") for r in runs],
        "class": verdict_class(passes, len(runs)),
        "label": verdict_label(passes, len(runs)),
        "agrees": agrees(passes, len(runs)),
    }
    if tolerance is not None:
        out["tolerance"] = {
            "accuracy": tolerance.get("accuracy"),
            "agrees": bool(tolerance["agrees"]),
            "matches": bool(tolerance["agrees"]) == bool(runs[0]["agrees"]),
            "margin": tolerance.get("margin"),
        }
    return out
