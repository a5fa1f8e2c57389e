"""Validation, comparison and certificates of a fuzzy controller found by a search (issue 14).

A search (:mod:`twmr_drake.analysis.synthesis`) picks the rule outputs n₁..n₈ and ranges m₁..m₄ of
a T–S fuzzy controller (:class:`twmr_drake.control.configs.Fuzzy`) on the batch evaluator.  This
module judges any such config on what the search did not see, beside the paper's FLC, the linear
k, 2k, the LQR and the FTPC (:data:`BASELINES`, names of :mod:`twmr_drake.control.registry`):

* :func:`validate` re-simulates every controller in the Drake diagram
  (:func:`twmr_drake.sim.runner.simulate`) under each profile — the hardware one over several
  sensor-noise seeds, metrics only — on

  - **held-out initial states**: :func:`held_out_states`, uniform in the box of
    :func:`held_out_box`, from their own random stream (:data:`HELD_OUT_STREAM`), so they are not a
    search's ``default_rng(seed)`` draws; the settled fraction uses the batch evaluator's rule
    (:func:`twmr_drake.analysis.batch.classify_result`);
  - **push tolerance**: the search's push protocol and rule, in the Drake diagram: the largest
    impulse F·Δt of the pulse of :func:`twmr_drake.analysis.synthesis.push_of` (from rest) that
    the loop recovers from in both directions
    (:func:`~twmr_drake.analysis.synthesis.recovered`: settled by the end of the
    ``synthesis.PUSH_RUN`` run, within the drive's limits), by the bisection of
    :func:`~twmr_drake.analysis.synthesis.push_tolerance` over [0, ``synthesis.PUSH_MAX_IMPULSE``]
    (recovery is taken to be monotone in the impulse);
  - **tracking** with the modified reference (15) (the ``setpoint_modified`` task of
    :mod:`twmr_drake.analysis.compare`, x_d = 1.5 m): the search's tracking rule
    (:func:`twmr_drake.analysis.synthesis.tracking_time`: the time from which the wheel stays
    within ``synthesis.TRACKING_BAND`` of x_d to the end of the run) and its backward motion;

  and gathers, per run, the evidence for why a controller loses: the time its command sits at the
  drive's torque limit and its wheel at the speed limit (the headline table's rule,
  ``analysis.headline.SATURATED_AT``) while it still balances.  :func:`validation_sentences` turns
  the table into plain sentences (where the synthesized FLC wins, where it loses, and why).
* :func:`roa_slices` maps each controller's settled region on a slice of the state space (batch
  evaluator; the nominal model, or the search's loop with its drive envelope).
* :func:`certify` asks the SOS machinery (:mod:`twmr_drake.analysis.roa`) for a certified
  region of the continuous loop of a config, with the torque limit where it can, and says why when
  there is none; :func:`certificate_table` puts it beside the paper's FLC and the LQR.

What the defaults cost, in Drake runs: per controller (1 + the config's, 5 baselines) and per
run of a profile (1 nominal, :data:`DEFAULT_SEEDS` hardware seeds) :data:`DEFAULT_STATES` held-out
runs of 10 s, up to 2·:data:`DEFAULT_PUSH_TRIALS` push runs of ``synthesis.PUSH_RUN`` (a bisection
stops a round at its first failure, and a fall ends a run early) and one tracking run of 25 s:
at most about 1300 runs for one synthesized config under both default profiles, a hardware run
costing several nominal ones (its Python sensor, estimator and drive-train model, the finer
integrator accuracy).  ``n_states``, ``seeds``, ``push_trials``, the baselines and the profiles
bound it, ``workers`` spreads it over processes (:mod:`twmr_drake.analysis.pool`); the result
records its wall time and the workers' CPU seconds per profile and kind (``cpu_time_s``); the
tests use a few runs.  A certificate of a general rule base (:func:`certify`, SOS degree 8, eight
orthant programs per level) costs far more than one of a vertex-matched rule base or a linear law
(degree 4–6).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time
from collections.abc import Mapping, Sequence

import numpy as np

from twmr_drake.analysis.batch import (
    FELL,
    OUTCOMES,
    SETTLED,
    classify_result,
    regulation_scenario,
)
from twmr_drake.analysis.compare import task_scenario
from twmr_drake.analysis.headline import BALANCING_TILT, SATURATED_AT
from twmr_drake.analysis.pool import process_map, spawn_pool
from twmr_drake.analysis.roa import certificates
from twmr_drake.analysis.roa.sampled import grid_map, slice_axes
from twmr_drake.analysis.synthesis import (
    PUSH_DURATION,
    PUSH_MAX_IMPULSE,
    PUSH_RUN,
    PUSH_START,
    ROA_BOX_HALF_WIDTHS,
    SEARCH_PROFILES,
    TRACKING_BAND,
    push_of,
    push_tolerance,
    recovered,
    search_hardware,
    search_motor,
    search_scenario,
    tracking_time,
)
from twmr_drake.analysis.verdicts import is_noisy, profile_config
from twmr_drake.control.configs import Fuzzy
from twmr_drake.control.registry import (
    NAMED_CONTROLLER_NAMES,
    SYNTHESIZED_CONTROLLER_NAMES,
    controller_config,
)
from twmr_drake.errors import CertificateError, SweepConfigError, TwmrError
from twmr_drake.scenarios import Push, Scenario, validate_scenario
from twmr_drake.sim.metrics import target_position
from twmr_drake.sim.runner import simulate

__all__ = [
    "BASELINES",
    "DEFAULT_STATES",
    "DEFAULT_SEEDS",
    "DEFAULT_PUSH_TRIALS",
    "DEFAULT_CERTIFICATE_TOL",
    "PROFILES",
    "HELD_OUT_STREAM",
    "REGULATION_DURATION",
    "TRACKING_TASK",
    "held_out_box",
    "held_out_states",
    "controller_set",
    "validate",
    "validation_sentences",
    "validation_markdown",
    "roa_slices",
    "certify",
    "certificate_jobs",
    "submit_certificates",
    "certificate_table",
]

#: The default sizes of :func:`validate` (and of ``twmr-drake synthesize``): held-out states,
#: sensor-noise seeds of a noisy profile, impulses of a push bisection (each in both directions).
DEFAULT_STATES = 16
DEFAULT_SEEDS = 5
DEFAULT_PUSH_TRIALS = 10
#: The relative tolerance of the certificates' level bisection (:func:`certify`): the certified
#: level is within 5 % below the largest the programme would certify; each halving of it costs a
#: full round of a searched rule base's degree-8 programmes (eight pieces).
DEFAULT_CERTIFICATE_TOL = 0.05
#: The compared controllers (control/registry.py names), beside the synthesized ones.
BASELINES = ("flc", "linear_k", "linear_2k", "lqr", "ftpc")
#: The default profiles: the paper's model and the hardware one (hardware/profiles/).
PROFILES = ("nominal", "hardware")
#: Spawn key of the held-out stream: SeedSequence(seed, spawn_key=(14,)) (issue 14) is a stream
#: independent of default_rng(seed), which the searches draw from.
HELD_OUT_STREAM = 14
#: Simulated time of a held-out run [s] (the batch evaluator's ten-second loops; a push run is the
#: search's ``PUSH_RUN``).
REGULATION_DURATION = 10.0
#: The compare task whose reference is (15).
TRACKING_TASK = "setpoint_modified"
#: Samples kept per tracking curve (every n-th controller sample).
_CURVE_STRIDE = 5


# -------------------------------------------------------------------------- states and controllers
def held_out_box() -> tuple[np.ndarray, np.ndarray]:
    """(low, high) [m, m/s, rad, rad/s]: ± the search's box
    (:data:`twmr_drake.analysis.synthesis.ROA_BOX_HALF_WIDTHS`)."""
    hw = np.asarray(ROA_BOX_HALF_WIDTHS, dtype=float).reshape(4)
    return -hw, hw


def held_out_states(n: int, seed: int = 0, box=None) -> np.ndarray:
    """n initial states (n, 4) uniform in ``box`` = (low, high) (default :func:`held_out_box`) from
    the held-out stream SeedSequence(seed, spawn_key=(:data:`HELD_OUT_STREAM`,))."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise SweepConfigError(f"n_states must be a positive integer, got {n!r}")
    lo, hi = held_out_box() if box is None else (np.asarray(b, float).reshape(4) for b in box)
    if np.any(hi < lo):
        raise SweepConfigError(f"box: high {hi.tolist()} must be >= low {lo.tolist()}")
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(HELD_OUT_STREAM,)))
    return lo + (hi - lo) * rng.random((int(n), 4))


