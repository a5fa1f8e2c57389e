"""``twmr-drake reproduce``: run the paper's experiments; write figures, arrays, report, summary.

For each experiment of :data:`PAPER_EXPERIMENTS` and each model profile, :func:`run_experiment`
simulates the shipped scenario, judges the outcome against the paper's by the experiment's criterion
(:mod:`twmr_drake.analysis.experiments`) and, where they disagree, gives the reason found
(:func:`explain`: the failed checks and the linear analysis of the sampled loop).
:func:`reproduce` writes ``report.md`` (the paper's outcome beside the simulation's, one column per
profile) and ``summary.json``.
"""

import dataclasses
import os
import time
from collections.abc import Callable
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from twmr_drake import files
from twmr_drake.analysis.calibration import FIT_SET, VALIDATION_SET
from twmr_drake.analysis.experiments import (
    EXPERIMENTS,
    REMARK1_RUNS,
    REMARK1_THRESHOLD,
    equivalent_gain_study,
    experiment_metrics,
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
    headline_table,
    run_headline,
)
from twmr_drake.analysis.pool import process_pool
from twmr_drake.analysis.verdicts import (
    DEFAULT_SEEDS,
    TIGHTER,
    RunTask,
    default_accuracy,
    default_seed,
    experiment_duration,
    is_noisy,
    robust_verdict,
    run_metrics,
    seeds_for,
)
from twmr_drake.io.outputs import write_run_files, write_study_files
from twmr_drake.io.sections import (
    ablation_section,
    agrees_cell,
    disagreement_lines,
    headline_section,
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
) -> dict:
    """Run one experiment; write NAME.png, .npz, .yaml (and .mcap, .html) into ``out``.

    Returns its summary entry (status, metrics, the paper's outcome, agreement, reason, timing).
    """
    exp = EXPERIMENTS[name]
    if exp.evaluate is not None:  # measured on other scenarios' runs (remark1): no scenario
        return _evaluated_entry(name, out if write_files else None, profile)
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
    if scenario.push is not None:
        entry["push"] = jsonable(dataclasses.asdict(scenario.push))

    return entry


def _evaluated_entry(name: str, out: Path | None, profile: str) -> dict:
    """The summary entry of an experiment measured on other scenarios' runs
    (``Experiment.evaluate``); its metrics are also written to NAME.json in ``out``."""
    exp = EXPERIMENTS[name]
    started = time.perf_counter()
    metrics, status, fell_at = exp.evaluate(profile)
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
    """report.md: one row per experiment (and profile), then the reasons for disagreements."""
    exps = summary["experiments"]
    profiles = list(dict.fromkeys(e["profile"] for e in exps))
    names = list(dict.fromkeys(e["name"] for e in exps))
    by = {(e["name"], e["profile"]): e for e in exps}
    lines = [
        "# twmr_drake: the paper's experiments, simulated",
        "",
        f"Profiles: {', '.join(profiles)}. Generated by `twmr-drake reproduce`; each row "
        "compares the paper's reported outcome with what the simulation shows, by the criterion "
        "listed in summary.json.",
        "",
    ]
    header = (
        "| experiment | paper | hardware calibration | "
        + " | ".join(f"{p}: simulation | {p}: agrees" for p in profiles)
        + " |"
    )
    lines += [header, "|" + "---|" * (3 + 2 * len(profiles))]
    for n in names:
        row = [n, EXPERIMENTS[n].paper, calibration_role(n)]
        for p in profiles:
            e = by.get((n, p))
            row += ["—", "—"] if e is None else [_observed(e), agrees_cell(e)]
        lines.append("| " + " | ".join(row) + " |")
    lines += _push_section(exps) + _eq13_section(exps) + _remark1_section(exps)
    lines += ["", CALIBRATION_NOTE, ""]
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
    diagrams = [(e["name"], e["profile"], e["diagram"]) for e in exps if e.get("diagram")]
    if diagrams:
        lines += [
            "",
            "## Diagrams",
            "",
            "Each experiment's Drake diagram (`GetGraphvizString`; "
            "render with `dot -Tsvg NAME.dot`):",
            "",
        ]
        for n, p, dot_path in diagrams:
            dot = Path(path.parent, dot_path)
            source = dot.read_text() if dot.exists() else ""
            lines += [
                f'<details><summary>{n} ({p}): <a href="{dot_path}">{dot_path}</a></summary>',
                "",
                "```dot",
                source.strip(),
                "```",
                "",
                "</details>",
                "",
            ]
    files.write_text(path, "\n".join(lines) + "\n")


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
    ``root`` is the report's directory (the diagram's path is given relative to it)."""

    name: str
    profile: str
    out: str
    root: str
    mcap: bool = True
    html: bool = False


@dataclass(frozen=True)
class ModesTask:
    """The hardware loop's slow mode of experiment ``name`` (or, with ``controller``, of the
    headline's loop of that controller) under ``profile``."""

    profile: str
    name: str = ""
    controller: str = ""


