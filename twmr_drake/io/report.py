"""``twmr-drake reproduce``: run the paper's experiments; write figures, arrays, report, summary.

For each experiment of :data:`PAPER_EXPERIMENTS` and each model profile, :func:`run_experiment`
simulates the shipped scenario, judges the outcome against the paper's by the experiment's criterion
(:mod:`twmr_drake.analysis.experiments`) and, where they disagree, gives the reason found
(:func:`explain`: the failed checks and the linear analysis of the sampled loop).
:func:`reproduce` writes ``report.md`` (the paper's outcome beside the simulation's, one column per
profile) and ``summary.json``.
"""

import contextlib
import dataclasses
import functools
import heapq
import itertools
import os
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from twmr_drake import files
from twmr_drake.analysis.calibration import FIT_SET, VALIDATION_SET
from twmr_drake.analysis.experiments import (
    EXPERIMENTS,
    REMARK1_HORIZON,
    REMARK1_RUNS,
    REMARK1_THRESHOLD,
    equivalent_gain_study,
    experiment_metrics,
    has_own_scenario,
    scenario_for,
)
from twmr_drake.analysis.explain import (
    ablation_summary,
    ablation_tasks,
    hardware_explanation,
    hardware_slow_mode,
    linearization_gains,
    sampled_slow_mode,
)
from twmr_drake.analysis.headline import CONTROLLERS as HEADLINE_CONTROLLERS
from twmr_drake.analysis.headline import TASKS as HEADLINE_TASKS
from twmr_drake.analysis.headline import (
    HeadlineRun,
    claim_sentence,
    headline_modes,
    headline_scenario,
    headline_table,
    observation,
    run_headline,
    shared_experiments,
    unresolved_observation,
)
from twmr_drake.analysis.pool import check_workers, spawn_pool
from twmr_drake.analysis.verdicts import (
    DEFAULT_SEEDS,
    TIGHTER,
    RunTask,
    agrees,
    default_accuracy,
    default_seed,
    experiment_duration,
    has_displacement_push,
    is_noisy,
    robust_verdict,
    run_metrics,
    seeds_for,
)
from twmr_drake.errors import ScenarioError
from twmr_drake.io.outputs import write_run_files, write_study_files
from twmr_drake.io.sections import (
    ablation_section,
    agrees_cell,
    calibration_section,
    diagram_section,
    disagreement_lines,
    headline_section,
    md_table,
    verdict_rule,
    verdict_section,
)
from twmr_drake.model.serialize import json_text, jsonable
from twmr_drake.scenarios import Fuzzy, Linear, Scenario
from twmr_drake.sim.diagram import make_closed_loop
from twmr_drake.sim.runner import simulate

__all__ = [
    "PAPER_EXPERIMENTS",
    "run_experiment",
    "reproduce",
    "slow_mode",
    "explain",
    "FullRun",
    "ModesTask",
    "run_task",
    "run_tasks",
    "bench_reproduce",
]


#: The experiments ``reproduce`` runs by default: every experiment, in the paper's order.
PAPER_EXPERIMENTS = tuple(EXPERIMENTS)


def slow_mode(scenario: Scenario, gains) -> dict:
    """Damping ratio and period of the least-damped mode of the nominal plant's sampled linear loop
    u = −kᵀe (:func:`twmr_drake.analysis.explain.sampled_slow_mode`): evidence for the nominal
    profile's rows."""
    return sampled_slow_mode(scenario, gains)


def _controller_gains(scenario: Scenario):
    c = scenario.controller
    if isinstance(c, Linear) and c.gains is not None:
        return np.asarray(c.gains, dtype=float), "linear"
    if isinstance(c, Fuzzy):
        # With vertex-matched outputs the rule base's gain at e = 0 is 2k (Fig. 18,
        # rulebase.equivalent_gains): the linearization of that loop.
        return 2.0 * np.asarray(c.gains, dtype=float), "fuzzy (linearization 2k)"
    return None, "lqr"


def explain(
    name: str,
    scenario: Scenario,
    metrics: dict,
    status: str,
    fell_at,
    failed: list[str],
    profile: str = "nominal",
) -> str:
    """A reason for a disagreement, from the failed checks and the linear analysis of the loop."""
    parts = [f"failed: {'; '.join(failed)}."]
    gains, kind = _controller_gains(scenario)
    # The nominal plant's sampled loop is the loop of the nominal profile only; a hardware
    # profile's loop is analysed on the hardware model (analysis/explain.py, in reproduce).
    if gains is not None and profile == "nominal":
        mode = slow_mode(scenario, gains)
        period = f", period {mode['period_s']:.1f} s" if mode["period_s"] else ""
        parts.append(
            f"The sampled {kind} loop's least-damped mode has damping {mode['zeta']:.4f}{period} "
            f"(max |z| = {mode['max_abs_z']:.4f})."
        )
        if mode["zeta"] < 0.02 and status != "fell" and profile == "nominal":
            parts.append(
                "In the frictionless nominal model that loop is only marginally stable, so it "
                "neither falls as the robot did nor settles: the paper's observation needs "
                "hardware effects (drive friction, backlash, sensing, delay) the nominal model "
                "leaves out."
            )
    if isinstance(scenario.controller, Fuzzy) and status == "fell" and profile == "nominal":
        parts.append(
            "The FLC's theta-dot range m4 = 0.2 rad/s saturates within the first samples, which "
            "removes its damping (without friction the FLC falls from theta = 0.05 rad, though not "
            "from 0.01 rad)."
        )
    if metrics.get("zero_crossings_x"):
        parts.append(
            f"x crosses its target {metrics['zero_crossings_x']} times (5 mm hysteresis); "
            f"steady-state error {metrics.get('steady_state_error', float('nan')):+.3f} m."
        )
    return " ".join(parts)


