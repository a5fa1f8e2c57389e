"""The paper's headline claim: the T–S FLC does better than the linear controllers k and 2k.

:data:`CONTROLLERS` (the registry's flc, linear_k, linear_2k and, for scale, lqr) run the four
:data:`TASKS` (a tilt start, the paper's push, reference (3)–(4), reference (15); the scenarios of
:func:`twmr_drake.analysis.compare.task_scenario`, the push task Fig. 8's scenario with the
controller swapped) in each profile — over the sensor-noise seeds under a noisy profile.  The table
(:func:`headline_table`) gives per cell the runs that fall, the runs that settle, the median
settling time and the evidence for a mechanism (drive saturation, the speed limit, the FLC's
membership ranges exceeded, the loop's slow mode); :func:`compare_cells` decides which of two
controllers does better in a task and :func:`claim_sentence` says, from the table alone, whether
the claim holds in the profile and by which mechanism.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from dataclasses import dataclass

import numpy as np

from twmr_drake.analysis.compare import comparison_metrics, task_scenario
from twmr_drake.analysis.experiments import EXPERIMENTS, has_own_scenario, scenario_for
from twmr_drake.analysis.explain import hardware_slow_mode, nominal_slow_mode
from twmr_drake.analysis.verdicts import UNRESOLVED, has_displacement_push, profile_config
from twmr_drake.control.registry import controller_config
from twmr_drake.errors import ScenarioError
from twmr_drake.model.paper import PAPER_RANGES
from twmr_drake.scenarios import Fuzzy, Scenario
from twmr_drake.sim.runner import simulate

__all__ = [
    "CONTROLLERS",
    "TASKS",
    "HeadlineRun",
    "headline_scenario",
    "shared_experiments",
    "observation",
    "unresolved_observation",
    "run_headline",
    "headline_modes",
    "headline_table",
    "compare_cells",
    "claim_sentence",
]

#: The compared controllers (control/registry.py names): the claim's three, and the LQR for scale.
CONTROLLERS = ("flc", "linear_k", "linear_2k", "lqr")
#: task → (the compare task, or the paper's experiment, it is built on; what it is).
TASKS = {
    "tilt": ("tilt", "regulation from a 0.1 rad tilt"),
    "push": ("fig8", "Fig. 8's scenario and push (0.15 m of wheel travel at 15 s)"),
    "reference (3)-(4)": ("setpoint", "x_d = 1.5 m along reference (3)-(4)"),
    "reference (15)": ("setpoint_modified", "x_d = 1.5 m along the modified reference (15)"),
}
#: A difference in settling time or IAE below this fraction is a tie.
TIE = 0.1
#: A run reaching this share of the drive's limit (torque, or wheel speed relative to the body)
#: counts as saturated.
SATURATED_AT = 0.98
#: The saturation evidence is taken while |θ| stays below this [rad] (before a fall).
BALANCING_TILT = 0.2


def headline_scenario(task: str, controller: str) -> Scenario:
    """The scenario of one headline task with one controller.

    The push task is the paper's own (Fig. 8's scenario with the controller swapped), so that the
    FLC's push runs are fig8's runs (:func:`shared_experiments`)."""
    if task not in TASKS:
        raise ValueError(f"unknown headline task {task!r}; known: {', '.join(TASKS)}")
    base = TASKS[task][0]
    if base in EXPERIMENTS:
        s = scenario_for(base)
        return dataclasses.replace(
            s,
            controller=controller_config(controller),
            name=f"headline_{task}_{controller}",
            description=TASKS[task][1],
        )
    return task_scenario(base, controller)


def _unnamed(s: Scenario) -> Scenario:
    return dataclasses.replace(s, name="", description="")


def shared_experiments(names) -> dict:
    """{(task, controller): experiment}: the headline runs that are runs of the paper's
    experiments in ``names`` (the same scenario but for its name and description), so that
    ``reproduce`` runs them once."""
    scenarios = {n: _unnamed(scenario_for(n)) for n in names if has_own_scenario(n)}
    out = {}
    for task in TASKS:
        for c in CONTROLLERS:
            mine = _unnamed(headline_scenario(task, c))
            for n, s in scenarios.items():
                if s == mine:
                    out[(task, c)] = n
                    break
    return out


@dataclass(frozen=True)
class HeadlineRun:
    """One run of the table: ``task`` with ``controller`` under ``profile`` at ``seed``."""

    task: str
    controller: str
    profile: str
    seed: int


def _saturation(result, profile: str) -> dict:
    """How close a run came to the drive's limits while it was still balancing (before |θ| first
    passed :data:`BALANCING_TILT`; a fall saturates everything on its way down), and, for the FLC,
    the share of samples with |e_j| > m_j per axis (the measured error it read)."""
    out = {"torque_saturated": False, "speed_saturated": False, "range_exceeded": None}
    hw = profile_config(profile)
    r = result.scenario.plant.params.wheel_radius
    over = np.flatnonzero(np.abs(result.state[:, 2]) > BALANCING_TILT)
    n = int(over[0]) if len(over) else len(result.t)
    if hw.actuation and n > 0:
        limit = hw.motor.torque_limit
        if limit is not None:
            out["torque_saturated"] = bool(
                np.max(np.abs(result.torque[:n])) >= SATURATED_AT * limit
            )
        if hw.motor.limit_voltage:
            relative = result.state[:n, 1] - r * result.state[:n, 3]  # r (ẋ/r − θ̇)
            out["speed_saturated"] = bool(
                np.max(np.abs(relative)) >= SATURATED_AT * hw.motor.no_load_wheel_speed(r)
            )
    if isinstance(result.scenario.controller, Fuzzy) and n > 0:
        e = result.measured[:n] - result.reference[:n]
        ranges = np.asarray(result.scenario.controller.ranges, dtype=float)
        out["range_exceeded"] = [float(v) for v in np.mean(np.abs(e) > ranges, axis=0)]
    return out


def observation(result, profile: str) -> dict:
    """What the table keeps of one run (a SimulationResult under ``profile``): the comparison
    metrics and the saturation evidence."""
    return {**comparison_metrics(result), **_saturation(result, profile)}


def unresolved_observation(error: str) -> dict:
    """The observation of a run whose push could not be solved: the loop moves the wheel farther
    than the push asks without one, so it does not settle."""
    return {
        "status": UNRESOLVED,
        "fell_at": None,
        "settled": False,
        "settling_time": None,
        "iae_e1": None,
        "torque_saturated": False,
        "speed_saturated": False,
        "range_exceeded": None,
        "error": error,
    }


def run_headline(run: HeadlineRun) -> dict:
    """Simulate one run (no files): plain data (the run, then its :func:`observation`)."""
    scenario = headline_scenario(run.task, run.controller)
    try:
        result = simulate(scenario, hardware=profile_config(run.profile), seed=run.seed)
    except ScenarioError as exc:
        if not has_displacement_push(scenario):
            raise
        return {**dataclasses.asdict(run), **unresolved_observation(str(exc))}
    return {**dataclasses.asdict(run), **observation(result, run.profile)}


def headline_modes(controller: str, profile: str) -> dict:
    """The slow mode of one controller's loop in a profile (on the tilt task's flat scenario):
    the nominal plant's ZOH loop, or the hardware loop's smooth part."""
    scenario = headline_scenario("tilt", controller)
    if profile == "nominal":
        from_gains = nominal_slow_mode(scenario)
    else:
        from_gains = hardware_slow_mode(scenario, profile)
    return {"controller": controller, "profile": profile, **from_gains}


def _median(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(values) if values else None


def headline_table(runs: list[dict]) -> dict:
    """{profile: {task: {controller: cell}}}: per cell ``runs``, ``falls``, ``settled``, the
    median settling time (over the runs that settled), the median IAE of the wheel error, and the
    runs with the drive's torque or speed saturated; the FLC's median share of samples with
    |e_j| > m_j per axis."""
    table: dict = {}
    for r in runs:
        cell = (
            table.setdefault(r["profile"], {})
            .setdefault(r["task"], {})
            .setdefault(r["controller"], {"runs": []})
        )
        cell["runs"].append(r)
    for tasks in table.values():
        for controllers in tasks.values():
            for cell in controllers.values():
                rs = cell.pop("runs")
                cell.update(
                    runs=len(rs),
                    falls=sum(r["status"] == "fell" for r in rs),
                    settled=sum(bool(r["settled"]) for r in rs),
                    unresolved=sum(r["status"] == UNRESOLVED for r in rs),
                    settling_time=_median([r["settling_time"] for r in rs if r["settled"]]),
                    iae_e1=_median([r["iae_e1"] for r in rs]),
                    fell_at=_median([r["fell_at"] for r in rs if r["status"] == "fell"]),
                    torque_saturated=sum(bool(r["torque_saturated"]) for r in rs),
                    speed_saturated=sum(bool(r["speed_saturated"]) for r in rs),
                )
                exceeded = [r["range_exceeded"] for r in rs if r.get("range_exceeded")]
                if exceeded:
                    cell["range_exceeded"] = [
                        float(v) for v in np.median(np.asarray(exceeded), axis=0)
                    ]
    return table


def compare_cells(a: dict, b: dict) -> tuple[str, str]:
    """Whether controller a does "better", "worse" or the same ("tie") as b in one task, and on
    what: fewer runs that fall, then more runs that settle, then (all settled) a settling time
    shorter by more than :data:`TIE`, then (none settled) an IAE of the wheel error lower by more
    than :data:`TIE`."""
    fa, fb = a["falls"] / a["runs"], b["falls"] / b["runs"]
    if fa != fb:
        return ("better" if fa < fb else "worse"), "falls"
    sa, sb = a["settled"] / a["runs"], b["settled"] / b["runs"]
    if sa != sb:
        return ("better" if sa > sb else "worse"), "settles"
    if sa > 0 and a["settling_time"] is not None and b["settling_time"] is not None:
        ta, tb = a["settling_time"], b["settling_time"]
        if abs(ta - tb) > TIE * max(ta, tb):
            return ("better" if ta < tb else "worse"), "settling time"
        return "tie", "settling time"
    if fa == 1.0:
        return "tie", "falls"
    ia, ib = a.get("iae_e1"), b.get("iae_e1")
    if ia is not None and ib is not None and abs(ia - ib) > TIE * max(ia, ib):
        return ("better" if ia < ib else "worse"), "wheel error (IAE)"
    return "tie", "wheel error (IAE)"


_NAMES = {"flc": "the FLC", "linear_k": "k", "linear_2k": "2k", "lqr": "the LQR"}


def _fraction(n: int, runs: int) -> str:
    return f"{n}/{runs}"


def _same_linearization(a: dict | None, b: dict | None) -> bool:
    return bool(
        a
        and b
        and a.get("sigma") is not None
        and b.get("sigma") is not None
        and abs(a["sigma"] - b["sigma"]) < 1e-6
        and abs(a["zeta"] - b["zeta"]) < 1e-6
    )


def _mechanisms(loser: str, winner: str, cell: dict, modes: dict, on: str) -> list[tuple]:
    """Why ``loser`` did worse than ``winner`` in a cell, as (tag, text) pairs: the evidence the
    table holds (drive saturation and the speed limit before a fall, the FLC's membership ranges
    exceeded, the loops' slow modes)."""
    why = []
    if on == "falls":
        if cell.get("torque_saturated"):
            why.append(("torque", "drive torque saturation before the fall"))
        if cell.get("speed_saturated"):
            why.append(("speed", "the wheel at the speed limit before the fall"))
    exceeded = cell.get("range_exceeded")
    if loser == "flc" and exceeded and max(exceeded) > 0.05:
        j = int(np.argmax(exceeded))
        axis = ["x", "x-dot", "theta", "theta-dot"][j]
        why.append(
            (
                "membership",
                f"membership saturation ({axis} error beyond m{j + 1} = {PAPER_RANGES[j]:.3g} in "
                f"{100 * exceeded[j]:.0f} % of the samples, where its gain falls below k)",
            )
        )
    ml, mw = modes.get(loser), modes.get(winner)
    if _same_linearization(ml, mw):
        if loser == "flc":
            why.append(
                (
                    "gain",
                    f"the same linearized loop as {_NAMES[winner]} (σ = {ml['sigma']:+.3f} 1/s), "
                    "but its gain falls from 2k at the origin toward k away from it (Fig. 18)",
                )
            )
    elif ml and ml.get("sigma") is not None:
        sl, zl = ml["sigma"], ml["zeta"]
        sw = mw.get("sigma") if mw else None
        if sl > 0:
            than = f" vs {sw:+.3f}" if sw is not None else ""
            faster = "faster-" if sw is not None and sl > sw else ""
            why.append(("slow", f"a {faster}growing slow mode (σ = {sl:+.3f}{than} 1/s)"))
        elif on != "falls" and mw and mw.get("zeta") is not None and zl < mw["zeta"] - 0.01:
            why.append(("slow", f"a less damped slow mode (ζ = {zl:.3f} vs {mw['zeta']:.3f})"))
    return why


def _cell_text(cell: dict) -> str:
    bits = []
    if cell["falls"]:
        bits.append(f"falls {_fraction(cell['falls'], cell['runs'])}")
    if cell["settled"]:
        bits.append(
            f"settles {_fraction(cell['settled'], cell['runs'])} in {cell['settling_time']:.1f} s"
        )
    elif not cell["falls"] or cell["falls"] < cell["runs"]:
        bits.append("never settles")
    if cell.get("unresolved"):
        bits.append(f"push unresolved {_fraction(cell['unresolved'], cell['runs'])}")
    return ", ".join(bits)


def _outcomes(outcomes: list[str]) -> str:
    n = {o: outcomes.count(o) for o in ("better", "tie", "worse")}
    return (
        f"does better in {n['better']}, ties in {n['tie']} and does worse in {n['worse']} of "
        f"{len(outcomes)} tasks"
    )


def _join(items: dict) -> str:
    """ "text (task, task); text (task)" of {text: [tasks]}."""
    return "; ".join(f"{text} ({', '.join(tasks)})" for text, tasks in items.items())


#: The short name of each mechanism :func:`_mechanisms` tags, for the one-sentence verdict.
_SHORT = {
    "torque": "drive torque saturation before a fall",
    "speed": "the wheel at the speed limit before a fall",
    "membership": "the FLC's membership saturation (its gain below k)",
    "gain": "the FLC's gain falling from 2k toward k away from the origin",
    "slow": "a growing or less damped slow mode",
}


def claim_sentence(profile: str, tasks: dict, modes: dict | None = None) -> dict:
    """Whether the claim (the FLC does better than k and 2k) holds in ``profile`` and why, from
    its table ``tasks`` ({task: {controller: cell}}) and the loops' slow modes ``modes``
    ({controller: modes}).

    Returns ``holds`` ("yes": the FLC does better than both in every task; "partly": better than
    one of them in some task; "no"), ``wins`` (the tasks it does better than both in),
    ``per_task`` ({task: {"vs k": outcome, "on vs k": what decided, "vs 2k": ..., ...}}),
    ``details`` (one clause per decided comparison: who lost, on what, the evidence), the
    ``sentence`` (one plain sentence: whether the claim holds, how often the FLC wins against
    each, and by which mechanisms it wins and loses) and ``because`` (the evidence per rival).
    """
    modes = modes or {}
    per_task, wins, details = {}, [], []
    by_rival = {
        r: {"outcomes": [], "won": {}, "lost": {}, "tied": [], "won_tags": {}, "lost_at": []}
        for r in ("linear_k", "linear_2k")
    }
    for task, cells in tasks.items():
        row = {}
        for rival, acc in by_rival.items():
            outcome, on = compare_cells(cells["flc"], cells[rival])
            row[f"vs {_NAMES[rival]}"], row[f"on vs {_NAMES[rival]}"] = outcome, on
            acc["outcomes"].append(outcome)
            if outcome == "tie":
                acc["tied"].append(task)
                continue
            loser, winner = ("flc", rival) if outcome == "worse" else (rival, "flc")
            why = _mechanisms(loser, winner, cells[loser], modes, on)
            text = "; ".join(t for _, t in why) or "no mechanism the table identifies"
            details.append(
                f"in {task} {_NAMES[loser]} loses to {_NAMES[winner]} on {on} "
                f"({_cell_text(cells[loser])} vs {_cell_text(cells[winner])}): {text}"
            )
            bucket = acc["lost" if loser == "flc" else "won"]
            for _, t in why or [("", "a mechanism the table does not identify")]:
                bucket.setdefault(t, []).append(task)
            if loser == "flc":
                acc["lost_at"].append((task, [tag for tag, _ in why]))
            else:
                for tag, _ in why:
                    acc["won_tags"].setdefault(tag, None)
        per_task[task] = row
        if row["vs k"] == "better" and row["vs 2k"] == "better":
            wins.append(task)
    better_somewhere = any("better" in acc["outcomes"] for acc in by_rival.values())
    holds = "yes" if len(wins) == len(tasks) else "partly" if better_somewhere else "no"
    verdict = {
        "yes": "the claim holds",
        "partly": "the claim holds only in part",
        "no": "the claim does not hold",
    }[holds]
    clauses = []
    for rival, acc in by_rival.items():
        name = _NAMES[rival]
        bits = [f"against {name} the FLC {_outcomes(acc['outcomes'])}"]
        if acc["won"]:
            bits.append(f"{name} losing through {_join(acc['won'])}")
        if acc["lost"]:
            bits.append(f"the FLC losing through {_join(acc['lost'])}")
        if acc["tied"] and _same_linearization(modes.get("flc"), modes.get(rival)):
            bits.append(
                f"where they tie the FLC is the {name} loop near the origin (its gain at e = 0 "
                "is 2k: the same slow mode)"
            )
        clauses.append(", ".join(bits))
    return {
        "holds": holds,
        "wins": wins,
        "per_task": per_task,
        "details": details,
        "sentence": _short_sentence(profile, verdict, by_rival, len(tasks)),
        "because": f"{profile}: " + "; ".join(clauses) + ".",
    }


def _short_sentence(profile: str, verdict: str, by_rival: dict, n: int) -> str:
    """One plain sentence: the verdict, the FLC's wins per rival, the mechanisms of its wins
    (the rivals' losses) and of its losses."""
    counts = " and ".join(
        f"than {_NAMES[r]} in {acc['outcomes'].count('better')} of {n}"
        for r, acc in by_rival.items()
    )
    text = f"{profile}: {verdict}: the FLC does better {counts} tasks"
    won: dict = {}
    for r, acc in by_rival.items():
        for tag in acc["won_tags"]:
            won.setdefault(tag, []).append(_NAMES[r])
    if won:
        text += ", its rivals losing through " + "; ".join(
            f"{_SHORT[tag]} ({', '.join(who)})" for tag, who in won.items()
        )
    lost = [
        f"against {_NAMES[r]} in {task} ("
        + (", ".join(_SHORT[t] for t in tags) or "a mechanism the table does not identify")
        + ")"
        for r, acc in by_rival.items()
        for task, tags in acc["lost_at"]
    ]
    if lost:
        text += "; it does worse " + "; ".join(lost)
    return text + "."
