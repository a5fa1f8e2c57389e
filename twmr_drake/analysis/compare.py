"""``twmr-drake compare``: every controller in every task, on the same plant, sensors and metrics.

Controllers: :data:`twmr_drake.control.registry.CONTROLLER_NAMES` (named and described there, the
same everywhere: CLI, JSON, ``twmr-drake roa``).  Tasks: :data:`TASKS` (regulation from a tilt,
after a push and on the slope of Fig. 13; the setpoint with reference (3)–(4) and (15)).  "Settled"
means the wheel and the tilt inside the bands of :mod:`twmr_drake.sim.metrics` (``SETTLE_BAND_X``,
``SETTLE_BAND_THETA``) around their targets, for the rest of the run.  :func:`explain_outcome`
says in one sentence why a run ended as it did, from its logged arrays (the drive's limits, the
FLC's membership ranges, the bands).  The runs, table and figures:
:func:`twmr_drake.io.comparison.compare`.
"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from twmr_drake.control.registry import controller_config
from twmr_drake.errors import ScenarioError
from twmr_drake.hardware.system import HardwareConfig, load_profile
from twmr_drake.model.dynamics import equilibrium
from twmr_drake.model.paper import FIG13_SLOPE_DEG
from twmr_drake.model.plant import STATE_NAMES, STATE_UNITS
from twmr_drake.scenarios import (
    Fuzzy,
    ModifiedTrajectory,
    Push,
    Regulation,
    Scenario,
    Trajectory,
    validate_scenario,
)
from twmr_drake.sim import metrics as m
from twmr_drake.sim.metrics import target_position

__all__ = [
    "TASKS",
    "task_scenario",
    "comparison_metrics",
    "SATURATED_AT",
    "BALANCING_TILT",
    "EVIDENCE_WINDOW",
    "outcome_evidence",
    "explain_outcome",
]


class _Task(NamedTuple):
    """A task; it starts at x = 0 at rest but for the tilt θ₀ − θ_e from the slope's equilibrium
    lean θ_e of (11) (θ_e = 0 on flat ground)."""

    description: str
    duration: float  # [s]
    theta0: float = 0.0  # initial tilt from the equilibrium, θ₀ − θ_e [rad]
    slope_deg: float = 0.0
    reference: type = Regulation
    push: dict | None = None  # Push keywords


_TASKS = {
    "tilt": _Task("regulation from a 0.1 rad tilt", 15.0, theta0=0.1),
    "push": _Task(
        "push recovery: 10 N for 0.1 s at 5 s",
        25.0,
        0.01,
        push=dict(start=5.0, force=10.0, duration=0.1),
    ),
    # The tilt task's 0.1 rad, from the slope's equilibrium lean θ_e = 0.091 rad: started at θ_e
    # every controller holds the equilibrium from t = 0 and all rows are the same; 0.1 rad off
    # it, the rows differ as in the tilt task, and the two tasks' rows side by side show what the
    # slope (θ_r = θ_e, the feed-forward τ_s of (12)) changes.
    "slope": _Task(
        f"regulation on the {FIG13_SLOPE_DEG} deg slope from 0.1 rad beyond its equilibrium lean",
        20.0,
        0.1,
        FIG13_SLOPE_DEG,
    ),
    "setpoint": _Task("setpoint 1.5 m with reference (3)-(4)", 25.0, reference=Trajectory),
    "setpoint_modified": _Task(
        "setpoint 1.5 m with reference (15)", 25.0, reference=ModifiedTrajectory
    ),
}
TASKS = tuple(_TASKS)


def task_scenario(task: str, controller: str) -> Scenario:
    """The scenario of one task with one controller."""
    if task not in _TASKS:
        raise ScenarioError(f"unknown task {task!r}; known: {', '.join(TASKS)}")
    t = _TASKS[task]
    scenario = Scenario(
        name=f"{task}_{controller}",
        description=t.description,
        duration=t.duration,
        slope_deg=t.slope_deg,
        initial_state=[0.0, 0.0, t.theta0, 0.0],
        controller=controller_config(controller),
        reference=t.reference(),
        push=None if t.push is None else Push(**t.push),
    )
    if t.slope_deg:  # the tilt is counted from θ_e of (11), for the scenario's own plant
        theta_e, _ = equilibrium(scenario.plant.params, math.radians(t.slope_deg))
        scenario = dataclasses.replace(scenario, initial_state=[0.0, 0.0, t.theta0 + theta_e, 0.0])
    return validate_scenario(scenario)


def comparison_metrics(result) -> dict:
    """The comparison table's metrics for one run (JSON-ready)."""
    k = result.metrics
    t = result.t
    e1 = result.state[:, 0] - result.reference[:, 0]
    e3 = result.state[:, 2] - result.reference[:, 2]

    # Settled: the wheel and the tilt inside their bands (sim.metrics) for the rest of the run.
    settling = None
    if result.status == "completed" and len(t) > 1:
        tx = m.settling_time(
            t, result.state[:, 0], target_position(result.scenario), m.SETTLE_BAND_X
        )
        tt = m.settling_time(t, e3, 0.0, m.SETTLE_BAND_THETA)
        settling = None if tx is None or tt is None else max(tx, tt)
    return {
        "status": result.status,
        "fell_at": result.fell_at,
        "settled": settling is not None,
        "settling_time": settling,
        "max_abs_x": k.get("max_abs_x"),
        "max_abs_u": k.get("max_abs_u"),
        "steady_state_error": k.get("steady_state_error") if result.status == "completed" else None,
        "iae_e1": m.iae(t, e1) if len(t) > 1 else None,
        "iae_e3": m.iae(t, e3) if len(t) > 1 else None,
        "control_effort": m.control_effort(t, result.torque) if len(t) > 1 else None,
    }


