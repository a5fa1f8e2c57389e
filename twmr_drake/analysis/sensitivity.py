"""What decides each hardware verdict: the sensitivity of the paper's experiments to the hardware
profile's free parameters.

The hardware profile's free figures (drive friction and stiction, rolling resistance, backlash, the
estimator's crossover, the sensor biases and noise) are the calibration's continuous parameters
(:data:`twmr_drake.analysis.calibration.DEFAULT_BOX`, without the categorical estimator variant)
and the sensor figures it holds fixed (:data:`~twmr_drake.analysis.calibration.SENSOR_RANGES`),
each with its physically plausible range (:data:`DEFAULT_BOX` here).
For each of them, this module asks which of the experiments' verdicts
(:func:`twmr_drake.analysis.experiments.judge`) change across its range, and where, in two studies:

One at a time (OAT)
    Each parameter alone at ``points`` values evenly spaced over its range (log-spaced where the
    box says ``log``), plus the profile's own value when it lies inside; the others stay at the
    profile's values.  Per (parameter, experiment): the verdicts and margins
    (:func:`twmr_drake.analysis.experiments.margin`, signed and in [-1, 1], > 0 agrees) along the
    grid and the *flip points*: between two neighbouring points whose verdicts differ, the value
    where the margin's straight line between them crosses zero (:func:`flip_points`; in log
    coordinates for a log parameter).  The margins are clipped to [-1, 1], so a flip point is an
    interpolation between the two points that bracket it, not a measurement: the grid spacing is its
    resolution.

Morris screening
    Elementary effects of every parameter on every experiment's margin, from ``trajectories``
    random one-at-a-time paths through the box (SALib's ``morris`` sampler and analyser, 4 levels,
    seeded), in the unit cube of the box (log where logarithmic): an effect is the change of the
    margin per whole range of the parameter.  Per (parameter, experiment): μ* (the mean absolute
    effect: how much the parameter matters), σ (their spread: interactions or non-linearity), μ and
    the bootstrap confidence of μ*, and how many of the steps along the parameter changed the
    verdict.  Unlike the OAT sweep it moves every parameter, so it also sees parameters that matter
    only away from the profile's values.

Every run uses the same sensor-noise seed (``noise_seed``, reported); the experiments respond to
the noise realization (the hardware profile's header), so a flip point close to a grid point may
move with another seed.  The simulations are deterministic and the results are consumed in task
order (:func:`twmr_drake.analysis.pool.process_map`), so the same arguments give the same study
whatever the number of workers.  Identical parameter vectors are simulated once.

A candidate is simulated by :func:`twmr_drake.analysis.calibration.evaluate_candidate` (the profile
as YAML text, the values as a dict: plain data to the worker processes); :func:`study` accepts any
other module-level evaluator of the same signature (the tests use analytic ones).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from tqdm.auto import tqdm

from twmr_drake.analysis.calibration import DEFAULT_BOX as CALIBRATION_BOX
from twmr_drake.analysis.calibration import (
    SENSOR_RANGES,
    Parameter,
    _experiment_spec,
    _from_unit,
    evaluate_candidate,
    validate_box,
    values_of,
)
from twmr_drake.analysis.pool import MAX_WORKERS, process_map
from twmr_drake.errors import CalibrationError
from twmr_drake.hardware.system import HardwareConfig, dump_profile, load_profile
from twmr_drake.scenarios import MAX_SEED

__all__ = [
    "DEFAULT_BOX",
    "DEFAULT_EXPERIMENTS",
    "DEFAULT_POINTS",
    "DEFAULT_TRAJECTORIES",
    "MORRIS_LEVELS",
    "MAX_POINTS",
    "MAX_TRAJECTORIES",
    "MAX_WORKERS",
    "parameter_names",
    "select_parameters",
    "oat_values",
    "flip_points",
    "morris_design",
    "morris_indices",
    "study",
    "command_line",
    "summary",
    "markdown",
]

#: The parameters studied by default: the calibration's continuous ones (not the estimator
#: variant, a choice without a range) and the sensor figures it holds fixed.
DEFAULT_BOX = tuple(p for p in CALIBRATION_BOX if not p.is_categorical) + SENSOR_RANGES

#: The experiments studied by default: the paper's observations of the calibration's fit and
#: validation sets (Figs. 8-10, 12, 13, 15-17) and fig11 (the FTPC).  Not fig7 (the paper's nominal
#: simulation) nor the variants that are not in the paper.
DEFAULT_EXPERIMENTS = (
    "fig8",
    "fig9",
    "fig10",
    "fig11",
    "fig12",
    "fig13",
    "fig15",
    "fig16",
    "fig17",
)

#: Grid points per parameter of the one-at-a-time sweep (0, ¼, ½, ¾, 1 of its range).
DEFAULT_POINTS = 5

#: Morris trajectories (each: one run per parameter + 1).
DEFAULT_TRAJECTORIES = 6

#: Levels of the Morris grid (SALib's default; the step is 2/3 of the range).
MORRIS_LEVELS = 4

#: Upper limits of the arguments (the study's cost grows linearly with each).
MAX_POINTS = 21
MAX_TRAJECTORIES = 50


def parameter_names(box: Sequence[Parameter] = DEFAULT_BOX) -> list[str]:
    """The names of a box's parameters, in its order."""
    return [p.name for p in box]