def controller_set(configs, baselines: Sequence[str] = BASELINES) -> dict:
    """{name: config}: the given configs first, then the baselines.

    ``configs``: a mapping name → config (a :class:`~twmr_drake.control.configs.Fuzzy` or any
    controller config), one Fuzzy (named ``flc_synth``), a sequence of them (``flc_synth_1``, …)
    or registry names (str).
    """
    if isinstance(configs, Mapping):
        named = dict(configs)
    elif isinstance(configs, (Fuzzy, str)):
        named = {configs if isinstance(configs, str) else "flc_synth": configs}
    else:
        items = list(configs)
        named = {
            (
                c if isinstance(c, str) else f"flc_synth_{i + 1}" if len(items) > 1 else "flc_synth"
            ): c
            for i, c in enumerate(items)
        }
    out = {}
    for name, c in list(named.items()) + [(b, b) for b in baselines if b not in named]:
        if isinstance(c, str):
            if c not in NAMED_CONTROLLER_NAMES:
                raise SweepConfigError(
                    f"controller {c!r}: unknown; known: {', '.join(NAMED_CONTROLLER_NAMES)}"
                )
            c = controller_config(c)
        out[str(name)] = c
    return out


def _regulation(
    name: str, config, *, push: Push | None = None, duration: float | None = None
) -> Scenario:
    duration = REGULATION_DURATION if duration is None else duration  # [s]
    base = regulation_scenario("lqr", duration=duration, push=push)
    return validate_scenario(dataclasses.replace(base, controller=config, name=f"validate_{name}"))


