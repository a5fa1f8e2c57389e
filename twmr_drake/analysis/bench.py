"""``twmr-drake bench``: real-time factors of the experiment diagrams against a C++-only reference.

The reference is a diagram of Drake's C++ primitives only, measured in the same run with the same
integrator settings: the plant as a ``SymbolicVectorSystem`` built from the same equations
(:func:`twmr_drake.model.dynamics.accelerations` on symbolic variables), a ``ZeroOrderHold`` at the
controller period and a ``MatrixGain`` for u = −kᵀx (the LQR), regulating from θ₀ = 0.3 rad for
20 s.  It is the sampled
loop's hold (:mod:`twmr_drake.control.loop_rules`) without τ_s, saturation, delay or push, built
from C++ primitives on purpose: not the package's controller, whose cost is what is measured.
Absolute times on a shared machine are noisy; the ratio is what to compare.  The reference is
measured at each integrator accuracy the profiles use, and every row is compared with its own.

Where a hardware-profile run spends its time (fig8; ``--floor``, py-spy and callgrind): per 10 ms
sample about 1.35 RK3 steps and 4.4 derivative evaluations of the plant, whose C++
``SymbolicVectorSystem`` carries the drive-train law (Drake copies a symbolic system's whole
environment at every evaluation: that copy is the largest single cost of the C++ part), the one
Python evaluation of the sampled hardware model (sensors, estimator, drive-train logic: 20–40 % of
the run; slower inside a run than alone, as Drake's work between samples evicts it from the
caches), the controller's Python update, and the holds, loggers and event handling.  With the
Python model replayed at no cost (:func:`hardware_floor_rtf`) what remains is the ceiling of
speeding that model up, set by the C++ parts, the controller and the reference.
"""

import dataclasses
import math
import time

import numpy as np
from pydrake.symbolic import MakeVectorVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    MatrixGain,
    Multiplexer,
    SymbolicVectorSystem,
    VectorLogSink,
    ZeroOrderHold,
)

from twmr_drake.analysis import batch
from twmr_drake.analysis.experiments import has_own_scenario, scenario_for
from twmr_drake.analysis.synthesis import ROA_BOX_HALF_WIDTHS, search_motor, search_scenario
from twmr_drake.control.design import design_lqr
from twmr_drake.control.registry import controller_config
from twmr_drake.hardware.system import load_profile
from twmr_drake.model import dynamics
from twmr_drake.model.paper import CONTROLLER_PERIOD
from twmr_drake.model.params import TwmrParams
from twmr_drake.sim.diagram import make_closed_loop
from twmr_drake.sim.integrator import configure_integrator, integrator_accuracy
from twmr_drake.sim.runner import DEFAULT_ACCURACY, simulate

__all__ = [
    "reference_rtf",
    "experiment_rtf",
    "hardware_floor_rtf",
    "profile_accuracy",
    "run_bench",
    "HARDWARE_TARGET_RTF",
    "SEARCH_TARGET_LOOPS_PER_S",
    "SEARCH_TARGET_RATIO",
    "search_throughput",
]