def run_experiment(
    name: str,
    out: Path | None,
    *,
    profile: str = "nominal",
    scenario: Scenario | None = None,
    write_files: bool = True,
    mcap: bool = True,
    html: bool = False,
    seed: int | None = None,
    observe: Callable | None = None,
) -> dict:
    """Run one experiment; write NAME.png, .npz, .yaml (and .mcap, .html) into ``out``.

    ``seed`` is the sensor-noise seed of an experiment measured on other scenarios' runs (remark1;
    a scenario carries its own).  ``observe(result)``, given, adds its plain data to the entry as
    ``headline`` (what the headline table keeps of this run).  Returns its summary entry (status,
    metrics, the paper's outcome, agreement, reason, timing).
    """
    exp = EXPERIMENTS[name]
    if exp.evaluate is not None:  # measured on other scenarios' runs (remark1): no scenario
        return _evaluated_entry(name, out if write_files else None, profile, seed)
    scenario = scenario or scenario_for(name, profile)
    started = time.perf_counter()
    if name == "fig18":
        arrays, metrics = equivalent_gain_study(scenario)
        status, fell_at, result = "completed", None, None
        if write_files:
            write_study_files(out, name, arrays, scenario, profile=profile)
    else:
        loop = make_closed_loop(scenario, hardware=profile)
        scenario = loop.scenario  # a push given by its displacement now has its solved force
        result = simulate(scenario, closed_loop=loop)
        metrics, status, fell_at = (
            experiment_metrics(name, scenario, result),
            result.status,
            result.fell_at,
        )
        if write_files:
            write_run_files(
                out, name, result, diagram=loop.diagram, profile=profile, mcap=mcap, html=html
            )
    entry = _judged_entry(name, profile, metrics, status, fell_at, started)
    if entry["failed_checks"]:
        entry["reason"] = explain(
            name, scenario, metrics, status, fell_at, entry["failed_checks"], profile
        )
    if result is not None:
        entry["real_time_factor"] = result.real_time_factor
        if observe is not None:
            entry["headline"] = observe(result)
    if scenario.push is not None:
        entry["push"] = jsonable(dataclasses.asdict(scenario.push))

    return entry


def _evaluated_entry(name: str, out: Path | None, profile: str, seed: int | None = None) -> dict:
    """The summary entry of an experiment measured on other scenarios' runs
    (``Experiment.evaluate``, at sensor-noise ``seed``, None: the scenarios' own); its metrics are
    also written to NAME.json in ``out``."""
    exp = EXPERIMENTS[name]
    started = time.perf_counter()
    metrics, status, fell_at = exp.evaluate(profile, seed=seed)
    if out is not None:
        files.write_text(out / f"{name}.json", json_text(metrics, indent=2))
    entry = _judged_entry(name, profile, metrics, status, fell_at, started)
    if entry["failed_checks"]:
        entry["reason"] = f"failed: {'; '.join(entry['failed_checks'])}."
    return entry


def _judged_entry(name, profile, metrics, status, fell_at, started: float) -> dict:
    """An experiment's summary entry: its outcome, the paper's, the criterion and the verdict."""
    exp = EXPERIMENTS[name]
    failed = exp.failed_checks(metrics, status, fell_at)
    return {
        "name": name,
        "profile": profile,
        "status": status,
        "fell_at": fell_at,
        "metrics": jsonable(metrics),
        "paper": exp.paper,
        "criterion": exp.criterion,
        "agrees": not failed,
        "failed_checks": failed,
        "wall_time_s": time.perf_counter() - started,
    }


_SIGN_WORDS = {-1: "backward", 1: "forward", 0: "none"}


def _mm(v, fmt="%.2f") -> str:
    return "—" if v is None else (fmt % (1e3 * v))


def _remark1_observed(k: dict, run: str) -> str:
    sign = _SIGN_WORDS[k.get(f"{run}_first_sign", 0)]
    dur = k.get(f"{run}_backward_duration")
    return (
        f"{run}: first u {sign}, u < 0 for {'—' if dur is None else f'{dur:.2f}'} s "
        f"(min {_mm(k.get(f'{run}_backward_min_u'))} mN·m), back "
        f"{_mm(k.get(f'{run}_backward_travel'), '%.3f')} mm, tilt "
        f"{k.get(f'{run}_tilt_peak', float('nan')):+.4f} rad"
    )