def select_parameters(names: Sequence[str] | None, box: Sequence[Parameter] = DEFAULT_BOX) -> tuple:
    """The parameters of ``box`` called ``names`` (in the box's order; None: all of them).

    CalibrationError naming the unknown names and the known ones."""
    if names is None:
        return tuple(box)
    names = list(dict.fromkeys(names))
    known = parameter_names(box)
    unknown = [n for n in names if n not in known]
    if not names or unknown:
        raise CalibrationError(
            f"params: unknown parameter(s) {', '.join(unknown) or '(none given)'}; "
            f"known: {', '.join(known)}"
        )
    return tuple(p for p in box if p.name in names)


def _check_int(name: str, value, low: int, high: int) -> int:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, np.integer))
        or not (low <= value <= high)
    ):
        raise CalibrationError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return int(value)


# ----------------------------------------------------------------------------- one at a time
def oat_values(p: Parameter, points: int, base: float | None = None) -> tuple[list[float], int]:
    """The sweep of one parameter: ``points`` values evenly spaced over its range (log-spaced when
    ``p.log``), with ``base`` inserted in order when it lies inside the range and is not a grid
    point.  Returns (values ascending, index of the base value or -1)."""
    grid = [_from_unit(p, float(u)) for u in np.linspace(0.0, 1.0, points)]
    index = -1
    if base is not None and p.low <= base <= p.high:
        near = [i for i, v in enumerate(grid) if math.isclose(v, base, rel_tol=1e-12, abs_tol=0)]
        if near:
            index = near[0]
            grid[index] = float(base)
        else:
            grid.append(float(base))
            grid.sort()
            index = grid.index(float(base))
    return grid, index


def flip_points(
    values: Sequence[float],
    verdicts: Sequence[bool],
    margins: Sequence[float],
    *,
    log: bool = False,
) -> list[dict]:
    """Where the verdict changes along an ascending sweep.

    Between neighbours i, i+1 whose verdicts differ, the flip is where the straight line through
    their margins (m_i, m_{i+1}) crosses zero: v_i + m_i/(m_i − m_{i+1}) (v_{i+1} − v_i), in
    log(v) when ``log``.  When the margins do not bracket zero (both 0, or signs that contradict
    the verdicts) the midpoint is taken and ``interpolated`` is False.  Returns, per flip,
    {"value", "from", "to", "between": [v_i, v_{i+1}], "interpolated"}: "from"/"to" the verdicts
    below/above it.
    """
    if not (len(values) == len(verdicts) == len(margins)):
        raise ValueError("values, verdicts and margins must have the same length")
    out = []
    for i in range(len(values) - 1):
        if bool(verdicts[i]) == bool(verdicts[i + 1]):
            continue
        a, b = float(values[i]), float(values[i + 1])
        ma, mb = float(margins[i]), float(margins[i + 1])
        bracket = math.isfinite(ma) and math.isfinite(mb) and ma * mb <= 0 and ma != mb
        t = ma / (ma - mb) if bracket else 0.5
        if log and a > 0 and b > 0:
            v = math.exp(math.log(a) + t * (math.log(b) - math.log(a)))
        else:
            v = a + t * (b - a)
        out.append(
            {
                "value": float(v),
                "from": bool(verdicts[i]),
                "to": bool(verdicts[i + 1]),
                "between": [a, b],
                "interpolated": bool(bracket),
            }
        )
    return out


# ----------------------------------------------------------------------------- Morris
def _problem(box: Sequence[Parameter]) -> dict:
    # the unit cube: the effects are per whole range of each parameter (log where logarithmic)
    return {
        "num_vars": len(box),
        "names": [p.name for p in box],
        "bounds": [[0.0, 1.0]] * len(box),
    }