def _tracking(name: str, config) -> Scenario:
    base = task_scenario(TRACKING_TASK, "lqr")
    return validate_scenario(dataclasses.replace(base, controller=config, name=f"track_{name}"))


def _hardware(profile: str):
    """The HardwareConfig of a profile name: a search condition (``synthesis.SEARCH_PROFILES``,
    via ``search_hardware``) or a profile of hardware/profiles."""
    if profile in SEARCH_PROFILES:
        return search_hardware(profile)
    return profile_config(profile)


def _noise_seeds(profile: str, seeds: int) -> list[int]:
    """Noise seeds 0..seeds−1 (Scenario.seed is 0) under a noisy profile, [0] under any other (the
    nominal model, a search condition: no sensor noise, one run is all runs)."""
    noiseless = profile == "nominal" or profile in SEARCH_PROFILES
    return [0] if noiseless or not is_noisy(profile) else list(range(int(seeds)))


# ---------------------------------------------------------------------------------------- the runs
def _limit_times(result, hw) -> tuple[float | None, float | None]:
    """Seconds with the command at ≥ SATURATED_AT of the torque limit and the relative wheel speed
    r(ẋ/r − θ̇) at ≥ SATURATED_AT of the no-load speed, while |θ| < BALANCING_TILT (before the
    tilt first passes it); None where the profile has no such limit."""
    T = result.scenario.controller_period
    over = np.flatnonzero(np.abs(result.state[:, 2]) > BALANCING_TILT)
    n = int(over[0]) if len(over) else len(result.t)
    sat = speed = None
    if hw.actuation:
        limit = hw.motor.torque_limit
        if limit is not None:
            sat = float(np.sum(np.abs(result.torque[:n]) >= SATURATED_AT * limit) * T)
        if hw.motor.limit_voltage:
            r = result.scenario.plant.params.wheel_radius
            relative = result.state[:n, 1] - r * result.state[:n, 3]
            v0 = hw.motor.no_load_wheel_speed(r)
            speed = float(np.sum(np.abs(relative) >= SATURATED_AT * v0) * T)
    return sat, speed


def _range_exceeded(result) -> list[float] | None:
    """For a fuzzy controller: per input j, the share of the samples (while |θ| < BALANCING_TILT)
    at which the error it read was beyond its membership range, |e_j| > m_j (the rule base's
    output no longer grows there); None for another controller."""
    config = result.scenario.controller
    if not isinstance(config, Fuzzy):
        return None
    over = np.flatnonzero(np.abs(result.state[:, 2]) > BALANCING_TILT)
    n = int(over[0]) if len(over) else len(result.t)
    if n == 0:
        return [0.0] * 4
    e = result.measured[:n] - result.reference[:n]
    return [float(v) for v in np.mean(np.abs(e) > np.asarray(config.ranges, float), axis=0)]


def _recovered(result, hw) -> bool:
    """The search's rule (:func:`twmr_drake.analysis.synthesis.recovered`) for one Drake run:
    settled (``classify_result``), and within the drive's torque and, without a voltage envelope,
    speed limits while upright."""
    code = OUTCOMES.index(classify_result(result)[0])
    motor = hw.motor if hw is not None and hw.actuation else None
    over = np.flatnonzero(np.abs(result.state[:, 2]) > BALANCING_TILT)
    n = int(over[0]) if len(over) else len(result.t)
    r = result.scenario.plant.params.wheel_radius
    rate = result.state[:n, 1] / r - result.state[:n, 3]
    umax = float(np.max(np.abs(result.torque[:n]))) if n else 0.0
    rmax = float(np.max(np.abs(rate))) if n else 0.0
    return bool(recovered(code, umax, rmax, motor))


def _run_states(task: dict) -> dict:
    """Worker: the held-out states of one controller, profile and noise seed (metrics only)."""
    hw = _hardware(task["profile"])
    s = _regulation(task["name"], task["config"])
    codes, sat, speed, ranges = [], [], [], []
    for x0 in task["states"]:
        sk = dataclasses.replace(s, initial_state=[float(v) for v in x0])
        r = simulate(sk, hardware=hw, seed=task["seed"], compute_metrics=False)
        codes.append(OUTCOMES.index(classify_result(r)[0]))
        a, b = _limit_times(r, hw)
        sat.append(a)
        speed.append(b)
        ranges.append(_range_exceeded(r))
    return {"codes": codes, "saturation_time": sat, "speed_limit_time": speed, "ranges": ranges}