def _observed(e: dict) -> str:
    k = e["metrics"]
    if e["name"] == "fig18":
        g0 = ", ".join(f"{v:.2f}" for v in k["gain_at_origin"])
        return f"k(0) = [{g0}] = 2k; decreasing: {k['monotone_decreasing']}"
    if e["name"] == "remark1":
        return "; ".join(_remark1_observed(k, run) for run in REMARK1_RUNS)
    if e["name"] == "eq13":
        rel = k.get("eq13_relative_error")
        fell = f"fell at {e['fell_at']:.2f} s, " if e["status"] == "fell" else ""
        return (
            f"{fell}(13): e1,s = {_mm(k.get('eq13_predicted_e1'))} mm; measured "
            f"{_mm(k.get('eq13_measured_e1'))} mm ({'—' if rel is None else f'{100 * rel:.1f}'} "
            f"% off), mean u {k.get('eq13_mean_u', float('nan')):.4f} N·m (tau_s "
            f"{k.get('eq13_tau_s', float('nan')):.4f})"
        )
    bits = [f"fell at {e['fell_at']:.2f} s" if e["status"] == "fell" else "no fall"]
    for key, fmt, never in (  # never: the text of an event time that is None
        ("settling_time", "settles %.2f s", "never settles"),
        ("reach_time", "reach %.2f s", "never reaches"),
        ("recovery_time", "recovers %.2f s", "never recovers"),
        ("max_abs_x", "max|x| %.3f m", None),
        ("steady_state_error", "ss err %+.3f m", None),
        ("backward_motion", "back %.3f m", None),
        ("mean_theta_last_10s", "mean θ %.3f", None),
        ("mean_u_last_10s", "mean u %.3f", None),
    ):
        if key in k and (k[key] is not None or never):
            bits.append(never if k[key] is None else fmt % k[key])
    return ", ".join(bits)


#: What the "hardware calibration" column means (the split is fixed in analysis/calibration.py).
CALIBRATION_NOTE = (
    "Hardware calibration: the hardware profile's free figures were fitted to the *fit* "
    "observations only; the *validation* observations were held out (evidence: "
    "twmr_drake/hardware/profiles/calibration.md). A fitted agreement is not independent "
    "evidence for the profile."
)


def calibration_role(name: str) -> str:
    """ "fit", "validation" or "—": the experiment's part in the hardware profile's calibration."""
    return "fit" if name in FIT_SET else ("validation" if name in VALIDATION_SET else "—")


def write_report(summary: dict, path: Path) -> None:
    """report.md: one row per experiment (and profile), the hardware verdicts by the calibration's
    split, the verdicts over seeds, the reasons for disagreements (computed on the loop that
    produced them, with the ablations), the headline claim, the criteria and links to the
    diagrams."""
    exps = summary["experiments"]
    profiles = list(dict.fromkeys(e["profile"] for e in exps))
    names = list(dict.fromkeys(e["name"] for e in exps))
    by = {(e["name"], e["profile"]): e for e in exps}
    lines = [
        "# twmr_drake: the paper's experiments, simulated",
        "",
        f"Profiles: {', '.join(profiles)}. Generated by `twmr-drake reproduce`; each row "
        "compares the paper's reported outcome with what the simulation shows, by the criterion "
        "listed under 'Criteria' (and in summary.json).",
        "",
    ]
    header = ["experiment", "paper", "hardware calibration"]
    header += [f"{p}: {what}" for p in profiles for what in ("simulation", "agrees")]
    rows = []
    for n in names:
        row = [n, EXPERIMENTS[n].paper, calibration_role(n)]
        for p in profiles:
            e = by.get((n, p))
            row += ["—", "—"] if e is None else [_observed(e), agrees_cell(e)]
        rows.append(row)
    lines += md_table(header, rows)
    lines += ["", CALIBRATION_NOTE, ""]
    for p in profiles:
        if p != "nominal":
            lines += calibration_section(exps, p)
    lines += _push_section(exps) + _eq13_section(exps) + _remark1_section(exps) + [""]
    if any(e.get("verdict") for e in exps):
        lines += verdict_section(exps, summary.get("seeds", 1))
    lines += ["## Disagreements and the reasons found", ""]
    lines += disagreement_lines(exps)
    lines += [""]
    if "ablations_run" in summary:
        lines += ablation_section(exps, summary["ablations_run"])
    if "headline" in summary:
        lines += headline_section(summary["headline"])
    lines += ["## Criteria", ""]
    for n in names:
        lines.append(f"- **{n}**: {EXPERIMENTS[n].criterion}")
    lines += [""] + diagram_section(exps)
    files.write_text(path, "\n".join(lines).rstrip("\n") + "\n")