def reference_rtf(
    duration: float = 20.0,
    repeats: int = 3,
    accuracy: float = DEFAULT_ACCURACY,
    period: float = CONTROLLER_PERIOD,
) -> float:
    """Best-of-``repeats`` real-time factor of the C++-primitive reference loop."""
    params = TwmrParams()
    x = MakeVectorVariable(4, "x")
    u = MakeVectorVariable(2, "u")
    xdd, tdd = dynamics.accelerations(params, x[1], x[2], x[3], u[0], u[1])
    k = design_lqr(params).K
    best = 0.0
    for _ in range(repeats):
        b = DiagramBuilder()
        plant = b.AddSystem(
            SymbolicVectorSystem(
                state=x, input=u, dynamics=np.array([x[1], xdd, x[3], tdd]), output=x
            )
        )
        zoh = b.AddSystem(ZeroOrderHold(period, 4))
        gain = b.AddSystem(MatrixGain(-k.reshape(1, 4)))
        mux = b.AddSystem(Multiplexer([1, 1]))
        push = b.AddSystem(ConstantVectorSource([0.0]))
        b.Connect(plant.get_output_port(), zoh.get_input_port())
        b.Connect(zoh.get_output_port(), gain.get_input_port())
        b.Connect(gain.get_output_port(), mux.get_input_port(0))
        b.Connect(push.get_output_port(), mux.get_input_port(1))
        b.Connect(mux.get_output_port(), plant.get_input_port())
        for port in (
            plant.get_output_port(),
            gain.get_output_port(),
        ):  # the same logging as the experiments
            sink = b.AddSystem(VectorLogSink(port.size(), period))
            b.Connect(port, sink.get_input_port())
        diagram = b.Build()
        sim = Simulator(diagram)
        ctx = sim.get_mutable_context()
        plant.GetMyMutableContextFromRoot(ctx).SetContinuousState([0.0, 0.0, 0.3, 0.0])
        configure_integrator(sim, accuracy, period)
        sim.Initialize()
        start = time.perf_counter()
        sim.AdvanceTo(duration)
        best = max(best, duration / (time.perf_counter() - start))
    return best


def experiment_rtf(scenario, repeats: int = 3, profile: str = "nominal") -> float:
    """Best-of-``repeats`` real-time factor of a scenario's diagram (simulated s per wall s)."""
    best = 0.0
    for _ in range(repeats):
        r = simulate(scenario, hardware=profile, compute_metrics=False)
        best = max(best, r.real_time_factor)
    return best


def hardware_floor_rtf(scenario, repeats: int = 3, profile: str = "hardware") -> float | None:
    """Best-of-``repeats`` RTF of a scenario's hardware diagram with its Python sampled model at no
    cost.

    The sampled hardware model (sensors, estimator, drive-train logic: one Python evaluation per
    sample) is run once and its outputs recorded by sample index; the diagram is then simulated
    again with the model replaced by a lookup of those outputs.  The trajectory is the same to the
    last bit (checked), so the difference between :func:`experiment_rtf` and this is what the Python
    model costs, and this is the ceiling any speed-up of that model can reach: the cost of the
    diagram's C++ parts (plant and drive-train SymbolicVectorSystems, holds, loggers, the
    integrator) and of the controller.  None for a profile without a sampled model (the nominal
    one).
    """

    def build():
        loop = make_closed_loop(scenario, hardware=profile)
        sampler = loop.extras.get("hardware_systems", {}).get("sampler")
        return loop, (sampler.model if sampler is not None else None)

    loop, model = build()
    if model is None:
        return None
    recorded = {}
    compute = model.step

    def record(k, values):
        out = compute(k, values)
        recorded[k] = out
        return out

    model.step = record
    reference = simulate(scenario, closed_loop=loop, compute_metrics=False)
    best = 0.0
    for _ in range(repeats):
        loop, model = build()
        model.step = lambda k, values: recorded[k]
        r = simulate(scenario, closed_loop=loop, compute_metrics=False)
        if not np.array_equal(r.state, reference.state):
            raise RuntimeError(
                f"hardware_floor_rtf: the replayed run of {scenario.name} left the recorded "
                "trajectory"
            )
        best = max(best, r.real_time_factor)
    return best


def profile_accuracy(profile) -> float:
    """The integrator accuracy simulate uses under a profile (its ``integrator_accuracy``, else the
    default)."""
    return integrator_accuracy(load_profile(profile) if isinstance(profile, str) else profile)


#: The real-time factor the hardware-profile diagrams are meant to reach (issue 4).
HARDWARE_TARGET_RTF = 100.0


