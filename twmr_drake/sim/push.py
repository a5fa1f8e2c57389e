"""A push given by its effect: the force of a fixed-duration pulse that moves the wheel a given
distance, solved under the model profile and the noise seed being run.

The paper gives its push by what it did ("we push the 2WMR to the right about 0.15 m", Fig. 8), not
by a force, and one force moves the robot very differently under different controllers and profiles.
A scenario may therefore give ``push: {start, displacement, duration}``
(:class:`twmr_drake.scenarios.Push`); :func:`~twmr_drake.sim.diagram.make_closed_loop` then calls
:func:`resolve_push` before it builds anything, so the diagram, the batch evaluator and the logs
only ever see a plain force push.

The push displacement is :func:`twmr_drake.sim.metrics.push_displacement`:
``max |x(t) − x(start)|`` over ``start <= t <= start + window`` (``Push.window``, 3 s by
default; not past the run's end), x the true wheel position [m] sampled at the controller's
instants: the same metric every run with a push reports (``push_displacement``).

How it is solved (:func:`solve_push`; :func:`resolve_push` returns its scenario):

* one closed loop is built with a placeholder force and its run from t = 0 is advanced to the
  sample instant t_{k−1} = t_k − T, t_k the last sample instant at or before the push start (nothing
  before the push depends on its force);
* a copy of that run's context is advanced half a period, to the middle of [t_{k−1}, t_k], where no
  event falls: the trials' branch point (a fresh simulator's first step there is the half period
  the run itself would take unless its error control had just shrunk the step; its initialization
  logs the sample t_{k−1} again, which the trials' measure drops);
* each trial clones that context, sets the push's force (``TrajectorySource.UpdateTrajectory``),
  simulates only the window ``[start, start + window]`` and measures the displacement (a fall counts
  as an infinite displacement).  A trial stops as soon as the samples logged so far travel farther
  than target + tolerance: the bisection then only needs to know that the force is too strong, and
  the rest of the window could only make the displacement larger;
* :func:`bisect_force` brackets the target from 0 N by doubling from 1 N (at most to
  :data:`MAX_FORCE`), then bisects to within the tolerance :func:`push_tolerance`
  (max(2 mm, 1 % of the target)), in at most :data:`MAX_TRIALS` trials.  A displacement that no
  force in [0, MAX_FORCE] gives within the tolerance raises :class:`ScenarioError` naming
  ``push.displacement``.

The trials use the integrator settings of :func:`twmr_drake.sim.runner.simulate` (the profile's
accuracy).  The full run is the run paused at t_{k−1}, its push set to the solved force, continued
(:func:`solve_push` hands it over; ``make_closed_loop`` and ``simulate`` continue it): a Drake
``Simulator`` that stops at a sample instant and goes on takes the very steps of one that never
stopped (steps end at every sample instant anyway), so the full run is bit for bit the run from
t = 0 that a loop built afresh from the resolved scenario gives (tested), without simulating
[0, t_{k−1}] twice.  Its ``push_displacement`` matches the solver's to the integrator's accuracy,
far inside the tolerance (tested).
"""

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import InitializeParams

from twmr_drake.errors import ScenarioError
from twmr_drake.scenarios import PushResolution, Scenario
from twmr_drake.sim.integrator import integrator_accuracy, make_simulator
from twmr_drake.sim.metrics import push_displacement

__all__ = [
    "ABSOLUTE_TOLERANCE",
    "RELATIVE_TOLERANCE",
    "INITIAL_FORCE",
    "MAX_FORCE",
    "MAX_TRIALS",
    "FORCE_RESOLUTION",
    "ForceSolution",
    "push_tolerance",
    "bisect_force",
    "profile_label",
    "PausedRun",
    "PushSolution",
    "solve_push",
    "resolve_push",
]

#: The solved force's displacement is within max(ABSOLUTE_TOLERANCE, RELATIVE_TOLERANCE · target).
ABSOLUTE_TOLERANCE = 0.002  # [m]
RELATIVE_TOLERANCE = 0.01
#: The bracket grows by doubling from this force [N] ...
INITIAL_FORCE = 1.0
#: ... up to this one [N] (a 0.1 s pulse of 100 N is a 10 N·s blow, far beyond a push by hand).
MAX_FORCE = 100.0
#: At most this many simulated trials (each one window long).
MAX_TRIALS = 40
#: Bisection stops (the target being unreachable) when the bracket is narrower than this [N].
FORCE_RESOLUTION = 1e-3

_FIELD = "push.displacement"


@dataclass
class ForceSolution:
    """What :func:`bisect_force` found."""

    force: float  # [N]
    achieved: float  # its displacement [m]
    trials: int  # evaluations of the displacement
    history: list = field(default_factory=list)  # (force [N], displacement [m]) of every trial