def _run_push(task: dict) -> dict:
    """Worker: the push tolerance [N·s] of one controller, profile and seed: the search's push
    protocol (:func:`~twmr_drake.analysis.synthesis.push_tolerance`, bisection, at most
    ``task["trials"]`` impulses, both directions each) in the Drake diagram."""
    hw = _hardware(task["profile"])

    def ok(impulse: float) -> bool:
        s = _regulation(task["name"], task["config"], push=push_of(impulse), duration=task["run"])
        r = simulate(s, hardware=hw, seed=task["seed"], compute_metrics=False)
        return _recovered(r, hw)

    def recovered_of(impulses):
        out = np.zeros(len(impulses), dtype=bool)
        for i, impulse in enumerate(impulses):  # ascending: the first failure ends the round
            if not (ok(impulse) and ok(-impulse)):
                break
            out[i] = True
        return out

    # bisection: 2 impulses in the first round, one in each further round
    res = push_tolerance(recovered_of, points=2, rounds=int(task["trials"]) - 1)
    return res


def _run_tracking(task: dict) -> dict:
    """Worker: reference (15) with one controller, profile and seed: reach time, backward motion."""
    hw = _hardware(task["profile"])
    r = simulate(_tracking(task["name"], task["config"]), hardware=hw, seed=task["seed"])
    sat, speed = _limit_times(r, hw)
    fell = r.status == "fell"
    k = r.metrics
    target = target_position(r.scenario)  # x_d [m]
    return {
        "fell": fell,
        "reach_time": None if fell else tracking_time(r.t, r.state[:, 0], target),
        "backward_motion": k.get("backward_motion"),
        "settled": classify_result(r)[0] == OUTCOMES[SETTLED],
        "target": target,
        "saturation_time": sat,
        "speed_limit_time": speed,
        "t": r.t[::_CURVE_STRIDE].tolist(),
        "x": r.state[::_CURVE_STRIDE, 0].tolist(),
    }


def _run(task: dict) -> dict:
    cpu = time.process_time()
    res = {"states": _run_states, "push": _run_push, "tracking": _run_tracking}[task["kind"]](task)
    return {**res, "cpu_time_s": time.process_time() - cpu}


# ---------------------------------------------------------------------------------------- validate
def _mean(values) -> float | None:
    v = [float(x) for x in values if x is not None]
    return statistics.fmean(v) if v else None


def _mean_lists(values) -> list[float] | None:
    v = [x for x in values if x is not None]
    return [float(a) for a in np.mean(np.array(v, dtype=float), axis=0)] if v else None


def _median(values) -> float | None:
    v = [float(x) for x in values if x is not None]
    return float(statistics.median(v)) if v else None