def morris_design(box: Sequence[Parameter], trajectories: int, seed: int) -> np.ndarray:
    """SALib's Morris sample of the box's unit cube: (trajectories × (len(box) + 1), len(box)),
    consecutive rows of a trajectory differing in one parameter."""
    # lazy: SALib (with pandas and scipy) adds ~2 s to the start of every twmr-drake command
    from SALib.sample import morris as morris_sample  # noqa: PLC0415

    return morris_sample.sample(
        _problem(box), int(trajectories), num_levels=MORRIS_LEVELS, seed=int(seed)
    )


def morris_indices(
    box: Sequence[Parameter],
    unit: np.ndarray,
    margins: np.ndarray,
    verdicts: np.ndarray | None = None,
    seed: int = 0,
) -> dict:
    """Morris indices of one output (``margins``, one per row of ``unit``) per parameter.

    Returns {name: {"mu_star", "mu", "sigma", "mu_star_conf", "verdict_changes", "steps"}}:
    ``verdict_changes`` counts the trajectory steps along the parameter across which ``verdicts``
    (booleans per row; optional) differ, out of ``steps`` (one per trajectory).  σ is None with one
    trajectory.
    """
    # lazy: SALib (with pandas and scipy) adds ~2 s to the start of every twmr-drake command
    from SALib.analyze import morris as morris_analyze  # noqa: PLC0415

    unit = np.asarray(unit, dtype=float)
    y = np.asarray(margins, dtype=float)
    d = len(box)
    r = unit.shape[0] // (d + 1)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # σ of one trajectory: NaN (→ None)
        res = morris_analyze.analyze(
            _problem(box),
            unit,
            y,
            num_levels=MORRIS_LEVELS,
            num_resamples=1000,
            seed=int(seed),
            print_to_console=False,
        )
    changes = [0] * d
    if verdicts is not None:
        v = np.asarray(verdicts, dtype=bool)
        for t in range(r):
            rows = slice(t * (d + 1), (t + 1) * (d + 1))
            x, vv = unit[rows], v[rows]
            for k in range(d):
                moved = np.flatnonzero(np.abs(x[k + 1] - x[k]) > 1e-12)
                if len(moved) == 1 and vv[k + 1] != vv[k]:
                    changes[int(moved[0])] += 1

    def num(a, j):
        x = float(np.ma.filled(np.ma.asarray(a, dtype=float), np.nan)[j])
        return x if math.isfinite(x) else None

    return {
        p.name: {
            "mu_star": num(res["mu_star"], j),
            "mu": num(res["mu"], j),
            "sigma": num(res["sigma"], j),
            "mu_star_conf": num(res["mu_star_conf"], j),
            "verdict_changes": int(changes[j]),
            "steps": int(r),
        }
        for j, p in enumerate(box)
    }