def push_tolerance(target: float) -> float:
    """The tolerance on a target push displacement [m]: max(2 mm, 1 % of the target)."""
    return max(ABSOLUTE_TOLERANCE, RELATIVE_TOLERANCE * abs(float(target)))


def _describe(d: float) -> str:
    return "a fall" if math.isinf(d) else f"{d:.4f} m"


def bisect_force(
    displacement_of: Callable[[float], float],
    target: float,
    *,
    tolerance: float,
    initial_force: float = INITIAL_FORCE,
    max_force: float = MAX_FORCE,
    max_trials: int = MAX_TRIALS,
    where: str = _FIELD,
    stop_above: bool = False,
    probe: bool = True,
) -> ForceSolution:
    """The force F in [0, max_force] with ``|displacement_of(F) − target| <= tolerance``.

    ``displacement_of`` is assumed to grow with F (``inf`` for a fall).  The bracket starts at
    F = 0 and doubles from ``initial_force`` until the displacement exceeds the target (or reaches
    ``max_force``); bisection then halves it, down to :data:`FORCE_RESOLUTION`.  Every evaluation
    counts toward ``max_trials``.  With ``probe`` (default), 4, 2 and 1 × ``initial_force`` are
    evaluated first, from the top, until one lies below ``target − tolerance``; the search then
    simulates none of the forces below it (they lie below too): the same answer in fewer trials.

    With ``stop_above`` it is called as ``displacement_of(F, target + tolerance)`` and may return,
    for a force that moves the wheel farther than that bound, any lower bound of the displacement
    above it (a trial cut short): every decision depends only on which side of the bound it lies.
    The messages that quote such a displacement ask for the whole one, ``displacement_of(F, inf)``,
    outside the trial count.

    Raises
    ------
    ScenarioError
        Naming ``where``: the target is negative or not finite, already exceeded with no push, not
        reached at ``max_force``, not reached within the tolerance where the displacement jumps
        (e.g. from a recovery to a fall), or not within ``max_trials``.
    """
    target = float(target)
    if not (math.isfinite(target) and target > 0):
        raise ScenarioError(f"{where} must be a positive number of metres, got {target!r}")
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be positive, got {tolerance!r}")
    if not (0 < initial_force <= max_force and math.isfinite(max_force)):
        raise ValueError(
            f"need 0 < initial_force <= max_force, got {initial_force!r}, {max_force!r}"
        )
    history: list[tuple[float, float]] = []
    bound = target + tolerance

    def evaluate(force: float) -> float:
        if len(history) >= max_trials:
            lo = max((h for h in history if h[1] < target), default=(0.0, math.nan))
            raise ScenarioError(
                f"{where} = {target} m: not solved within {max_trials} trials (tolerance "
                f"{tolerance} m; last bracket from {lo[0]:.4g} N); the displacement may not grow "
                "with the force"
            )
        d = float(displacement_of(force, bound) if stop_above else displacement_of(force))
        if math.isnan(d):
            raise ScenarioError(f"{where}: the displacement at {force} N is not a number")
        history.append((force, d))
        return d

    def whole(force: float, d: float) -> float:
        """The displacement of the whole window, for a message quoting a trial's (it may have
        been cut short beyond the bound)."""
        return float(displacement_of(force, math.inf)) if stop_above and d > bound else d

    def done(force: float, d: float) -> ForceSolution | None:
        if abs(d - target) <= tolerance:
            return ForceSolution(force, d, len(history), history)
        return None

    # The displacement grows with the force: a force below one whose displacement lies below
    # the band [target − tolerance, target + tolerance] lies below it too, and its trial would
    # decide nothing the search does not know already.  So the doubling points 4, 2, 1 × the
    # initial force are tried first, from the top, until one lies below the band (a trial beyond
    # the bound ends early, so a high one is cheap); the search then runs as it always does, from
    # 0 N, and a force it asks for whose side is known that way is not simulated (it is given the
    # smallest displacement below the band of the forces tried above it: the same side, so the
    # same decisions).  Its answer is the search's without probes, whatever the probes found.
    below = target - tolerance
    known: dict[float, float] = {}

    def trial(force: float) -> float:
        if force not in known:
            lows = [d for f, d in known.items() if f >= force and d < below]
            if lows:
                return min(lows)
            known[force] = evaluate(force)
        return known[force]

    if probe:
        for j in (2, 1, 0):
            force = float(initial_force) * 2.0**j
            if force <= max_force and trial(force) < below:
                break
    lo, hi = 0.0, float(initial_force)
    d_lo = trial(lo)
    if (sol := done(lo, d_lo)) is not None:
        return sol
    if d_lo > target:
        d_lo = whole(0.0, d_lo)
        raise ScenarioError(
            f"{where} = {target} m is unreachable: without a push the wheel already moves "
            f"{_describe(d_lo)} in the window"
        )
    while True:
        d_hi = trial(hi)
        if (sol := done(hi, d_hi)) is not None:
            return sol
        if d_hi > target:
            break
        lo, d_lo = hi, d_hi
        if hi >= max_force:
            raise ScenarioError(
                f"{where} = {target} m is unreachable: the largest force tried, {max_force:g} N, "
                f"moves the wheel only {_describe(d_hi)}"
            )
        hi = min(2.0 * hi, max_force)
    while hi - lo > FORCE_RESOLUTION:
        mid = 0.5 * (lo + hi)
        d = evaluate(mid)
        if (sol := done(mid, d)) is not None:
            return sol
        if d > target:
            hi, d_hi = mid, d
        else:
            lo, d_lo = mid, d
    d_hi = whole(hi, d_hi)
    raise ScenarioError(
        f"{where} = {target} m is unreachable within ±{tolerance} m: the displacement jumps from "
        f"{_describe(d_lo)} at {lo:.6g} N to {_describe(d_hi)} at {hi:.6g} N"
    )