def run_bench(
    names, *, profiles=("nominal",), repeats: int = 3, floor: bool = False, progress=print
) -> dict:
    """RTF of each experiment and of the reference, with their ratio.

    The reference is measured at every integrator accuracy the profiles use (the hardware profile
    integrates at 1e-5); each row's ratio is to the reference at its own accuracy.  With ``floor``,
    rows of profiles with a sampled hardware model also carry ``floor_rtf``
    (:func:`hardware_floor_rtf`) and ``model_share``, the fraction of the run's time spent in that
    Python model.
    """
    accuracies = sorted({profile_accuracy(p) for p in profiles} | {DEFAULT_ACCURACY}, reverse=True)
    references = {}
    for acc in accuracies:
        references[acc] = reference_rtf(repeats=repeats, accuracy=acc)
        progress(
            "reference (C++ primitives: SymbolicVectorSystem + ZeroOrderHold + MatrixGain) at "
            "accuracy "
            f"{acc:g}: {references[acc]:.0f}x real time"
        )
    rows = []
    for profile in profiles:
        acc = profile_accuracy(profile)
        for name in names:
            if not has_own_scenario(name):
                continue  # no diagram of its own (fig18: a gain study; remark1: fig15's, fig16's)
            # A push given by its displacement is solved once here, not in every repeat.
            scenario = make_closed_loop(scenario_for(name, profile), hardware=profile).scenario
            rtf = experiment_rtf(scenario, repeats=repeats, profile=profile)
            row = {
                "name": name,
                "profile": profile,
                "rtf": rtf,
                "accuracy": acc,
                "ratio_to_reference": rtf / references[acc],
            }
            line = (
                f"{profile:8s} {name:6s} {rtf:7.0f}x real time  ratio {rtf / references[acc]:5.2f}"
            )
            if floor:
                f = hardware_floor_rtf(scenario, repeats=repeats, profile=profile)
                if f is not None:
                    row["floor_rtf"] = f
                    row["model_share"] = max(0.0, 1.0 - rtf / f)
                    line += (
                        f"  | model at no cost: {f:5.0f}x (the Python model takes "
                        f"{row['model_share']:.0%})"
                    )
            rows.append(row)
            progress(line)
        mine = [r["rtf"] for r in rows if r["profile"] == profile]
        if mine and profile != "nominal":
            verdict = "met" if min(mine) >= HARDWARE_TARGET_RTF else "NOT met"
            progress(
                f"{profile}: min {min(mine):.0f}x, median {float(np.median(mine)):.0f}x real time "
                f"(target >= {HARDWARE_TARGET_RTF:.0f}x: {verdict})"
            )
    return {
        "reference_rtf": references[DEFAULT_ACCURACY],
        "references": {f"{a:g}": r for a, r in references.items()},
        "experiments": rows,
    }


# ------------------------------------------------------------------------ the search's throughput
#: What the fuzzy-controller search's evaluator is meant to reach (issue 14): ten-second closed
#: loops per wall second, and the ratio to Drake's MonteCarloSimulation measured in the same run.
SEARCH_TARGET_LOOPS_PER_S = 2000.0
SEARCH_TARGET_RATIO = 10.0
#: One in this many of the states is also run in the search's own loop (the drive envelope).
ENVELOPE_SHARE = 10
#: The search's controller in the registry (issue 14, the shipped winner of the default search).
SEARCH_CONTROLLER = "flc_synth_roa"