def run_task(task) -> dict:
    """One task of :func:`reproduce`, in whatever process runs it: plain data in, plain data out."""
    if isinstance(task, FullRun):
        out = Path(task.out)
        out.mkdir(parents=True, exist_ok=True)
        e = run_experiment(task.name, out, profile=task.profile, mcap=task.mcap, html=task.html)
        if (out / f"{task.name}.dot").exists():
            e["diagram"] = str((out / f"{task.name}.dot").relative_to(Path(task.root)))
        return e
    if isinstance(task, RunTask):
        return run_metrics(task)
    if isinstance(task, HeadlineRun):
        return run_headline(task)
    if isinstance(task, ModesTask):
        if task.controller:
            return headline_modes(task.controller, task.profile)
        return hardware_slow_mode(scenario_for(task.name, task.profile), task.profile)
    raise TypeError(f"not a reproduce task: {task!r}")


def _cost(task) -> float:
    """A rough relative cost, to start the longest tasks first (the results keep task order)."""
    if isinstance(task, ModesTask):
        return 3.0
    if isinstance(task, HeadlineRun):
        duration = 20.0
    else:
        duration = experiment_duration(task.name) or 20.0
    cost = duration * (1.0 if task.profile == "nominal" else 2.5)
    if isinstance(task, FullRun):
        cost += 25.0 + (15.0 if task.mcap else 0.0)
    if isinstance(task, RunTask) and task.role == "tolerance":
        cost *= 1.5
    return cost


def _timed(task) -> tuple:
    """(the worker's process id, the task's CPU time [s], its result): for the timing summary."""
    started = time.process_time()
    result = run_task(task)
    return os.getpid(), time.process_time() - started, result


def run_tasks(tasks: list, pool=None, bar=None, cpu: dict | None = None) -> list:
    """The results of ``tasks`` in task order: on ``pool`` (an executor) or, without one, here;
    ``bar`` (tqdm) advances per finished task; ``cpu`` ({process id: CPU seconds}) adds up the
    tasks' CPU time per process."""
    results: list = [None] * len(tasks)
    cpu = {} if cpu is None else cpu

    def done(i, timed):
        pid, seconds, results[i] = timed
        cpu[pid] = cpu.get(pid, 0.0) + seconds
        if bar is not None:
            bar.update()

    if pool is None:
        for i, t in enumerate(tasks):
            done(i, _timed(t))
        return results
    order = sorted(range(len(tasks)), key=lambda i: -_cost(tasks[i]))
    futures = {pool.submit(_timed, tasks[i]): i for i in order}
    for f in as_completed(futures):
        done(futures[f], f.result())
    return results


def _progress_line(e: dict, i: int, n: int) -> str:
    rtf = f", {e['real_time_factor']:.0f}x real time" if "real_time_factor" in e else ""
    fell = f" at {e['fell_at']:.2f} s" if e["fell_at"] is not None else ""
    label = e["verdict"]["label"] if e.get("verdict") else ("yes" if e["agrees"] else "no")
    return (
        f"[{e['profile']} {i}/{n}] {e['name']}: {e['status']}{fell}, agrees with the paper: "
        f"{label} ({e['wall_time_s']:.1f} s{rtf})"
    )