# ----------------------------------------------------------------------------- the study
def study(
    box: Sequence[Parameter] = DEFAULT_BOX,
    *,
    profile: str | HardwareConfig = "hardware",
    experiments: Sequence[str] = DEFAULT_EXPERIMENTS,
    durations: Mapping[str, float] | None = None,
    points: int = DEFAULT_POINTS,
    trajectories: int = DEFAULT_TRAJECTORIES,
    seed: int = 0,
    noise_seed: int = 0,
    workers: int = 2,
    evaluator: Callable[[tuple], dict] = evaluate_candidate,
    progress: bool = True,
) -> dict:
    """Run the one-at-a-time sweeps and the Morris screening (module docstring); returns a
    JSON-ready dict.

    Parameters
    ----------
    box : sequence of Parameter
        The parameters and their ranges (default: the calibration box); see
        :func:`select_parameters` for a subset.
    profile : str or HardwareConfig
        The profile perturbed (a built-in name, a YAML path or a config); its values are the OAT
        sweeps' fixed values.
    experiments, durations
        The experiments judged (simulated ones of ``EXPERIMENTS``), and duration overrides
        {name: seconds} (short runs for tests; default none: the scenarios' own durations).
    points : int
        OAT grid points per parameter, in [2, MAX_POINTS].
    trajectories : int
        Morris trajectories, in [0, MAX_TRAJECTORIES] (0: no Morris screening).
    seed : int
        Seed of the Morris sample and of its bootstrap confidence intervals (>= 0).
    noise_seed : int
        Sensor-noise seed of every simulation (>= 0).
    workers : int
        Worker processes, in [1, MAX_WORKERS] (1: this process).
    evaluator : callable
        ``evaluator((index, profile YAML, values, ((name, duration or None), ...), noise_seed))``
        → {"experiments": {name: {"agrees", "margin", "status", "fell_at", ...}}}; module-level
        (it is pickled for the workers).
    progress : bool
        A ``tqdm`` bar over the simulations (shown only on a terminal).
    """
    points = _check_int("points", points, 2, MAX_POINTS)
    trajectories = _check_int("trajectories", trajectories, 0, MAX_TRAJECTORIES)
    workers = _check_int("workers", workers, 1, MAX_WORKERS)
    seed = _check_int("seed", seed, 0, MAX_SEED)
    noise_seed = _check_int("noise_seed", noise_seed, 0, MAX_SEED)
    base_config = profile if isinstance(profile, HardwareConfig) else load_profile(profile)
    box = validate_box(box, base_config)
    spec = _experiment_spec(experiments, durations)
    names = [n for n, _ in spec]
    profile_text = dump_profile(base_config)
    base_values = values_of(base_config, box)
    started = time.perf_counter()

    # every parameter vector of the study, once: base, OAT grid, Morris rows
    vectors: dict[tuple, int] = {}
    plans: list[dict] = []

    def plan(values: dict) -> int:
        key = tuple(float(values[p.name]) for p in box)
        if key not in vectors:
            vectors[key] = len(plans)
            plans.append({p.name: float(values[p.name]) for p in box})
        return vectors[key]

    base_id = plan(base_values)
    sweeps = {}
    for p in box:
        grid, base_index = oat_values(p, points, base_values[p.name])
        ids = [plan({**base_values, p.name: v}) for v in grid]
        sweeps[p.name] = (grid, base_index, ids)
    unit = morris_design(box, trajectories, seed) if trajectories else np.zeros((0, len(box)))
    morris_ids = [
        plan({p.name: _from_unit(p, float(u[j])) for j, p in enumerate(box)}) for u in unit
    ]

    tasks = [(i, profile_text, values, spec, noise_seed) for i, values in enumerate(plans)]
    runs = []
    bar = tqdm(
        total=len(tasks) * len(names),
        unit="sim",
        desc="sensitivity",
        disable=None if progress else True,  # None: off when not a terminal
        dynamic_ncols=True,
    )
    try:
        for r in process_map(evaluator, tasks, workers):
            runs.append(r["experiments"])
            bar.update(len(names))
    finally:
        bar.close()

    def outcome(i: int, name: str) -> dict:
        e = runs[i][name]
        return {
            "agrees": bool(e["agrees"]),
            "margin": float(e["margin"]),
            "status": e.get("status"),
            "fell_at": e.get("fell_at"),
        }

    oat = {}
    for p in box:
        grid, base_index, ids = sweeps[p.name]
        per = {}
        for n in names:
            verdicts = [bool(runs[i][n]["agrees"]) for i in ids]
            margins = [float(runs[i][n]["margin"]) for i in ids]
            per[n] = {
                "verdicts": verdicts,
                "margins": margins,
                "statuses": [runs[i][n].get("status") for i in ids],
                "flips": flip_points(grid, verdicts, margins, log=p.log),
            }
        oat[p.name] = {"values": grid, "base_index": base_index, "experiments": per}

    morris = None
    if trajectories:
        per, along = {}, {}
        for n in names:
            margins = np.array([runs[i][n]["margin"] for i in morris_ids], dtype=float)
            verdicts = np.array([runs[i][n]["agrees"] for i in morris_ids], dtype=bool)
            per[n] = morris_indices(box, unit, margins, verdicts, seed)
            along[n] = {
                "margins": margins.tolist(),
                "verdicts": verdicts.tolist(),
                "agreeing": int(verdicts.sum()),
                # the margin is clipped to [-1, 1]: where it sits at a bound, effects are blind
                "at_floor": int(np.sum(margins <= -1.0)),
                "at_ceiling": int(np.sum(margins >= 1.0)),
            }
        overall = {
            p.name: float(np.mean([per[n][p.name]["mu_star"] or 0.0 for n in names])) for p in box
        }
        morris = {
            "levels": MORRIS_LEVELS,
            "trajectories": trajectories,
            "seed": seed,
            "unit_samples": unit.tolist(),
            "runs": along,
            "experiments": per,
            "ranking": {
                n: sorted(parameter_names(box), key=lambda k, n=n: -(per[n][k]["mu_star"] or 0.0))
                for n in names
            },
            "mean_mu_star": overall,
            "overall_ranking": sorted(overall, key=lambda k: -overall[k]),
        }

    return {
        "profile": profile if isinstance(profile, str) else "(given config)",
        "parameters": [{**p.to_dict(), "profile_value": base_values[p.name]} for p in box],
        "experiments": names,
        "durations": {n: d for n, d in spec if d is not None},
        "points": points,
        "trajectories": trajectories,
        "seed": seed,
        "noise_seed": noise_seed,
        "workers": workers,
        "base": {n: outcome(base_id, n) for n in names},
        "oat": oat,
        "morris": morris,
        "configurations": len(plans),
        "simulations": len(plans) * len(names),
        "wall_time_s": time.perf_counter() - started,
        "base_profile": profile_text,
    }


