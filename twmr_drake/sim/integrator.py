"""The simulator of every closed-loop run (:func:`twmr_drake.sim.runner.simulate` and the push
solver :mod:`twmr_drake.sim.push`): Drake's error-controlled RK3 (the ``Simulator``'s default), its
target accuracy, steps never longer than a controller period, and the monitor that stops a run at
the loop's fall rule, or with an error when the run exceeds its budget of integrator steps or of
wall-clock time (so that no run hangs: a loop that makes the error control grind to tiny steps ends
with :class:`~twmr_drake.errors.SimulationError` naming the budget)."""

import math
import time
from collections.abc import Callable

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from twmr_drake.errors import ScenarioError

__all__ = [
    "DEFAULT_ACCURACY",
    "MIN_ACCURACY",
    "MAX_ACCURACY",
    "MAX_STEPS_BASE",
    "MAX_STEPS_PER_SECOND",
    "MAX_WALL_TIME",
    "integrator_accuracy",
    "configure_integrator",
    "make_simulator",
]

#: Integrator target accuracy (RK3, error-controlled, steps never longer than a controller period).
DEFAULT_ACCURACY = 1e-6

#: The target accuracies a run accepts (``simulate(accuracy=)`` or a profile's
#: ``integrator_accuracy``): tighter than 1e-12 is below round-off of the states, looser than 0.1
#: is no error control.
MIN_ACCURACY = 1e-12
MAX_ACCURACY = 0.1

#: The step budget of one simulator: at simulated time t it may have taken at most
#: ``MAX_STEPS_BASE + MAX_STEPS_PER_SECOND * t`` integrator steps.  The experiments take about 140
#: steps per simulated second (one or two per 10 ms period), so this is about 150 times that: only
#: a run whose error control grinds to steps of ~50 µs or less meets it.
MAX_STEPS_BASE = 5_000
MAX_STEPS_PER_SECOND = 20_000

#: The wall-clock budget of one simulator [s] (the longest allowed scenario, under the hardware
#: profile, takes about a minute).
MAX_WALL_TIME = 600.0


def integrator_accuracy(hardware, accuracy: float | None = None) -> float:
    """``accuracy`` if given, else the hardware profile's ``integrator_accuracy`` if it sets one,
    else :data:`DEFAULT_ACCURACY`; a ScenarioError unless it lies in [MIN_ACCURACY,
    MAX_ACCURACY]."""
    name = "accuracy"
    if accuracy is None:
        name = "the profile's integrator_accuracy"
        accuracy = getattr(hardware, "integrator_accuracy", None) or DEFAULT_ACCURACY
    ok = isinstance(accuracy, (int, float)) and not isinstance(accuracy, bool)
    if not (ok and math.isfinite(accuracy) and MIN_ACCURACY <= accuracy <= MAX_ACCURACY):
        raise ScenarioError(
            f"{name} must be a number in [{MIN_ACCURACY:g}, {MAX_ACCURACY:g}], got {accuracy!r}"
        )
    return float(accuracy)


def configure_integrator(simulator, accuracy: float, period: float) -> None:
    """Set a ``Simulator``'s integrator: target accuracy, maximum step one controller period."""
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(float(accuracy))
    integrator.set_maximum_step_size(float(period))


def make_simulator(
    loop,
    accuracy: float | None = None,
    context=None,
    *,
    max_steps_per_second: float = MAX_STEPS_PER_SECOND,
    max_wall_time: float = MAX_WALL_TIME,
    stop: Callable | None = None,
) -> tuple[Simulator, dict]:
    """A Simulator of a built loop (:class:`~twmr_drake.sim.diagram.ClosedLoop`), on ``context``
    if given (else a new one), integrating as :func:`configure_integrator` says, and the dict in
    which its monitor records ``"t"`` [s] when it stops the run at ``loop.rules.fallen(θ)``.
    ``stop(context) -> bool``, given, also ends the run (cleanly, at the end of an integrator step,
    after the loggers' samples at that time) when it returns True; ``"stopped"`` records the time.

    The monitor also enforces the budgets: more than ``MAX_STEPS_BASE + max_steps_per_second * t``
    steps at simulated time t [s], or more than ``max_wall_time`` [s] of wall-clock time since the
    simulator was made, fails the run (``AdvanceTo`` raises RuntimeError) and records the reason
    under ``"budget"`` (:func:`~twmr_drake.sim.runner.simulate` raises it as a SimulationError).
    """
    sim = Simulator(loop.diagram) if context is None else Simulator(loop.diagram, context)
    configure_integrator(sim, integrator_accuracy(loop.hardware, accuracy), loop.rules.period)
    # The monitor runs after every integrator step: what it reads is bound here once.
    theta = loop.plant_context(sim.get_mutable_context()).get_continuous_state_vector().GetAtIndex
    fallen = loop.rules.fallen
    fell = {}
    t0 = sim.get_context().get_time()
    steps = 0
    deadline = time.perf_counter() + float(max_wall_time)
    carry_on = EventStatus.DidNothing()

    def monitor(context):
        nonlocal steps
        if fallen(theta(2)):
            fell["t"] = context.get_time()
            return EventStatus.ReachedTermination(loop.plant, "fell")
        if stop is not None and stop(context):
            fell["stopped"] = context.get_time()
            return EventStatus.ReachedTermination(loop.plant, "stopped")
        steps += 1
        elapsed = context.get_time() - t0
        if steps > MAX_STEPS_BASE + max_steps_per_second * elapsed:
            fell["budget"] = (
                f"the integrator took {steps} steps in {elapsed:.6g} simulated s, more than "
                f"the budget of {MAX_STEPS_BASE} + {max_steps_per_second:g} per simulated s "
                "(the loop is stiff or diverging: check the initial state, gains and period)"
            )
            return EventStatus.Failed(loop.plant, "step budget exceeded")
        if steps % 64 == 0 and time.perf_counter() > deadline:
            fell["budget"] = (
                f"the run exceeded its wall-clock budget of {max_wall_time:g} s at simulated "
                f"t = {context.get_time():.6g} s"
            )
            return EventStatus.Failed(loop.plant, "wall-clock budget exceeded")
        return carry_on

    sim.set_monitor(monitor)
    return sim, fell