def search_throughput(
    *,
    samples: int = 20000,
    montecarlo_samples: int = 40,
    config=None,
    torque_limit: float | None = None,
    workers: int = 2,
    seed: int = 0,
    duration: float = 10.0,
) -> dict:
    """Ten-second closed loops of a fuzzy controller evaluated per second by the batch evaluator
    (:class:`twmr_drake.analysis.batch.BatchLoop`, the loop the search evaluates), against Drake's
    ``MonteCarloSimulation`` on the same scenario in the same run.

    The scenario is the search's (:func:`twmr_drake.analysis.synthesis.search_scenario`) with
    ``config`` (default: the registry's :data:`SEARCH_CONTROLLER`), its torque limit replaced by
    ``torque_limit`` [N·m] if given; initial states uniform in the search's box
    (:data:`twmr_drake.analysis.synthesis.ROA_BOX_HALF_WIDTHS`), drawn
    from ``default_rng(seed)``.  The batch side runs on a warmed
    :class:`~twmr_drake.analysis.batch.BatchPool` of ``workers`` processes (1: this process); the
    Drake side is ``batch._montecarlo`` (serial; the binding has no parallelism), and the batch
    evaluator reruns its states so that ``outcomes_agree`` compares the two.

    Returns
    -------
    dict
        ``loops_per_s``, ``loops_per_cpu_s``, ``montecarlo_per_s``, ``ratio``,
        ``target_loops_per_s``, ``target_ratio``, ``loops_met``, ``ratio_met``, ``outcomes_agree``,
        ``samples``, ``montecarlo_samples``, ``workers``, ``duration``, ``torque_limit``,
        ``batch_wall_s``, ``montecarlo_wall_s``, ``pool_startup_s``, ``batch_outcomes``,
        ``fell_fraction`` (a fallen loop leaves the batch early, so the rate depends on it);
        ``envelope_loops_per_s``, ``envelope_loops_per_cpu_s``, ``envelope_samples``,
        ``envelope_fell_fraction``: the same on one in :data:`ENVELOPE_SHARE` of the states in the
        search's own loop (the drive's voltage envelope as well, whose stiff periods are
        integrated again with short steps), what a search's trial costs.
    """
    if config is None:
        config = controller_config(SEARCH_CONTROLLER)
    scenario = search_scenario(config, duration=duration)
    if torque_limit is not None:
        scenario = dataclasses.replace(scenario, torque_limit=float(torque_limit))
    hi = np.asarray(ROA_BOX_HALF_WIDTHS, dtype=float)
    lo = -hi
    X = batch.sample_box(samples, lo, hi, np.random.default_rng(seed))
    startup = 0.0
    # the search's own loop, the drive's voltage envelope too (its stiff periods integrated again
    # with short steps): a tenth of the states
    motor = search_motor()
    X_env = X[: max(1, samples // ENVELOPE_SHARE)]
    if workers > 1:
        t0 = time.perf_counter()
        with batch.BatchPool(workers) as pool:
            pool.warm_up(scenario)
            startup = time.perf_counter() - t0
            fast = pool.simulate(scenario, X)
            env = pool.simulate(scenario, X_env, motor=motor)
    else:
        fast = batch.batch_simulate(scenario, X)
        env = batch.batch_simulate(scenario, X_env, motor=motor)
    states, codes, mc_wall, _ = batch._montecarlo(
        scenario, montecarlo_samples, lo, hi, seed, batch.SettleCriteria()
    )
    check = batch.BatchLoop(scenario).simulate(states)
    rate = samples / fast.wall_time
    mc_rate = montecarlo_samples / mc_wall
    return {
        "loops_per_s": rate,
        "loops_per_cpu_s": samples / fast.cpu_time if fast.cpu_time > 0 else float("inf"),
        "montecarlo_per_s": mc_rate,
        "ratio": rate / mc_rate,
        "target_loops_per_s": SEARCH_TARGET_LOOPS_PER_S,
        "target_ratio": SEARCH_TARGET_RATIO,
        "loops_met": rate >= SEARCH_TARGET_LOOPS_PER_S,
        "ratio_met": rate / mc_rate >= SEARCH_TARGET_RATIO,
        "outcomes_agree": float(np.mean(check.outcome == codes)),
        "samples": int(samples),
        "montecarlo_samples": int(montecarlo_samples),
        "workers": int(workers),
        "duration": float(duration),
        "torque_limit": scenario.torque_limit,
        "batch_wall_s": fast.wall_time,
        "montecarlo_wall_s": mc_wall,
        "pool_startup_s": startup,
        "batch_outcomes": fast.counts(),
        "fell_fraction": float(np.mean(fast.outcome == batch.FELL)),
        "envelope_loops_per_s": len(X_env) / env.wall_time,
        "envelope_loops_per_cpu_s": len(X_env) / env.cpu_time if env.cpu_time > 0 else math.inf,
        "envelope_samples": len(X_env),
        "envelope_fell_fraction": float(np.mean(env.outcome == batch.FELL)),
    }