def reproduce(
    out: Path,
    names=PAPER_EXPERIMENTS,
    profiles=("nominal",),
    progress: Callable[[str], None] = print,
    *,
    mcap: bool = True,
    html: bool = False,
    seeds: int = DEFAULT_SEEDS,
    workers: int | None = None,
    ablations: bool = False,
    headline: bool = False,
    bar: bool = True,
) -> dict:
    """Run experiments in each profile; write DIR/NAME.png|npz|yaml, report.md and summary.json.

    Every task runs in a worker process (``workers``, default one per core; 1: all in this
    process, the same results bit for bit): per experiment and profile the default seed's run,
    which writes the files; under a noisy profile ``seeds`` − 1 more seeds, metrics only; the
    default seed at the integrator accuracy / 10 (:mod:`twmr_drake.analysis.verdicts`); the
    hardware loop's slow mode of each linear or fuzzy loop; with ``headline`` the claim table
    (:mod:`twmr_drake.analysis.headline`); then, with ``ablations``, the one-effect-off runs of
    every hardware disagreement (:mod:`twmr_drake.analysis.explain`).  ``bar`` shows a tqdm
    progress bar over the tasks.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    workers = os.cpu_count() or 1 if workers is None else int(workers)
    started = time.perf_counter()
    names, profiles = tuple(names), tuple(profiles)
    simulated = [n for n in names if n != "fig18"]  # fig18 is a computation, not a run
    noisy = {p: is_noisy(p) for p in profiles}
    seeds_of = {n: seeds_for(default_seed(n), seeds) for n in simulated}

    full, extra, modes_for = [], [], {}
    for profile in profiles:
        sub = out if len(profiles) == 1 else out / profile
        for name in names:
            full.append(FullRun(name, profile, str(sub), str(out), mcap, html))
            if name == "fig18":
                continue
            if noisy[profile]:
                extra += [RunTask(name, profile, s) for s in seeds_of[name][1:]]
            tight = default_accuracy(profile) / TIGHTER
            extra.append(RunTask(name, profile, seeds_of[name][0], tight, role="tolerance"))
            if profile != "nominal" and experiment_duration(name):
                gains, _ = linearization_gains(scenario_for(name, profile))
                if gains is not None:
                    modes_for.setdefault((profile, tuple(gains)), []).append(name)
    mode_tasks = [ModesTask(p, name=ns[0]) for (p, _), ns in modes_for.items()]
    head_tasks, head_modes = [], []
    if headline:
        for profile in profiles:
            for task in HEADLINE_TASKS:
                for c in HEADLINE_CONTROLLERS:
                    for seed in seeds_for(0, seeds if noisy[profile] else 1):
                        head_tasks.append(HeadlineRun(task, c, profile, seed))
            head_modes += [ModesTask(profile, controller=c) for c in HEADLINE_CONTROLLERS]
    first = full + extra + mode_tasks + head_tasks + head_modes
    with (
        process_pool(workers) as pool,
        tqdm(total=len(first), desc="reproduce", unit="run", disable=not bar) as progress_bar,
    ):
        cpu: dict = {}
        results = run_tasks(first, pool, progress_bar, cpu)
        entries = results[: len(full)]
        rest = iter(results[len(full) :])
        extra_runs = [next(rest) for _ in extra]
        mode_results = [next(rest) for _ in mode_tasks]
        head_runs = [next(rest) for _ in head_tasks]
        head_mode_results = [next(rest) for _ in head_modes]

        # Robust verdicts.
        seed_runs, tolerance_runs = {}, {}
        for t, r in zip(extra, extra_runs):
            if t.role == "tolerance":
                tolerance_runs[(t.name, t.profile)] = r
            else:
                seed_runs.setdefault((t.name, t.profile), []).append(r)
        default_runs = {}
        for e in entries:
            if e["name"] == "fig18":
                continue
            key = (e["name"], e["profile"])
            own = {
                "seed": seeds_of[e["name"]][0],
                "agrees": e["agrees"],
                "margin": EXPERIMENTS[e["name"]].margin(
                    e["metrics"], e["status"], e["fell_at"], experiment_duration(e["name"])
                ),
                "status": e["status"],
                "fell_at": e["fell_at"],
                "failed_checks": e["failed_checks"],
            }
            default_runs[key] = own
            e["agrees_at_default_seed"] = e["agrees"]
            e["verdict"] = robust_verdict([own] + seed_runs.get(key, []), tolerance_runs.get(key))
            e["agrees"] = e["verdict"]["agrees"]
            e["seed_runs"] = seed_runs.get(key, [])
            e["tolerance_run"] = tolerance_runs.get(key)

        # The hardware loops' slow modes, then (with ablations) the one-effect-off runs.
        modes = {}
        for ((p, _), ns), m in zip(modes_for.items(), mode_results):
            for n in ns:
                modes[(n, p)] = m
        # Every hardware verdict that does not agree is explained on the hardware loop, also the
        # ones not counted (the paper's own simulation, fig7).
        disagreeing = [
            e
            for e in entries
            if e["profile"] != "nominal" and e["name"] != "fig18" and not e["verdict"]["agrees"]
        ]
        ablation_runs: dict = {}
        if ablations and disagreeing:
            tasks = []
            for e in disagreeing:
                tasks += ablation_tasks([e["name"]], e["profile"])
            progress_bar.total += len(tasks)
            progress_bar.refresh()
            for t, r in zip(tasks, run_tasks(tasks, pool, progress_bar, cpu)):
                ablation_runs.setdefault((t.name, t.profile), []).append(r)

    for e in disagreeing:
        key = (e["name"], e["profile"])
        summary_ = None
        if key in ablation_runs:
            summary_ = ablation_summary(default_runs[key], ablation_runs[key])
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
        "workers": workers,
        "verdict_rule": verdict_rule(seeds),
        "experiments": entries,
        "ablations_run": bool(ablations),
    }
    summary["headline"] = None
    if headline:
        table = headline_table(head_runs)
        by_profile: dict = {}
        for t, m in zip(head_modes, head_mode_results):
            by_profile.setdefault(t.profile, {})[t.controller] = m
        summary["headline"] = {
            "table": table,
            "modes": by_profile,
            "claims": {
                p: claim_sentence(p, tasks, by_profile.get(p)) for p, tasks in table.items()
            },
            "runs": head_runs,
        }
    summary["tasks"] = len(first) + sum(len(v) for v in ablation_runs.values())
    summary["wall_time_s"] = time.perf_counter() - started
    summary["timing"] = {  # CPU seconds of the tasks, in all and in the busiest process
        "task_cpu_s": sum(cpu.values()),
        "busiest_worker_cpu_s": max(cpu.values(), default=0.0),
        "processes": len(cpu),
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