# ----------------------------------------------------------------------------- reports
def command_line(result: dict) -> str:
    """The ``twmr-drake sensitivity`` command that reproduces a study."""
    cmd = "twmr-drake sensitivity"
    if result["profile"] != "hardware":
        cmd += f" --profile {result['profile']}"
    params = [p["name"] for p in result["parameters"]]
    if params != parameter_names(DEFAULT_BOX):
        cmd += f" --params {','.join(params)}"
    if tuple(result["experiments"]) != DEFAULT_EXPERIMENTS:
        cmd += f" --experiments {','.join(result['experiments'])}"
    if result["points"] != DEFAULT_POINTS:
        cmd += f" --points {result['points']}"
    if result["trajectories"] != DEFAULT_TRAJECTORIES:
        cmd += f" --trajectories {result['trajectories']}"
    if result["seed"] != 0:
        cmd += f" --seed {result['seed']}"
    if result["noise_seed"] != 0:
        cmd += f" --noise-seed {result['noise_seed']}"
    if result["durations"]:
        cmd += (
            " (with duration overrides "
            + ", ".join(f"{n} {d:g} s" for n, d in result["durations"].items())
            + ")"
        )
    return cmd


def summary(result: dict) -> dict:
    """The study without its bulky parts (the profile's YAML, the Morris sample): base verdicts,
    flip points per (parameter, experiment), Morris indices and rankings."""
    out = {k: v for k, v in result.items() if k not in ("base_profile", "oat", "morris")}
    out["flips"] = {
        name: {n: s["experiments"][n]["flips"] for n in result["experiments"]}
        for name, s in result["oat"].items()
    }
    if result["morris"] is not None:
        out["morris"] = {
            k: v for k, v in result["morris"].items() if k not in ("unit_samples", "runs")
        }
        out["morris"]["runs"] = {
            n: {k: v for k, v in r.items() if k not in ("margins", "verdicts")}
            for n, r in result["morris"]["runs"].items()
        }
    else:
        out["morris"] = None
    return out


def _yn(v: bool) -> str:
    return "Y" if v else "N"


def _flip_cell(sweep: dict) -> str:
    if not sweep["flips"]:
        return f"no flip in range ({_yn(sweep['verdicts'][0])})"
    return "; ".join(
        f"{_yn(f['from'])}→{_yn(f['to'])} at {f['value']:.3g}{'' if f['interpolated'] else '*'}"
        for f in sweep["flips"]
    )


def _num(v, fmt=".2f") -> str:
    return "—" if v is None else format(v, fmt)


def _section(title: str, text: str | None, columns: list) -> list[str]:
    """The lines of a markdown section: its title, a paragraph (if any) and a table's head."""
    head = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    return ["", f"## {title}", "", *([text, ""] if text else []), *head]