# ------------------------------------------------------------------------ why a run ended as it did
#: A sample at this share of a drive limit (torque, or wheel speed relative to the body) counts as
#: saturated.
SATURATED_AT = 0.98
#: The evidence of a fall is taken while |θ − θ_r| stays below this [rad]: on the way down every
#: limit saturates, whatever made the loop fall ...
BALANCING_TILT = 0.2
#: ... and over at most this last stretch before that [s], so that a quiet start (a push task's
#: first 5 s) does not dilute what happened just before the loss of balance.
EVIDENCE_WINDOW = 1.0
#: An evidence share (of the window's samples) at or above this names a cause of a fall.
CAUSE_SHARE = 0.1


def _profile_config(hardware) -> HardwareConfig:
    return hardware if isinstance(hardware, HardwareConfig) else load_profile(hardware or "nominal")


def _first_time(t, mask) -> float | None:
    k = np.flatnonzero(mask)
    return float(t[k[0]]) if k.size else None


def outcome_evidence(result, hardware="nominal") -> dict:
    """What the logged arrays of a run say about its limits (JSON-ready).

    ``hardware``: the profile of the run (a name, a YAML path or a HardwareConfig; the result does
    not carry it).  The evidence is taken over a *window* of the samples: while the robot still
    balanced, before |θ − θ_r| first passed :data:`BALANCING_TILT` (``balancing_until``, the first
    sample past it; None if it never did: the whole run), and at most the last
    :data:`EVIDENCE_WINDOW` of that, from the push on when the push came before (``window_start``):

    * ``torque``: the limit [N·m] (the scenario's saturation, else the drive's current limit), the
      share and the seconds of samples with |u| ≥ :data:`SATURATED_AT` × limit, the first such time;
    * ``speed``: the no-load wheel speed [m/s] (a drive with its voltage limit), the share and the
      seconds of samples whose wheel speed relative to the body, ẋ − rθ̇, reached
      :data:`SATURATED_AT` of it;
    * ``ranges`` (an FLC): per error e_j (the measured state the controller read minus the
      reference) the range m_j, the share of samples with |e_j| > m_j, the first such time and the
      largest |e_j|.
    """
    hw = _profile_config(hardware)
    s = result.scenario
    t = np.asarray(result.t, float)
    state = np.asarray(result.state, float)
    e = np.asarray(result.measured, float) - np.asarray(result.reference, float)
    over = np.flatnonzero(np.abs(state[:, 2] - np.asarray(result.reference)[:, 2]) > BALANCING_TILT)
    n = int(over[0]) if over.size and over[0] > 0 else len(t)
    until = float(t[n]) if n < len(t) else None
    k0 = 0 if until is None else int(np.searchsorted(t, until - EVIDENCE_WINDOW - 1e-9))
    if until is not None and s.push is not None and s.push.start < until:
        k0 = max(k0, int(np.searchsorted(t, s.push.start - 1e-9)))  # the disturbance on
    w = slice(k0, n)
    tw = t[w]
    period = float(s.controller_period)
    out = {
        "balancing_until": until,
        "window_start": float(t[k0]),
        "window_samples": n - k0,
        "torque": None,
        "speed": None,
        "ranges": None,
    }

    def saturated(at, limit) -> dict:
        return {
            "limit": float(limit),
            "share": float(np.mean(at)),
            "seconds": float(np.sum(at)) * period,
            "first": _first_time(tw, at),
        }

    limits = [v for v in (s.torque_limit, hw.motor.torque_limit if hw.actuation else None) if v]
    if limits:
        limit = min(limits)
        out["torque"] = saturated(np.abs(result.torque[w]) >= SATURATED_AT * limit, limit)
    if hw.actuation and hw.motor.limit_voltage:
        r = s.plant.params.wheel_radius
        top = hw.motor.no_load_wheel_speed(r)
        relative = state[w, 1] - r * state[w, 3]  # r(ẋ/r − θ̇)
        out["speed"] = saturated(np.abs(relative) >= SATURATED_AT * top, top)
    if isinstance(s.controller, Fuzzy):
        ranges = np.asarray(s.controller.ranges, float)
        outside = np.abs(e[w]) > ranges
        out["ranges"] = [
            {
                "error": f"e{j + 1}",
                "state": STATE_NAMES[j],
                "unit": STATE_UNITS[j],
                "range": float(ranges[j]),
                "share": float(np.mean(outside[:, j])),
                "first": _first_time(tw, outside[:, j]),
                "max_abs": float(np.max(np.abs(e[w, j]))),
            }
            for j in range(4)
        ]
    return out