def profile_label(hardware) -> str:
    """The name recorded for a profile argument: "nominal" for None, the name given, "custom" for
    a config object."""
    if hardware is None:
        return "nominal"
    return hardware if isinstance(hardware, str) else "custom"


def _sample_midpoint_before(start: float, period: float) -> float:
    """The middle of the sample interval that ends at or just before ``start`` (no event there)."""
    return (math.floor(start / period + 1e-9) - 0.5) * period


def _sample_before_interval(start: float, period: float) -> float:
    """The sample instant that starts that interval, k·T as Drake's periodic events compute it
    (k an integer: a pause there is at the event itself, not a rounding error away from it)."""
    return (math.floor(start / period + 1e-9) - 1) * period


@dataclass
class PausedRun:
    """A run of a built loop from t = 0, paused at a sample instant before its push: what
    :func:`~twmr_drake.sim.runner.simulate` continues instead of starting again (once)."""

    simulator: object  # the pydrake Simulator, its context at ``time``
    fell: dict  # its monitor's record (make_simulator)
    accuracy: float  # its integrator's target accuracy
    time: float  # [s] where it stands
    wall_time: float  # [s] spent advancing it so far


@dataclass
class PushSolution:
    """What :func:`solve_push` found: the resolved ``scenario``; the trials' ``loop``, its push
    source set to the solved force (None when no force was solved: a displacement not asked for, or
    a fall before the push); and that loop's run from t = 0 paused before the push (``paused``;
    None also when the push starts in the first period, where the trials start at t = 0)."""

    scenario: Scenario
    loop: object = None
    paused: PausedRun | None = None


def _distinct_times(times, values):
    """The samples of a log without a repeated time (the branch's initialization logs the sample
    it starts at again: the same values)."""
    keep = np.ones(len(times), dtype=bool)
    keep[1:] = times[1:] > times[:-1]
    return times[keep], values[keep]


def resolve_push(
    scenario: Scenario,
    build: Callable[[Scenario], object],
    push_trajectory: Callable[[Scenario], object],
    *,
    profile,
    seed: int,
    tolerance: float | None = None,
) -> Scenario:
    """The scenario with its displacement push replaced by the force that gives it
    (:func:`solve_push`'s scenario; see there for the parameters and the record)."""
    return solve_push(
        scenario, build, push_trajectory, profile=profile, seed=seed, tolerance=tolerance
    ).scenario