def _push_section(exps: list) -> list:
    """Pushes given by their effect: the displacement asked for, the force solved, its effect."""
    rows = [e for e in exps if (e.get("push") or {}).get("resolved")]
    if not rows:
        return []
    lines = [
        "",
        "## Pushes given by their effect",
        "",
        "Push displacement: the largest |x(t) − x(t_push)| within the push's window after its "
        "start. The force of the pulse was solved by bisection under each profile and seed "
        "(`twmr_drake/sim/push.py`):",
        "",
        "| experiment | profile | asked [m] | force [N] | for [s] | solver's [m] | run's [m] | "
        "trials |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for e in rows:
        p, r = e["push"], e["push"]["resolved"]
        run = e["metrics"].get("push_displacement")
        lines.append(
            f"| {e['name']} | {e['profile']} | {r['displacement']:.3f} | {p['force']:.3f} | "
            f"{p['duration']:g} | {r['achieved']:.4f} | {'—' if run is None else f'{run:.4f}'} | "
            f"{r['trials']} |"
        )
    return lines


def _eq13_section(exps: list) -> list:
    """(13)'s steady wheel error: the prediction's three evaluations and the measurements."""
    rows = [e for e in exps if e["name"] == "eq13"]
    if not rows:
        return []
    k = rows[0]["metrics"]
    lines = [
        "",
        "## Eq. (13): the steady wheel error without tau_s",
        "",
        f"On the slope with theta_r = theta_e = {k.get('eq13_theta_e', float('nan')):.4f} rad and "
        f"no tau_s, the FLC alone must give tau_s = {k.get('eq13_tau_s', float('nan')):.4f} N·m "
        "(12) at rest, so u_flc(e1, 0, 0, 0) = tau_s. The rule base gives e1,s = "
        f"{_mm(k.get('eq13_e1_rule_base'), '%.3f')} mm, (13) with its factor corrected "
        f"(0.125·{k.get('eq13_factor_13', float('nan')) / 0.125:.3f}) "
        f"{_mm(k.get('eq13_e1_corrected_13'), '%.3f')} mm, the separable identity "
        f"-k1 m1 S(e1/m1) = tau_s {_mm(k.get('eq13_e1_separable'), '%.3f')} mm; (13) as printed "
        f"(0.125·Σn_i) would give {_mm(k.get('eq13_e1_printed_13'), '%.3f')} mm.",
        "",
        "| profile | predicted e1,s [mm] | measured [mm] | off by | mean u [N·m] | "
        "mean theta − theta_r [rad] | agrees |",
        "|---|---|---|---|---|---|---|",
    ]
    for e in rows:
        k = e["metrics"]
        rel = k.get("eq13_relative_error")
        lines.append(
            f"| {e['profile']} | {_mm(k.get('eq13_predicted_e1'), '%.3f')} | "
            f"{_mm(k.get('eq13_measured_e1'), '%.3f')} | "
            f"{'—' if rel is None else f'{100 * rel:.1f} %'} | "
            f"{k.get('eq13_mean_u', float('nan')):.4f} | "
            f"{k.get('eq13_mean_theta_error', float('nan')):+.5f} | "
            f"{'yes' if e['agrees'] else '**no**'} |"
        )
    return lines


def _remark1_section(exps: list) -> list:
    """Remark 1's non-minimum-phase start, measured on the moves of fig15 and fig16."""
    rows = [e for e in exps if e["name"] == "remark1"]
    if not rows:
        return []
    lines = [
        "",
        "## Remark 1: the non-minimum-phase start of a move",
        "",
        f"Paper: {EXPERIMENTS['remark1'].paper}. Measured from the move's start on what the move "
        "adds to its rest twin (the same run, reference held at x(0), same noise seed): the "
        "torque's first excursion beyond ±"
        f"{1e3 * REMARK1_THRESHOLD:g} mN·m, the first interval of backward torque (u < 0), the "
        "wheel's backward travel and the tilt until the wheel first moves forward of its start. "
        "In the nominal model the twin rests (the numbers are the run's own); under the hardware "
        "profile its torque is noise and backlash dither (RMS below), which the raw torque's "
        "first excursion (last column) shows instead of the move.",
        "",
        "| move | profile | first u [mN·m] at [s] | u < 0 for [s] | min u [mN·m] | back [mm] | "
        "forward from [s] | tilt [rad] | twin's u RMS [N·m] | raw first u |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in rows:
        k = e["metrics"]
        for run in REMARK1_RUNS:
            g = lambda key, run=run, k=k: k.get(f"{run}_{key}")  # noqa: E731
            dur, fwd, at = g("backward_duration"), g("forward_time"), g("first_start")
            lines.append(
                f"| {run} | {e['profile']} | {_mm(g('first_extreme'))} at "
                f"{'—' if at is None else f'{at:.2f}'} | "
                f"{'—' if dur is None else f'{dur:.2f}'} | {_mm(g('backward_min_u'))} | "
                f"{_mm(g('backward_travel'), '%.3f')} | {'—' if fwd is None else f'{fwd:.2f}'} | "
                f"{g('tilt_peak'):+.4f} | {g('torque_noise_rms'):.3f} | "
                f"{_SIGN_WORDS[g('raw_first_sign')]} |"
            )
    lines.append("")
    lines.append(
        "Agrees (first torque backward, wheel backward, tilt rightward, both moves): "
        + ", ".join(f"{e['profile']}: {'yes' if e['agrees'] else '**no**'}" for e in rows)
        + "."
    )
    return lines


@dataclass(frozen=True)
class FullRun:
    """The default seed's run of one experiment, writing its files into ``out`` (a path string);
    ``root`` is the report's directory (the diagram's path is given relative to it).  ``seed``
    (None: the scenario's) is the sensor-noise seed; with ``headline`` the run also keeps the
    headline table's observation of itself (:func:`twmr_drake.analysis.headline.observation`)."""

    name: str
    profile: str
    out: str
    root: str
    mcap: bool = True
    html: bool = False
    seed: int | None = None
    headline: bool = False


@dataclass(frozen=True)
class ModesTask:
    """The hardware loop's slow mode of experiment ``name`` (or, with ``controller``, of the
    headline's loop of that controller) under ``profile``."""

    profile: str
    name: str = ""
    controller: str = ""


def _seeded(name: str, profile: str, seed: int | None) -> Scenario | None:
    """The experiment's scenario with its sensor-noise seed set to ``seed`` (None: as shipped, or
    no scenario of its own)."""
    if seed is None or not has_own_scenario(name):
        return None
    return dataclasses.replace(scenario_for(name, profile), seed=int(seed))


def _solves_push(name: str, profile: str) -> bool:
    """Whether the experiment's runs solve a push from its displacement (its default run's
    FullRun then gives its tolerance run the force)."""
    return has_own_scenario(name) and has_displacement_push(scenario_for(name, profile))


def run_task(task) -> dict:
    """One task of :func:`reproduce`, in whatever process runs it: plain data in, plain data out."""
    if isinstance(task, FullRun):
        out = Path(task.out)
        out.mkdir(parents=True, exist_ok=True)
        e = run_experiment(
            task.name,
            out,
            profile=task.profile,
            scenario=_seeded(task.name, task.profile, task.seed),
            seed=task.seed,
            mcap=task.mcap,
            html=task.html,
            observe=functools.partial(observation, profile=task.profile) if task.headline else None,
        )
        for key, suffix in (("diagram", ".dot"), ("diagram_svg", ".svg")):
            path = out / f"{task.name}{suffix}"
            if path.exists():
                e[key] = path.relative_to(Path(task.root)).as_posix()
        return e
    if isinstance(task, RunTask):
        observe = functools.partial(observation, profile=task.profile) if task.headline else None
        return run_metrics(task, observe=observe)
    if isinstance(task, HeadlineRun):
        return run_headline(task)
    if isinstance(task, ModesTask):
        if task.controller:
            return headline_modes(task.controller, task.profile)
        return hardware_slow_mode(scenario_for(task.name, task.profile), task.profile)
    raise TypeError(f"not a reproduce task: {task!r}")


@functools.cache
def _shape(name: str, task: str = "", controller: str = "") -> tuple[float, bool]:
    """(simulated duration [s], whether its push is solved from a displacement) of an experiment's
    scenario or of a headline task's; remark1 runs fig15's and fig16's moves and their twins."""
    if task:
        s = headline_scenario(task, controller)
        return s.duration, has_displacement_push(s)
    if name == "fig18":
        return 0.0, False
    if EXPERIMENTS[name].evaluate is not None:
        return 4 * REMARK1_HORIZON, False
    s = scenario_for(name)
    return s.duration, has_displacement_push(s)


#: Rough CPU seconds per simulated second (nominal, a hardware profile), of a push solved from its
#: displacement, and of the files of a FullRun (with / without the MCAP log): only to start the
#: longest tasks first; the results do not depend on them.
_PER_SIM_S = {"nominal": 0.008, "hardware": 0.018}
_PUSH_SOLVE = 0.015
_FILES = (0.9, 0.45)


def _cost(task) -> float:
    """A rough CPU time [s], to start the longest tasks first (the results are keyed by task)."""
    if isinstance(task, ModesTask):
        return 0.2
    if isinstance(task, HeadlineRun):
        duration, push = _shape("", task.task, task.controller)
    else:
        duration, push = _shape(task.name)
    per = _PER_SIM_S["nominal" if task.profile == "nominal" else "hardware"]
    if isinstance(task, RunTask) and task.force is not None:
        push = False  # solved by another run
    cost = duration * per * (1.7 if push else 1.0)
    if isinstance(task, FullRun):
        cost += _FILES[0] if task.mcap else _FILES[1]
    if isinstance(task, RunTask) and task.role == "tolerance":
        cost *= 1.7
    return cost


def _timed(task) -> tuple:
    """(the worker's process id, the task's CPU time [s], its result): for the timing summary."""
    started = time.process_time()
    result = run_task(task)
    return os.getpid(), time.process_time() - started, result


def run_tasks(
    tasks: list,
    pool=None,
    bar=None,
    cpu: dict | None = None,
    then=None,
    workers: int = 2,
    seconds: dict | None = None,
    local: bool = False,
) -> dict:
    """{task: result} of ``tasks`` and of the tasks they lead to: on ``pool`` (an executor of
    ``workers`` processes), with ``local`` here too, or, without a pool, here.

    The longest tasks (:func:`_cost`) start first; ``then(task, result)`` returns the tasks a
    finished one leads to (e.g. the ablations of a verdict that disagrees), which join the queue
    at once, so no worker waits for a stage to end.  Results are keyed by task, so nothing
    depends on which worker ran what or in which order.  ``bar`` (tqdm) advances per finished
    task; ``cpu`` ({process id: CPU seconds}) adds up the tasks' CPU time per process and
    ``seconds`` ({task: CPU seconds}) keeps each task's.  With ``local`` this process runs tasks
    between handing them to the pool: it has imported everything already, so it starts at once
    while the pool's processes start up, and one process fewer imports the package.
    """
    results: dict = {}
    cpu = {} if cpu is None else cpu
    queue: list = []
    order = itertools.count()

    def add(new):
        new = [t for t in new if t not in results]
        for t in new:
            heapq.heappush(queue, (-_cost(t), next(order), t))
        if bar is not None and new:
            bar.total = (bar.total or 0) + len(new)
            bar.refresh()

    def done(task, timed):
        pid, spent, results[task] = timed
        cpu[pid] = cpu.get(pid, 0.0) + spent
        if seconds is not None:
            seconds[task] = spent
        if bar is not None:
            bar.update()
        if then is not None:
            add(then(task, results[task]) or [])

    add(list(dict.fromkeys(tasks)))
    if pool is None:
        while queue:
            task = heapq.heappop(queue)[2]
            done(task, _timed(task))
        return results
    running: dict = {}
    while queue or running:
        # Two tasks in flight per worker: none waits for the next, and a task that joins the
        # queue later still starts before the shorter ones.
        while queue and len(running) < 2 * workers:
            task = heapq.heappop(queue)[2]
            running[pool.submit(_timed, task)] = task
        if local and queue:  # the next task here, then whatever the pool finished meanwhile
            task = heapq.heappop(queue)[2]
            done(task, _timed(task))
            finished = [f for f in running if f.done()]
        else:
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
        for f in finished:
            done(running.pop(f), f.result())
    return results


def _progress_line(e: dict, i: int, n: int) -> str:
    rtf = f", {e['real_time_factor']:.0f}x real time" if "real_time_factor" in e else ""
    fell = f" at {e['fell_at']:.2f} s" if e["fell_at"] is not None else ""
    label = e["verdict"]["label"] if e.get("verdict") else ("yes" if e["agrees"] else "no")
    return (
        f"[{e['profile']} {i}/{n}] {e['name']}: {e['status']}{fell}, agrees with the paper: "
        f"{label} ({e['wall_time_s']:.1f} s{rtf})"
    )


def _kind(task) -> str:
    """What a task is, for the timing summary: "full nominal", "seed hardware", "headline
    hardware", "ablation hardware", "modes hardware", ..."""
    if isinstance(task, FullRun):
        what = "full"
    elif isinstance(task, RunTask):
        what = task.role
    elif isinstance(task, HeadlineRun):
        what = "headline"
    else:
        what = "modes"
    return f"{what} {task.profile}"


def _cpu_by_kind(spent: dict) -> dict:
    """{kind: {"tasks": n, "cpu_s": seconds}} of the tasks' CPU times, the costliest first."""
    out: dict = {}
    for task, seconds in spent.items():
        row = out.setdefault(_kind(task), {"tasks": 0, "cpu_s": 0.0})
        row["tasks"] += 1
        row["cpu_s"] += seconds
    return dict(sorted(out.items(), key=lambda kv: -kv[1]["cpu_s"]))


def _own_run(e: dict, seed: int) -> dict:
    """The default seed's run of an entry, as a verdict counts it."""
    return {
        "seed": seed,
        "agrees": e["agrees"],
        "margin": EXPERIMENTS[e["name"]].margin(
            e["metrics"], e["status"], e["fell_at"], experiment_duration(e["name"])
        ),
        "status": e["status"],
        "fell_at": e["fell_at"],
        "failed_checks": e["failed_checks"],
    }


def _observed_run(run: HeadlineRun, result: dict) -> dict:
    """A headline run taken from an experiment's run (its observation, or the unresolved push)."""
    obs = result.get("headline")
    if obs is None:  # the experiment's push could not be solved for this seed
        obs = unresolved_observation("; ".join(result.get("failed_checks") or []))
    return {**dataclasses.asdict(run), **obs}


def reproduce(
    out: Path,
    names=PAPER_EXPERIMENTS,
    profiles=("nominal",),
    progress: Callable[[str], None] = print,
    *,
    mcap: bool = False,
    html: bool = False,
    seeds: int = DEFAULT_SEEDS,
    seed: int | None = None,
    workers: int | None = None,
    ablations: bool = False,
    headline: bool = False,
    headline_tasks=tuple(HEADLINE_TASKS),
    bar: bool = True,
) -> dict:
    """Run experiments in each profile; write DIR/NAME.png|npz|yaml, report.md and summary.json.

    Every task runs in a worker process (``workers``, default one per core; 1: all in this
    process, the same results bit for bit): per experiment and profile the default seed's run,
    which writes the files; under a noisy profile ``seeds`` − 1 more seeds, metrics only; the
    default seed at the integrator accuracy / 10 (:mod:`twmr_drake.analysis.verdicts`); the
    hardware loop's slow mode of each linear or fuzzy loop; with ``headline`` the claim table
    (:mod:`twmr_drake.analysis.headline`; its runs that are the experiments' own, the FLC's in
    fig8, fig15 and fig16, are not run twice); with ``ablations``, as soon as a hardware verdict
    is known not to agree, the one-effect-off runs of its default seed
    (:mod:`twmr_drake.analysis.explain`).  ``seed`` (None: each scenario's own) is the first
    sensor-noise seed of every verdict and of the headline; the files record it.
    ``headline_tasks`` limits the headline table to those of its tasks.  ``bar`` shows a tqdm
    progress bar over the tasks.
    """
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ScenarioError(f"seed: must be a non-negative integer, got {seed!r}")
    workers = os.cpu_count() or 1 if workers is None else check_workers(workers)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    names, profiles = tuple(names), tuple(profiles)
    simulated = [n for n in names if n != "fig18"]  # fig18 is a computation, not a run
    noisy = {p: is_noisy(p) for p in profiles}
    first_seed = {n: default_seed(n) if seed is None else seed for n in simulated}
    seeds_of = {n: seeds_for(first_seed[n], seeds) for n in simulated}
    head_seeds = seeds_for(0 if seed is None else seed, seeds)
    # The headline's runs that are experiments' runs (same scenario, same seeds): run once.
    shared = {}
    if headline:
        shared = {
            (task, c): n
            for (task, c), n in shared_experiments(simulated).items()
            if seeds_of[n] == head_seeds and task in headline_tasks
        }
    observed = set(shared.values())

    full, verdict_runs, extra, modes_for = [], {}, [], {}
    tolerance_of, tolerance_after = {}, {}  # (name, profile) → its tolerance run; FullRun → one
    for profile in profiles:
        sub = out if len(profiles) == 1 else out / profile
        for name in names:
            run_seed = first_seed.get(name) if seed is not None else None
            task = FullRun(
                name, profile, str(sub), str(out), mcap, html, run_seed, name in observed
            )
            full.append(task)
            if name == "fig18":
                continue
            mine = [task]
            if noisy[profile]:
                mine += [
                    RunTask(name, profile, s, headline=name in observed) for s in seeds_of[name][1:]
                ]
            verdict_runs[(name, profile)] = mine
            extra += mine[1:]
            tight = RunTask(
                name,
                profile,
                seeds_of[name][0],
                default_accuracy(profile) / TIGHTER,
                role="tolerance",
            )
            if _solves_push(name, profile):
                # Its push is the default run's: the tolerance run starts once that one solved it.
                tolerance_after[task] = tight
            else:
                tolerance_of[(name, profile)] = tight
                extra.append(tight)
            if profile != "nominal" and experiment_duration(name):
                gains, _ = linearization_gains(scenario_for(name, profile))
                if gains is not None:
                    modes_for.setdefault((profile, tuple(gains)), []).append(name)
    mode_tasks = [ModesTask(p, name=ns[0]) for (p, _), ns in modes_for.items()]
    head_tasks, head_modes = [], []
    if headline:
        for profile in profiles:
            for task in headline_tasks:
                for c in HEADLINE_CONTROLLERS:
                    for s in head_seeds[: seeds if noisy[profile] else 1]:
                        head_tasks.append(HeadlineRun(task, c, profile, s))
            head_modes += [ModesTask(profile, controller=c) for c in HEADLINE_CONTROLLERS]

    # A hardware verdict's ablations start as soon as its runs are in and it does not agree.
    pending = {key: set(runs) for key, runs in verdict_runs.items()}
    waiting_on = {}
    for key, runs in verdict_runs.items():
        for t in runs:
            waiting_on[t] = key
    verdict_results: dict = {}

    def then(task, result):
        new = []
        if task in tolerance_after:  # the default run solved the push: its force, not solved again
            force = (result.get("push") or {}).get("force")
            tight = dataclasses.replace(tolerance_after[task], force=force)
            tolerance_of[(task.name, task.profile)] = tight
            new.append(tight)
        key = waiting_on.get(task)
        if key is None:
            return new
        verdict_results[task] = result
        pending[key].discard(task)
        name, profile = key
        if pending[key] or not ablations or profile == "nominal":
            return new
        runs = verdict_runs[key]
        passes = sum(bool(verdict_results[t]["agrees"]) for t in runs)
        if agrees(passes, len(runs)):
            return new
        return new + ablation_tasks([name], profile, seed_of=lambda n: seeds_of[n][0])

    head_shared = []  # (HeadlineRun, the experiment task it is)
    for (task, c), n in shared.items():
        for profile in profiles:
            for t in verdict_runs[(n, profile)]:
                s = seeds_of[n][0] if isinstance(t, FullRun) else t.seed
                head_shared.append((HeadlineRun(task, c, profile, s), t))
    head_tasks = [t for t in head_tasks if t not in {h for h, _ in head_shared}]

    first = full + extra + mode_tasks + head_tasks + head_modes
    quiet = None if bar else True  # None: the bar is off when stderr is not a terminal
    # With more than one worker, this process is one of them (run_tasks' ``local``).
    with (
        spawn_pool(workers - 1) if workers > 1 else contextlib.nullcontext() as pool,
        tqdm(total=0, desc="reproduce", unit="run", disable=quiet) as progress_bar,
    ):
        cpu: dict = {}
        spent: dict = {}
        results = run_tasks(
            first, pool, progress_bar, cpu, then, workers - 1, spent, local=pool is not None
        )
    entries = [results[t] for t in full]
    # The headline's runs, before the experiments' entries drop what the headline observed.
    head_runs = [results[t] for t in head_tasks]
    head_runs += [_observed_run(h, results[t]) for h, t in head_shared]

    # Robust verdicts.
    default_runs = {}
    for e in entries:
        if e["name"] == "fig18":
            continue
        key = (e["name"], e["profile"])
        tol = results[tolerance_of[key]]
        own = _own_run(e, seeds_of[e["name"]][0])
        default_runs[key] = own
        seed_runs = [results[t] for t in verdict_runs[key][1:]]
        e["agrees_at_default_seed"] = e["agrees"]
        e["verdict"] = robust_verdict([own] + seed_runs, tol)
        e["agrees"] = e["verdict"]["agrees"]
        e["seed_runs"] = seed_runs
        e["tolerance_run"] = tol
        e.pop("headline", None)
        for r in seed_runs:
            r.pop("headline", None)

    # The hardware loops' slow modes and the one-effect-off runs.
    modes = {}
    for ((p, _), ns), t in zip(modes_for.items(), mode_tasks):
        for n in ns:
            modes[(n, p)] = results[t]
    # Every hardware verdict that does not agree is explained on the hardware loop, also the ones
    # not counted (the paper's own simulation, fig7).
    disagreeing = [
        e
        for e in entries
        if e["profile"] != "nominal" and e["name"] != "fig18" and not e["verdict"]["agrees"]
    ]
    ablation_runs: dict = {}
    for t, r in results.items():
        if isinstance(t, RunTask) and t.role == "ablation":
            ablation_runs.setdefault((t.name, t.profile), {})[t] = r
    for e in disagreeing:
        key = (e["name"], e["profile"])
        summary_ = None
        if key in ablation_runs:
            planned = ablation_tasks([e["name"]], e["profile"], seed_of=lambda n: seeds_of[n][0])
            summary_ = ablation_summary(default_runs[key], [ablation_runs[key][t] for t in planned])
            e["ablations"] = summary_
        if experiment_duration(e["name"]):
            scenario = scenario_for(e["name"], e["profile"])
            # the modes are shared by the loops with the same gains; what the gains are is its own
            e["slow_mode"] = {
                **(modes.get(key) or {}),
                "gains_kind": linearization_gains(scenario)[1],
                "flat": scenario.slope_deg != 0.0,  # the loop is linearized on flat ground
            }
        else:
            e["slow_mode"] = {"gains_kind": "it has no loop of its own (measured on other runs)"}
        e["reason"] = hardware_explanation(
            e["name"], e["verdict"], default_runs[key], e["slow_mode"], summary_
        )
    for e in entries:
        progress(_progress_line(e, names.index(e["name"]) + 1, len(names)))

    summary = {
        "profile": profiles[0] if len(profiles) == 1 else list(profiles),
        "seeds": seeds,
        "seed": seed,
        "workers": workers,
        "verdict_rule": verdict_rule(seeds),
        "experiments": entries,
        "ablations_run": bool(ablations),
    }
    summary["headline"] = None
    if headline:
        rank = {t: i for i, t in enumerate(HEADLINE_TASKS)}
        rank_c = {c: i for i, c in enumerate(HEADLINE_CONTROLLERS)}
        head_runs.sort(
            key=lambda r: (
                profiles.index(r["profile"]),
                rank[r["task"]],
                rank_c[r["controller"]],
                r["seed"],
            )
        )
        table = headline_table(head_runs)
        by_profile: dict = {}
        for t in head_modes:
            by_profile.setdefault(t.profile, {})[t.controller] = results[t]
        summary["headline"] = {
            "table": table,
            "modes": by_profile,
            "claims": {
                p: claim_sentence(p, tasks, by_profile.get(p)) for p, tasks in table.items()
            },
            "shared": {f"{task} / {c}": n for (task, c), n in shared.items()},
            "runs": head_runs,
        }
    summary["tasks"] = len(results)
    summary["wall_time_s"] = time.perf_counter() - started
    summary["timing"] = {  # CPU seconds of the tasks, in all and in the busiest process
        "task_cpu_s": sum(cpu.values()),
        "busiest_worker_cpu_s": max(cpu.values(), default=0.0),
        "processes": len(cpu),
        "by_kind": _cpu_by_kind(spent),
    }
    files.write_text(out / "summary.json", json_text(summary, indent=2))
    write_report(summary, out / "report.md")
    t = summary["timing"]
    progress(
        f"wrote {out}/report.md and summary.json; total wall time {summary['wall_time_s']:.1f} s "
        f"({summary['tasks']} tasks, {t['task_cpu_s']:.1f} s CPU in {t['processes']} "
        f"process(es), the busiest {t['busiest_worker_cpu_s']:.1f} s)"
    )
    return summary


#: What differs between two runs of reproduce whatever the workers (volatile): the timings and the
#: worker count.
VOLATILE_KEYS = frozenset({"wall_time_s", "real_time_factor", "workers", "timing"})


def _stable(obj):
    if isinstance(obj, dict):
        return {k: _stable(v) for k, v in obj.items() if k not in VOLATILE_KEYS}
    if isinstance(obj, list):
        return [_stable(v) for v in obj]
    return obj


def bench_reproduce(
    names=PAPER_EXPERIMENTS,
    profiles=("nominal", "hardware"),
    *,
    workers: int | None = None,
    seeds: int = DEFAULT_SEEDS,
    progress: Callable[[str], None] = print,
) -> dict:
    """The wall time of :func:`reproduce` (its default report, into temporary directories) run
    serially (``workers=1``) and on ``workers`` processes (default one per core), in the same
    process one after the other, and whether the two summaries are the same but for the timings.

    Returns ``serial_wall_s``, ``parallel_wall_s``, ``speedup`` (their ratio), ``workers``,
    ``tasks``, each run's ``task_cpu_s`` and ``busiest_worker_cpu_s``, and ``same_results``.
    """
    workers = os.cpu_count() or 1 if workers is None else check_workers(workers)
    runs = {}
    for w in (1, workers):
        with tempfile.TemporaryDirectory(prefix="twmr-bench-") as tmp:
            started = time.perf_counter()
            summary = reproduce(
                Path(tmp),
                names=names,
                profiles=profiles,
                progress=lambda s: None,
                seeds=seeds,
                workers=w,
                bar=False,
            )
            runs[w] = (time.perf_counter() - started, summary)
        progress(
            f"reproduce with {w} worker(s): {runs[w][0]:.1f} s wall, "
            f"{summary['timing']['task_cpu_s']:.1f} s of task CPU ({summary['tasks']} tasks)"
        )
    (serial, a), (parallel, b) = runs[1], runs[workers]
    out = {
        "names": list(names),
        "profiles": list(profiles),
        "workers": workers,
        "tasks": a["tasks"],
        "serial_wall_s": serial,
        "parallel_wall_s": parallel,
        "speedup": serial / parallel,
        "serial_task_cpu_s": a["timing"]["task_cpu_s"],
        "parallel_task_cpu_s": b["timing"]["task_cpu_s"],
        "parallel_busiest_worker_cpu_s": b["timing"]["busiest_worker_cpu_s"],
        "same_results": json_text(_stable(a)) == json_text(_stable(b)),
    }
    progress(
        f"reproduce: serial {serial:.1f} s, {workers} workers {parallel:.1f} s wall "
        f"(speed-up {out['speedup']:.2f}x); the same results: {out['same_results']}"
    )
    return out