def _fall_causes(ev: dict, result) -> list[str]:
    """The causes of a fall that the evidence names, strongest first."""
    causes = []
    until = ev["balancing_until"]
    span = until - ev["window_start"] if until is not None else None
    window = (
        f"in the {span:.2f} s before the tilt error passed {BALANCING_TILT:g} rad at {until:.2f} s"
        if until is not None
        else "while balancing"
    )
    tq = ev["torque"]
    if tq is not None and tq["share"] >= CAUSE_SHARE:
        causes.append(
            f"the torque was at its ±{tq['limit']:.3g} N·m limit for {tq['seconds']:.2f} s "
            f"({100 * tq['share']:.0f} % of the samples {window})"
        )
    sp = ev["speed"]
    if sp is not None and sp["share"] >= CAUSE_SHARE:
        causes.append(
            f"the wheel speed relative to the body was at the drive's {sp['limit']:.3g} m/s limit "
            f"for {sp['seconds']:.2f} s from {sp['first']:.2f} s ({100 * sp['share']:.0f} % of "
            f"the samples {window})"
        )
    ranges = [g for g in sorted(ev["ranges"] or [], key=lambda g: -g["share"])]
    ranges = [g for g in ranges if g["share"] >= CAUSE_SHARE]
    if ranges:
        rg, j = ranges[0], ranges[0]["error"][1:]
        also = "".join(
            f", {g['state']} (e{g['error'][1:]}) beyond m{g['error'][1:]} = {g['range']:.3g} "
            f"{g['unit']} in {100 * g['share']:.0f} %"
            for g in ranges[1:]
        )
        causes.append(
            f"{rg['state']} (e{j}) left the FLC's range m{j} = {rg['range']:.3g} {rg['unit']} at "
            f"{rg['first']:.2f} s and stayed beyond it in {100 * rg['share']:.0f} % of the "
            f"samples {window} (up to {rg['max_abs']:.3g} {rg['unit']}{also}), where the rule "
            "base's output is flat and its gain on that error falls off"
        )
    if causes:
        return causes
    e3 = np.asarray(result.state, float)[:, 2] - np.asarray(result.reference, float)[:, 2]
    crossings = int(np.sum(np.diff(np.sign(e3[np.abs(e3) > 1e-9])) != 0))
    limits = (
        "the profile has no drive limit"
        if tq is None and sp is None
        else f"no drive limit was reached in {CAUSE_SHARE:.0%} of the samples {window}"
    )
    if ev["ranges"] is not None:
        limits += " and no FLC range was exceeded in as many"
    return [
        f"{limits}: the loop diverged by itself (the tilt error changed sign {crossings} times on "
        "the way)"
    ]