def validate(
    configs,
    *,
    profiles: Sequence[str] = PROFILES,
    seeds: int = DEFAULT_SEEDS,
    n_states: int = DEFAULT_STATES,
    seed: int = 0,
    baselines: Sequence[str] = BASELINES,
    box=None,
    push: bool = True,
    push_trials: int = DEFAULT_PUSH_TRIALS,
    tracking: bool = True,
    workers: int = 2,
) -> dict:
    """Re-simulate the controllers in the Drake diagram on held-out states, pushes and reference
    (15).

    Parameters
    ----------
    configs
        The controllers to judge (:func:`controller_set`: a mapping name → config, one Fuzzy, a
        list, or registry names); the ``baselines`` run beside them on the same states.
    profiles : sequence of str
        Model profiles (``nominal``, ``hardware`` or a profile file).
    seeds : int
        Sensor-noise seeds per noisy profile (≥ 1; the nominal profile runs once).
    n_states : int
        Held-out initial states (:func:`held_out_states` with ``seed`` and ``box``).
    push, tracking : bool
        Also measure the push tolerance (at most ``push_trials`` impulses, each in both
        directions: 2·``push_trials`` runs of ``synthesis.PUSH_RUN`` at most) and the tracking.
    workers : int
        Processes (:func:`twmr_drake.analysis.pool.process_map`; 1: this process, same results).

    Returns
    -------
    dict
        JSON-ready: ``controllers``, ``synthesized`` (the configs' names), ``configs``,
        ``profiles``, ``seeds`` (per profile), ``box``, ``states``, ``push``, ``rows`` (one per
        controller and profile: ``settled_fraction``, ``seed_fractions``, ``fell_fraction``,
        ``push_tolerance`` [N·s, median over seeds], ``push_tolerance_seeds``,
        ``push_bracket_closed`` (False: some tolerance is only a lower bound), ``tracking_time``
        [s, median; None if some seed ends outside the band], ``tracking_times``,
        ``tracking_reached``, ``backward_motion`` [m, max], ``saturation_time`` and
        ``speed_limit_time`` [s, mean per held-out run; None without that limit],
        ``range_exceeded`` (a fuzzy controller's share of samples with |e_j| > m_j per input, mean
        over the held-out runs; None otherwise)), ``outcomes`` ({controller: {profile: [[code per
        state] per seed]}}, codes index ``analysis.batch.OUTCOMES``), ``push_trials`` and
        ``tracking_curves`` ({controller: {profile: {t, x, target}}} of the first seed),
        ``sentences``.
    """
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise SweepConfigError(f"seeds must be a positive integer, got {seeds!r}")
    if isinstance(push_trials, bool) or not isinstance(push_trials, int) or push_trials < 2:
        raise SweepConfigError(f"push_trials must be an integer >= 2, got {push_trials!r}")
    controllers = controller_set(configs, baselines)
    states = held_out_states(n_states, seed, box)
    lo, hi = held_out_box() if box is None else box
    tasks = []
    for name, config in controllers.items():
        for profile in profiles:
            for s in _noise_seeds(profile, seeds):
                common = dict(name=name, config=config, profile=profile, seed=s)
                tasks.append(dict(common, kind="states", states=states))
                if push:
                    tasks.append(dict(common, kind="push", trials=push_trials, run=PUSH_RUN))
                if tracking:
                    tasks.append(dict(common, kind="tracking"))
    wall = time.perf_counter()
    results = list(process_map(_run, tasks, workers))
    wall = time.perf_counter() - wall
    by, cpu = {}, {}
    for task, res in zip(tasks, results, strict=True):
        by.setdefault((task["name"], task["profile"], task["kind"]), []).append(res)
        key = f"{task['profile']}/{task['kind']}"
        cpu[key] = cpu.get(key, 0.0) + res["cpu_time_s"]

    rows, outcomes, pushes, curves = [], {}, {}, {}
    for name in controllers:
        for profile in profiles:
            st = by[(name, profile, "states")]
            codes = np.array([r["codes"] for r in st], dtype=int)  # (seeds, states)
            outcomes.setdefault(name, {})[profile] = codes.tolist()
            row = {
                "controller": name,
                "profile": profile,
                "n_states": int(codes.shape[1]),
                "n_seeds": int(codes.shape[0]),
                "settled_fraction": float(np.mean(codes == SETTLED)),
                "seed_fractions": [float(f) for f in np.mean(codes == SETTLED, axis=1)],
                "fell_fraction": float(np.mean(codes == FELL)),
                "saturation_time": _mean(v for r in st for v in r["saturation_time"]),
                "speed_limit_time": _mean(v for r in st for v in r["speed_limit_time"]),
                "range_exceeded": _mean_lists(v for r in st for v in r["ranges"]),
            }
            if push:
                pr = by[(name, profile, "push")]
                row["push_tolerance_seeds"] = [p["impulse"] for p in pr]
                row["push_tolerance"] = _median(row["push_tolerance_seeds"])
                row["push_bracket_closed"] = all(p["closed"] for p in pr)
                pushes.setdefault(name, {})[profile] = [p["trials"] for p in pr]
            if tracking:
                tr = by[(name, profile, "tracking")]
                row["tracking_times"] = [t["reach_time"] for t in tr]
                reached = [t for t in row["tracking_times"] if t is not None]
                row["tracking_time"] = _median(reached) if len(reached) == len(tr) else None
                row["tracking_reached"] = len(reached) / len(tr)
                row["backward_motion"] = max(float(t["backward_motion"] or 0.0) for t in tr)
                row["tracking_saturation_time"] = _mean(t["saturation_time"] for t in tr)
                row["tracking_speed_limit_time"] = _mean(t["speed_limit_time"] for t in tr)
                curves.setdefault(name, {})[profile] = {
                    "t": tr[0]["t"],
                    "x": tr[0]["x"],
                    "target": tr[0]["target"],
                }
            rows.append(row)
    synthesized = [n for n in controllers if n not in baselines]
    out = {
        "controllers": list(controllers),
        "synthesized": synthesized,
        "configs": {n: dataclasses.asdict(c) for n, c in controllers.items()},
        "profiles": list(profiles),
        "seeds": {p: _noise_seeds(p, seeds) for p in profiles},
        "seed": int(seed),
        "box": {"low": np.asarray(lo, float).tolist(), "high": np.asarray(hi, float).tolist()},
        "states": states.tolist(),
        "push": {
            "start": PUSH_START,
            "duration": PUSH_DURATION,
            "run": PUSH_RUN,
            "max_impulse": PUSH_MAX_IMPULSE,
            "trials": int(push_trials),
        },
        "tracking_task": TRACKING_TASK,
        "rows": rows,
        "outcomes": outcomes,
        "push_trials": pushes,
        "tracking_curves": curves,
        # what the runs cost: wall [s] and CPU seconds of the workers per profile/kind
        "wall_time_s": wall,
        "cpu_time_s": cpu,
    }
    out["sentences"] = validation_sentences(out)
    return out