def solve_push(
    scenario: Scenario,
    build: Callable[[Scenario], object],
    push_trajectory: Callable[[Scenario], object],
    *,
    profile,
    seed: int,
    tolerance: float | None = None,
) -> PushSolution:
    """The force of a displacement push, with the run that the full run continues.

    Parameters
    ----------
    scenario : Scenario
        Validated; the solution's scenario as it is unless its push gives a ``displacement``.
    build : callable
        Scenario → :class:`~twmr_drake.sim.diagram.ClosedLoop` under the profile and seed being
        run (``make_closed_loop`` passes itself, so that the trials run the very same diagram).
    push_trajectory : callable
        Scenario → the push force trajectory (``sim.diagram.push_trajectory``).
    profile : str, HardwareConfig or None
        The profile argument, for the record (:func:`profile_label`).
    seed : int
        The noise seed in effect, for the record.
    tolerance : float, optional
        [m]; default :func:`push_tolerance` of the target.

    Returns
    -------
    PushSolution
        ``scenario``: a copy whose push has ``force`` [N] set, ``displacement`` None and
        ``resolved`` a :class:`~twmr_drake.scenarios.PushResolution` (the target, the achieved
        displacement, the tolerance, the profile, the seed and the number of trials).  If the robot
        falls before the push, no force changes the run: the force is 0 N and the record says so
        (``loop`` and ``paused`` None).  ``loop``: the loop the trials ran, its push source set
        to the solved force (``TrajectorySource.UpdateTrajectory``; still its ``scenario`` the
        trial's); ``paused``: its run from t = 0, paused at the sample instant before the branch
        (None when the push starts in the first period).
    """
    p = scenario.push
    if p is None or p.displacement is None:
        return PushSolution(scenario)
    target = float(p.displacement)
    tol = push_tolerance(target) if tolerance is None else float(tolerance)
    trial = dataclasses.replace(
        scenario, push=dataclasses.replace(p, force=INITIAL_FORCE, displacement=None)
    )
    loop = build(trial)
    source = loop.diagram.GetSubsystemByName("push")
    period = trial.controller_period

    root = loop.diagram.CreateDefaultContext()
    loop.plant_context(root).SetContinuousState(list(trial.initial_state))
    branch_time = _sample_midpoint_before(p.start, period)
    branched = branch_time > 0
    paused = None
    if branched:
        # The run from t = 0 to the sample instant before the branch: the full run goes on from
        # there.  A copy of it goes the last half period to the branch, with the step the run's
        # own integrator takes there (a fresh one's first step is its initial step target).
        wall = time.perf_counter()
        run, fell = make_simulator(loop, context=root)
        run.Initialize()
        run.AdvanceTo(_sample_before_interval(p.start, period))
        paused = PausedRun(
            run,
            fell,
            integrator_accuracy(loop.hardware),
            run.get_context().get_time(),
            time.perf_counter() - wall,
        )
        if "t" not in fell:
            half, fell = make_simulator(loop, context=run.get_context().Clone())
            half.get_mutable_integrator().request_initial_step_size_target(0.5 * period)
            half.Initialize(InitializeParams(suppress_initialization_events=True))
            half.AdvanceTo(branch_time)
        if "t" in fell:
            resolved = PushResolution(
                displacement=target,
                tolerance=tol,
                profile=profile_label(profile),
                seed=int(seed),
                note=f"fell at {fell['t']:.3f} s, before the push: no force changes the run",
            )
            return PushSolution(_with_force(scenario, 0.0, resolved))
        root = half.get_context()
    # The window ends with the run (as the metric's does); simulate half a sample past its end, so
    # that the sample at its end is logged.
    window = min(p.window, trial.duration - p.start)
    end = p.start + window + 0.5 * period

    x_row = loop.log_rows["state"].start  # x [m], the first row of the logged state

    def logged_displacement(context) -> float:
        log = loop.log.FindLog(context)
        t, x = _distinct_times(log.sample_times(), log.data()[x_row])
        return push_displacement(t, x, start=p.start, window=window)

    def displacement_of(force: float, bound: float) -> float:
        source.UpdateTrajectory(
            push_trajectory(
                dataclasses.replace(trial, push=dataclasses.replace(trial.push, force=force))
            )
        )
        context = root.Clone()
        x = loop.plant_context(context).get_continuous_state_vector()
        x_start = []  # x at the first step end from the push start on: the cheap test's origin
        # The cheap test on the state, with a margin for x(start)'s interpolation between samples,
        # only decides when to evaluate the metric on the samples logged so far: that decides.
        near = bound - push_tolerance(bound)

        def beyond(now) -> bool:
            if now.get_time() < p.start:
                return False
            if not x_start:
                x_start.append(x.GetAtIndex(0))
            return abs(x.GetAtIndex(0) - x_start[0]) > near and logged_displacement(now) > bound

        sim, fell = make_simulator(loop, context=context, stop=beyond)
        sim.Initialize(InitializeParams(suppress_initialization_events=branched))
        sim.AdvanceTo(end)
        if "t" in fell:
            return math.inf
        return logged_displacement(sim.get_context())

    sol = bisect_force(displacement_of, target, tolerance=tol, stop_above=True)
    resolved = PushResolution(
        displacement=target,
        achieved=sol.achieved,
        tolerance=tol,
        profile=profile_label(profile),
        seed=int(seed),
        trials=sol.trials,
    )
    resolved_scenario = _with_force(scenario, sol.force, resolved)
    source.UpdateTrajectory(push_trajectory(resolved_scenario))
    return PushSolution(resolved_scenario, loop, paused)


def _with_force(scenario: Scenario, force: float, resolved: PushResolution) -> Scenario:
    push = dataclasses.replace(
        scenario.push, force=float(force), displacement=None, resolved=resolved
    )
    return dataclasses.replace(scenario, push=push)