def _band_sentence(t, y, target, band, name, unit) -> str | None:
    """How a signal missed its band at the end of the run (None if it ended inside)."""
    err = np.asarray(y, float) - target
    outside = np.abs(err) > band
    if not outside[-1]:
        return None
    inside = np.flatnonzero(~outside)
    since = float(t[inside[-1] + 1]) if inside.size else float(t[0])
    crossings = m.zero_crossings(t, err, hysteresis=band)
    how = f", crossing its target {crossings} times" if crossings else ""
    return (
        f"{name} was outside its ±{band:g} {unit} band around {target:g} {unit} from {since:.2f} s "
        f"to the end{how} (error {err[-1]:+.3g} {unit} at {float(t[-1]):.2f} s)"
    )


def explain_outcome(result, hardware="nominal") -> dict:
    """One sentence on why a run ended as it did, computed from its logged arrays.

    Returns ``{"outcome", "sentence", "causes", "evidence"}``: the outcome ("settled", "not
    settled" or "fell"), the sentence, the causes of a fall (from :func:`outcome_evidence`:
    saturated torque or wheel speed, the FLC's membership ranges exceeded, else the loop's own
    divergence; empty otherwise) and the evidence.  ``hardware``: the run's profile.
    """
    ev = outcome_evidence(result, hardware)
    k = comparison_metrics(result)
    s = result.scenario
    t = np.asarray(result.t, float)
    max_u = np.max(np.abs(result.torque)) if len(t) else 0.0
    (x, x_unit), (th, th_unit) = (STATE_NAMES[0], STATE_UNITS[0]), (STATE_NAMES[2], STATE_UNITS[2])
    causes: list[str] = []
    if result.status == "fell":
        outcome = "fell"
        causes = _fall_causes(ev, result)
        push = ""
        if s.push is not None and result.fell_at >= s.push.start:
            push = f", {result.fell_at - s.push.start:.2f} s after the push at {s.push.start:g} s,"
        sentence = f"fell at {result.fell_at:.2f} s{push} because " + "; and ".join(causes) + "."
    elif k["settled"]:
        outcome = "settled"
        sentence = (
            f"settled at {k['settling_time']:.2f} s ({x} within ±{m.SETTLE_BAND_X:g} {x_unit} of "
            f"{target_position(s):g} {x_unit}, {th} within ±{m.SETTLE_BAND_THETA:g} {th_unit} of "
            f"{th}_r), "
            f"with |u| up to {max_u:.3g} N·m"
        )
        tq = ev["torque"]
        if tq is not None and tq["seconds"] > 0:
            sentence += (
                f" and the torque at its ±{tq['limit']:.3g} N·m limit for {tq['seconds']:.2f} s"
            )
        sentence += "."
    else:
        outcome = "not settled"
        misses = [
            _band_sentence(t, result.state[:, 0], target_position(s), m.SETTLE_BAND_X, x, x_unit),
            _band_sentence(
                t,
                result.state[:, 2] - result.reference[:, 2],
                0.0,
                m.SETTLE_BAND_THETA,
                f"the tilt error {th} - {th}_r",
                th_unit,
            ),
        ]
        sentence = (
            f"did not settle within {s.duration:g} s: "
            + " and ".join(x for x in misses if x is not None)
            + "."
        )
    return {"outcome": outcome, "sentence": sentence, "causes": causes, "evidence": ev}