# ---------------------------------------------------------------------------------------- sentences
_METRICS = (  # key, words, larger is better, format
    ("settled_fraction", "settles from", True, "{:.0%} of the held-out states"),
    ("push_tolerance", "recovers from pushes up to", True, "{:.2f} N*s"),
    ("tracking_time", "stays near x_d along reference (15) from", False, "{:.2f} s"),
)


def _fmt(fmt: str, v) -> str:
    return "never" if v is None else fmt.format(v)


def _better(a, b, larger: bool) -> int:
    """+1 if a beats b, −1 if b beats a, 0 for a tie (within 5 % or both None)."""
    if a is None and b is None:
        return 0
    if b is None:
        return 1 if not larger or a > 0 else 0
    if a is None:
        return -1 if not larger or b > 0 else 0
    if math.isclose(a, b, rel_tol=0.05, abs_tol=1e-9):
        return 0
    return 1 if (a > b) == larger else -1


def validation_sentences(result: dict) -> list[str]:
    """Plain sentences from a :func:`validate` table: per synthesized controller and profile, where
    it wins, where it loses, and the evidence for why (falls against slow convergence, time at the
    torque and speed limits)."""
    rows = {(r["controller"], r["profile"]): r for r in result["rows"]}
    base = [c for c in result["controllers"] if c not in result["synthesized"]]
    out = []
    for name in result["synthesized"]:
        for profile in result["profiles"]:
            me = rows[(name, profile)]
            for key, words, larger, fmt in _METRICS:
                if key not in me:
                    continue
                wins = [b for b in base if _better(me[key], rows[(b, profile)][key], larger) > 0]
                loses = [b for b in base if _better(me[key], rows[(b, profile)][key], larger) < 0]
                text = f"{profile}: {name} {words} {_fmt(fmt, me[key])}"
                if wins:
                    text += "; it wins against " + ", ".join(
                        f"{b} ({_fmt(fmt, rows[(b, profile)][key])})" for b in wins
                    )
                if loses:
                    text += "; it loses against " + ", ".join(
                        f"{b} ({_fmt(fmt, rows[(b, profile)][key])})" for b in loses
                    )
                ties = [b for b in base if b not in wins and b not in loses]
                if ties:
                    text += "; a tie (within 5 %) with " + ", ".join(ties)
                out.append(text + ".")
            out.append(_why(name, profile, me, [rows[(b, profile)] for b in base]))
    return out


def _why(name: str, profile: str, me: dict, others: list[dict]) -> str:
    unsettled = max(0.0, 1.0 - me["settled_fraction"] - me["fell_fraction"])
    text = f"{profile}: why — of {name}'s held-out runs {me['fell_fraction']:.0%} fall and "
    text += f"{unsettled:.0%} stay upright but unsettled after {REGULATION_DURATION:g} s"
    ranges = me.get("range_exceeded")
    if ranges is not None and max(ranges) > 0:
        j = int(np.argmax(ranges))
        text += (
            f"; its error e{j + 1} leaves the membership range m{j + 1} (beyond which the rule "
            f"base's output stops growing) in {ranges[j]:.0%} of the samples while it balances"
        )
    if me["saturation_time"] is None and me["speed_limit_time"] is None:
        return text + " (this profile has no torque or speed limit)."
    best = max(others, key=lambda o: o["settled_fraction"]) if others else None
    parts = []
    for key, what in (("saturation_time", "torque"), ("speed_limit_time", "speed")):
        if me[key] is None:
            continue
        p = f"{me[key]:.2f} s per run at the {what} limit"
        if best is not None and best[key] is not None:
            p += f" ({best['controller']}, the baseline that settles most: {best[key]:.2f} s)"
        parts.append(p)
    return text + "; while balancing it spends " + " and ".join(parts) + "."