def markdown(result: dict) -> str:
    """sensitivity.md: the verdicts under the profile, the OAT flip points per (parameter,
    experiment), the Morris μ*/σ table and ranking, and per experiment what decides it."""
    names = result["experiments"]
    params = result["parameters"]
    morris = result["morris"]
    lines = [
        "# What decides each hardware verdict",
        "",
        f"Generated by `{command_line(result)}` on the `{result['profile']}` profile: "
        f"{len(params)} parameters × {len(names)} experiments, {result['configurations']} "
        f"parameter vectors = {result['simulations']} simulations in "
        f"{result['wall_time_s']:.0f} s with {result['workers']} worker(s). "
        f"Sensor-noise seed {result['noise_seed']} in every run"
        + (f"; Morris sample seed {result['seed']}" if morris else "")
        + ". Verdict: Y agrees with the paper's outcome, N does not "
        "(`twmr_drake/analysis/experiments.py`, the checks of `twmr-drake reproduce`); margin: "
        "the smallest signed, normalized slack of the checks, in [−1, 1] (> 0 agrees).",
        *_section("Under the profile", None, ["experiment", *names]),
        "| verdict | " + " | ".join(_yn(result["base"][n]["agrees"]) for n in names) + " |",
        "| margin | " + " | ".join(f"{result['base'][n]['margin']:+.2f}" for n in names) + " |",
        *_section(
            "Where each verdict flips (one parameter at a time)",
            f"Each parameter alone at {result['points']} points evenly spaced over its range "
            "(log where marked) and at the profile's value, the others at the profile's values. "
            "“Y→N at v”: the verdict is Y below v and N above it, v interpolated on the margin's "
            "zero crossing between the two grid points that bracket it (* midpoint: the margins "
            "do not bracket zero); the grid spacing is its resolution. “no flip in range (Y)”: Y "
            "all over the range.",
            ["parameter", "range", "profile", *names],
        ),
    ]
    for p in params:
        s = result["oat"][p["name"]]["experiments"]
        rng = f"[{p['low']:.3g}, {p['high']:.3g}]{' log' if p['log'] else ''} {p['unit']}".strip()
        lines.append(
            f"| `{p['name']}` | {rng} | {p['profile_value']:.3g} | "
            + " | ".join(_flip_cell(s[n]) for n in names)
            + " |"
        )
    if morris:
        order = morris["overall_ranking"]
        per = morris["experiments"]
        lines += _section(
            "Morris screening: μ* (σ) of the margin",
            f"{morris['trajectories']} trajectories of {len(params) + 1} runs, "
            f"{morris['levels']} levels, in the unit cube of the ranges (log where marked): an "
            "elementary effect is the change of the margin per whole range of the parameter; μ* "
            "(mean |effect|) = how much it matters, σ = how much its effect depends on the others "
            "(interaction, non-linearity). “k/r”: steps along the parameter that changed the "
            "verdict. Rows ranked by the mean μ* over the experiments.",
            ["rank", "parameter", "mean μ*", *names],
        )
        for rank, k in enumerate(order, 1):
            cells = []
            for n in names:
                e = per[n][k]
                cells.append(
                    f"{_num(e['mu_star'])} ({_num(e['sigma'])}) {e['verdict_changes']}/{e['steps']}"
                )
            lines.append(
                f"| {rank} | `{k}` | {morris['mean_mu_star'][k]:.2f} | " + " | ".join(cells) + " |"
            )
        runs = morris["runs"]
        total = len(morris["unit_samples"])
        lines += [
            f"| | Morris runs agreeing (of {total}) | | "
            + " | ".join(str(runs[n]["agreeing"]) for n in names)
            + " |",
            "| | margin at its floor −1 | | "
            + " | ".join(str(runs[n]["at_floor"]) for n in names)
            + " |",
            "",
            "The margin is clipped to [−1, 1]: between two runs that both sit at −1 (e.g. both "
            "fall where the paper's robot does not) the effect is 0 however different the runs "
            "are, so a small μ* of an experiment that fails in most Morris runs says that the "
            "verdict stays lost across the box, not that the parameter does not act on the robot.",
        ]
    lines += ["", "## What decides each verdict", ""]
    for n in names:
        b = result["base"][n]
        flips = [
            f"`{p['name']}` {_flip_cell(result['oat'][p['name']]['experiments'][n])}"
            for p in params
            if result["oat"][p["name"]]["experiments"][n]["flips"]
        ]
        text = f"- **{n}** ({_yn(b['agrees'])}, margin {b['margin']:+.2f}): "
        text += (
            "flips with " + ", ".join(flips) if flips else "no single parameter flips it in range"
        )
        if morris:
            top = [
                k
                for k in morris["ranking"][n][:3]
                if (morris["experiments"][n][k]["mu_star"] or 0.0) >= 0.005
            ]
            if top:
                text += "; largest Morris μ*: " + ", ".join(
                    f"`{k}` {morris['experiments'][n][k]['mu_star']:.2f}" for k in top
                )
            changed = [
                f"`{k}` {morris['experiments'][n][k]['verdict_changes']}/{morris['trajectories']}"
                for k in morris["ranking"][n]
                if morris["experiments"][n][k]["verdict_changes"]
            ]
            if changed:
                text += "; Morris steps that changed the verdict: " + ", ".join(changed)
        lines.append(text + ".")
    return "\n".join(lines) + "\n"