def validation_markdown(result: dict) -> str:
    """The :func:`validate` table as markdown, then its sentences."""
    has_push = any("push_tolerance" in r for r in result["rows"])
    has_track = any("tracking_time" in r for r in result["rows"])
    head = ["controller", "profile", "settled (seeds)", "fell"]
    head += ["push tolerance [N*s]"] if has_push else []
    band = f"within {TRACKING_BAND * 100:g} cm of x_d from, ref. (15) [s]"
    head += [band, "backward [m]"] if has_track else []
    head += ["at torque limit [s]", "at speed limit [s]", "beyond m_j (most)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def f(v, fmt="{:.2f}"):
        return "—" if v is None else fmt.format(v)

    for r in result["rows"]:
        seedf = "/".join(f"{v:.2f}" for v in r["seed_fractions"])
        cells = [r["controller"], r["profile"], f"{r['settled_fraction']:.2f} ({seedf})"]
        cells.append(f"{r['fell_fraction']:.2f}")
        if has_push:
            cells.append(f(r.get("push_tolerance")))
        if has_track:
            cells += [f(r.get("tracking_time")), f(r.get("backward_motion"), "{:.3f}")]
        cells += [f(r["saturation_time"]), f(r["speed_limit_time"])]
        ex = r.get("range_exceeded")
        j = int(np.argmax(ex)) if ex else 0
        cells.append("—" if not ex else f"e{j + 1}: {ex[j]:.0%}")
        lines.append("| " + " | ".join(cells) + " |")
    n = len(result["states"])
    lo, hi = result["box"]["low"], result["box"]["high"]
    lines += [
        "",
        f"{n} held-out initial states uniform in [{', '.join(f'{a:g}' for a in lo)}] x "
        f"[{', '.join(f'{b:g}' for b in hi)}] (x m, xdot m/s, theta rad, thetadot rad/s), "
        f"held-out stream {HELD_OUT_STREAM}, seed {result['seed']}; Drake diagram runs of "
        f"{REGULATION_DURATION:g} s.",
        "",
    ]
    lines += [f"- {s}" for s in result["sentences"]]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------- ROA slices
def roa_slices(
    configs,
    *,
    profile: str = "nominal",
    slice_name: str = "theta_thetadot",
    n: int = 31,
    extent: float = 3.0,
    baselines: Sequence[str] = BASELINES,
    box=None,
    pool=None,
) -> dict:
    """{controller: RoaMap} of each controller's settled region on one slice (batch evaluator,
    :func:`twmr_drake.analysis.roa.sampled.grid_map`), on a common n × n grid of ± ``extent`` ×
    the held-out box's half-widths: under ``profile`` "nominal" the paper's model with no limit,
    under a search profile (``synthesis.SEARCH_PROFILES``) the search's loop (its torque limit and
    drive envelope, :func:`~twmr_drake.analysis.synthesis.search_motor`)."""
    if profile != "nominal":
        _check_search_profile(profile)
    controllers = controller_set(configs, baselines)
    lo, hi = held_out_box() if box is None else (np.asarray(b, float) for b in box)
    i, j = slice_axes(slice_name)
    half = extent * 0.5 * (np.asarray(hi) - np.asarray(lo))
    ranges = [(-half[i], half[i]), (-half[j], half[j])]
    maps = {}
    for name, config in controllers.items():
        if profile == "nominal":
            scenario, motor = _regulation(name, config), None
        else:
            scenario = search_scenario(config, profile=profile, duration=REGULATION_DURATION)
            motor = search_motor(profile)
        m = grid_map(
            name,
            slice_name,
            n=n,
            ranges=ranges,
            scenario=scenario,
            pool=pool,
            motor=motor,
            duration=scenario.duration,
            torque_limit=scenario.torque_limit,
        )
        maps[name] = dataclasses.replace(m, profile=profile)
    return maps


def _check_search_profile(profile: str) -> None:
    if profile not in SEARCH_PROFILES:
        raise SweepConfigError(
            f"profile must be nominal or one of {', '.join(SEARCH_PROFILES)}, got {profile!r}"
        )


# ----------------------------------------------------------------------------------- certificates
def certify(
    config,
    *,
    name: str = "flc_synth",
    torque_limit: float | None = None,
    degree: int | None = None,
    solver: str = "csdp",
    rel_tol: float = DEFAULT_CERTIFICATE_TOL,
) -> dict:
    """The SOS certificate of a controller config's continuous loop, or why there is none.

    A :class:`~twmr_drake.control.configs.Fuzzy` config goes to
    :func:`twmr_drake.analysis.roa.certificates.certify_fuzzy_config` (any n₁..n₈ and m), a linear
    one to the linear certificates; a registry name (str) to
    :func:`~twmr_drake.analysis.roa.certificates.certify`, except a synthesized controller's
    (``registry.SYNTHESIZED_CONTROLLER_NAMES``), whose config (its explicit outputs, not its
    default gains) goes the config's way.

    Returns
    -------
    dict
        ``controller``, ``torque_limit``, ``rho`` (None without a certificate), ``theta_range``
        [rad] (the largest |θ| in the certified set), ``theta0_pure_tilt`` [rad] (the largest
        initial tilt from rest it contains), ``limited_by``, ``status``, ``reason`` (None, or one
        line: the solver status, or the box the polynomial form of the law holds in),
        ``certificate`` (:meth:`Certificate.to_dict` or None).
    """
    out = {"controller": name, "torque_limit": torque_limit, "rho": None, "theta_range": None}
    out.update(theta0_pure_tilt=None, limited_by=None, status=None, reason=None, certificate=None)
    try:
        if isinstance(config, str) and config in SYNTHESIZED_CONTROLLER_NAMES:
            # its explicit outputs, not the config's default gains (certificates.certify)
            config = controller_config(config)
        if isinstance(config, str):
            if config in certificates.UNAVAILABLE:
                out.update(status="unavailable", reason=certificates.UNAVAILABLE[config])
                return out
            cert = certificates.certify(
                config, torque_limit=torque_limit, degree=degree, solver=solver, rel_tol=rel_tol
            )
        else:
            config = _skew_outputs(config)
            kw = dict(torque_limit=torque_limit, solver=solver, rel_tol=rel_tol)
            if degree is not None:
                kw["degree"] = int(degree)
            cert = certificates.certify_config(config, name=name, **kw)
    except (CertificateError, KeyError) as err:
        out.update(status="refused", reason=str(err).strip("'\""))
        return out
    except TwmrError as err:  # pragma: no cover - any other typed error of the SOS layer
        out.update(status="error", reason=str(err))
        return out
    d = cert.details
    out.update(
        status=cert.status,
        limited_by=d.get("limited_by"),
        certificate=cert.to_dict(),
    )
    if cert.rho > 0:
        out.update(
            rho=cert.rho, theta_range=d.get("theta_max"), theta0_pure_tilt=d.get("theta0_pure_tilt")
        )
    else:
        out["reason"] = _no_certificate_reason(cert)
    return out


def _skew_outputs(config):
    """A Fuzzy config given by 16 independent rule outputs (a ``rule_outputs`` field, where the
    config has one) as n₁..n₈ when they keep the skew symmetry τ₁₇₋ᵢ = −τᵢ of Table I; else
    CertificateError: such a law is not odd and u(0) = mean τ may be non-zero (the origin is then
    not an equilibrium), outside the certificates' orthant-symmetric search."""
    taus = getattr(config, "rule_outputs", None)
    if not isinstance(config, Fuzzy) or taus is None:
        return config
    t = np.asarray(taus, dtype=float).reshape(-1)
    if t.shape != (16,):
        raise CertificateError(f"rule_outputs must be 16 numbers [N*m], got {len(t)}")
    if not np.allclose(t[8:], -t[7::-1], rtol=1e-12, atol=1e-12):
        raise CertificateError(
            "rule_outputs: the 16 outputs break the skew symmetry tau_{17-i} = -tau_i (u(0) = "
            f"{float(np.mean(t)):.4g} N*m); certificates cover skew-symmetric rule bases only"
        )
    return dataclasses.replace(config, rule_outputs=None, output_parameters=t[:8].tolist())


def _no_certificate_reason(cert) -> str:
    d = cert.details
    caps = {k: d.get(f"rho_{k}") for k in ("box", "torque", "theta_cap", "ray")}
    text = f"no certificate: solver status '{cert.status}' at every level tried"
    if caps["ray"] is not None and caps["ray"] <= 0:
        text += "; V-dot is not negative on sampled rays arbitrarily close to the origin (the "
        text += "linearization with this V does not decrease)"
    if d.get("box_half_widths") is not None:
        text += "; the law is polynomial only in the box |e_j| <= m_j = "
        text += ", ".join(f"{v:.3g}" for v in d["box_half_widths"])
    return text


def certificate_jobs(
    configs, *, torque_limit: float | None = None, include: Sequence[str] = ("flc", "lqr")
) -> list[tuple]:
    """The (config, name, torque limit) of each certificate of :func:`certificate_table`, in the
    table's order: each config, then the registry controllers ``include``, each without and (if
    ``torque_limit``) with the torque limit [N·m]."""
    controllers = controller_set(configs, ())
    limits = [None] + ([torque_limit] if torque_limit is not None else [])
    pairs = list(controllers.items()) + [(c, c) for c in include]
    return [(config, name, lim) for name, config in pairs for lim in limits]


def submit_certificates(executor, jobs, **options) -> list:
    """Futures of :func:`certify` of each job of :func:`certificate_jobs` on ``executor`` (a process
    pool), in the jobs' order.  Submitted in that order too: the searched rule bases come first and
    their loop without a limit is the costliest (its degree-8 programme on the widest box), so the
    other certificates run beside it on the other workers."""
    return [
        executor.submit(certify, config, name=name, torque_limit=lim, **options)
        for config, name, lim in jobs
    ]


def certificate_table(
    configs,
    *,
    torque_limit: float | None = None,
    include: Sequence[str] = ("flc", "lqr"),
    workers: int = 1,
    **options,
) -> list[dict]:
    """:func:`certify` of each job of :func:`certificate_jobs` (the same rows with any
    ``workers``: each certificate is one process's deterministic solve)."""
    jobs = certificate_jobs(configs, torque_limit=torque_limit, include=include)
    if workers == 1 or len(jobs) < 2:
        return [certify(c, name=n, torque_limit=lim, **options) for c, n, lim in jobs]
    with spawn_pool(min(int(workers), len(jobs))) as pool:
        return [f.result() for f in submit_certificates(pool, jobs, **options)]
