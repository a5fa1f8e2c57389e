"""Calibration of the hardware profile's free parameters, with held-out validation.

The hardware profile (``twmr_drake/hardware/profiles/hardware.yaml``) has figures the paper does not
give: drive and rolling resistance, the gearbox backlash, the estimator.  This module searches a few
of them **inside a documented box of physically plausible values** (:data:`DEFAULT_BOX`, each range
with its reason) for the values under which the simulation reproduces the paper's observations
(Section V), and judges the result on observations the search never sees.

The split is fixed here, before any search (:data:`FIT_SET`, :data:`VALIDATION_SET`):

==========  =====================================================================================
fit         fig8 (FLC, push), fig10 (linear 2k, push), fig13 (FLC, 4.3 deg slope), fig15 (FLC,
            reference (3)-(4)) -- the score of every candidate, and nothing else
validation  fig9 (linear k falls), fig12 (coupled SMC), fig16 (reference (15)), fig17 ((15) on the
            2.45 deg slope) -- simulated only for the chosen profile, after the selection
not fitted  fig11, fig11_delta0, fig12_lqr_surface, eq13, remark1 (:data:`NOT_FITTED`): reported
            beside the validation, neither fitted nor counted as the paper's observations
==========  =====================================================================================

fig7 is a simulation in the paper and fig18 a property of the rule base (:data:`NOT_OBSERVATIONS`).
A fitted observation is never reported as independent evidence: with ``--only`` the fit set can be
changed, and every experiment it contains is then reported as fitted, not validated.

Agreement is :func:`twmr_drake.analysis.experiments.judge` and the margin
:func:`twmr_drake.analysis.experiments.margin` (the checks ``twmr-drake reproduce`` applies); the
calibration does not change or copy them.  :func:`fit_score` = number of agreeing fit experiments +
:data:`MARGIN_WEIGHT` × their mean margin (each margin in [-1, 1], so the count dominates and ties
break toward values that pass with room / miss by little); any other experiment in a candidate's
results is ignored.

Search
------
1. The base profile's own values (candidate #1, when they lie in the box; ``--skip-base`` leaves it
   out, and then the result depends on the base only through the figures not searched, so that a
   profile with the chosen values installed reproduces the same search).
2. A Latin-hypercube sample of the box (seeded: ``numpy.random.default_rng(seed)``), linear or
   logarithmic per parameter; a categorical parameter (:meth:`Parameter.categorical`, the estimator
   variant) takes its choices in equal strata.
3. A local refinement: rounds of REFINE_BATCH = 2 Gaussian perturbations of the best candidate so
   far (σ = 15 % of each range in the unit cube, × 0.7 after a round without improvement, clipped to
   the box) — ``refine_fraction`` (0.3) of the budget left after the scan and the polish.
4. A line scan (when the budget is at least 2 × 4 × parameters, unless ``--no-scan``): one parameter
   at a time around the best so far, the grid points 0, ¼, ½, ¾, 1 of its range (log scale where
   logarithmic) except the one nearest its value (a categorical parameter: its other choices).
5. A polish: a coordinate pattern search around the best — each round tries best ± step along one
   parameter (step 15 % of the range, log scale where the parameter is logarithmic; a categorical
   parameter: its other choices), cycling through the parameters, the step halving after a full
   cycle without improvement — ``polish_fraction`` (0.2) of the budget.

Selection and verdicts
----------------------
Every candidate is scored on the scenarios' sensor-noise seed (0).  :func:`select_robust` re-runs
the ``top`` (4) best-scoring distinct candidates with seeds 1 and 2 and chooses the best mean fit
score over seeds 0, 1, 2.  :func:`evaluate_chosen` then runs the chosen profile over
:data:`VERDICT_SEEDS` (0-4) for the fit set, the validation set and the not-fitted extras, and the
default seed again at the profile's integrator accuracy / 10.  A verdict is the fraction of seeds
that agree, by the rule of :mod:`twmr_drake.analysis.verdicts` (the one home of it, shared with
``reproduce``): "yes (5/5)", "marginal (2/5)", "no (0/5)"; it agrees only at >= 4/5.

Every run is simulated by a worker process (:mod:`twmr_drake.analysis.pool`, "spawn"): what
crosses the process boundary is YAML text (the profile, via
:func:`twmr_drake.hardware.system.dump_profile`), plain dicts and tuples — never a Drake object.
The simulations are deterministic (noise is seeded), results are consumed in task order and the
refinement's rounds have a fixed size, so the same seed gives the same candidates, scores and
verdicts whatever the number of workers.

``twmr-drake calibrate`` runs search, selection and verdicts and writes DIR/calibration.json (the
box, every candidate's values, verdicts, margins and metrics, the selection, the chosen profile's
verdicts) and DIR/calibration.md (:func:`write_outputs`), optionally the chosen profile as YAML.

What is *not* searched: the sensor noise densities and residual biases (:data:`FIXED_FIGURES`:
datasheet-typical values and stated assumptions), the computation delay (a one-sample delay
destabilizes 2k at once, against Fig. 10; the scenarios keep ``computation_delay: false``), the
rotor inertia, the current and voltage limits and the sensor/ADC figures given by the paper or the
datasheets.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from twmr_drake import files
from twmr_drake.analysis.experiments import (
    EXPERIMENTS,
    REMARK1_HORIZON,
    experiment_metrics,
    judge,
    margin,
)
from twmr_drake.analysis.pool import process_map, process_pool
from twmr_drake.analysis.verdicts import (
    AGREE_AT,
    DEFAULT_SEEDS,
    DISAGREE_AT,
    TIGHTER,
    seeds_for,
    verdict_class,
    verdict_label,
)
from twmr_drake.analysis.verdicts import agrees as verdict_agrees
from twmr_drake.errors import CalibrationError
from twmr_drake.hardware.overlay import apply_overlay, overlay_value, parse_path
from twmr_drake.hardware.system import HardwareConfig, dump_profile, load_profile, load_profile_text
from twmr_drake.model.serialize import json_text, jsonable
from twmr_drake.scenarios import builtin_scenario, builtin_scenario_names
from twmr_drake.sim.integrator import integrator_accuracy
from twmr_drake.sim.runner import simulate

#: The observations the search is fitted to: the only experiments a candidate's score counts.
FIT_SET = ("fig8", "fig10", "fig13", "fig15")

#: The held-out observations: simulated only for the chosen profile, after the selection.
VALIDATION_SET = ("fig9", "fig12", "fig16", "fig17")

#: Reported beside the validation, neither fitted nor counted as observations of the robot: the
#: comparison controllers' variants that are not in the paper (fig11_delta0, fig12_lqr_surface),
#: fig11 (the FTPC of ref. [4], a reconstruction), eq13 (the steady offset of (13)) and remark1
#: (the non-minimum-phase start of Remark 1).
NOT_FITTED = ("fig11", "fig11_delta0", "fig12_lqr_surface", "eq13", "remark1")

#: Experiments that are not observations of the robot, and why (neither fitted nor validated).
NOT_OBSERVATIONS = {
    "fig7": "a simulation in the paper (LQR from 0.3 rad, nominal model), not a measurement",
    "fig18": "the rule base's equivalent gains, computed from (5)-(6), not simulated",
}

#: Why each observation is where it is (the issue's split; each held-out one tests the fitted model
#: along another axis: another gain, another controller, another reference, a slope with it).
SPLIT_REASONS = {
    "fig8": "FLC balance and recovery after the 0.15 m push",
    "fig10": "linear 2k: stable until the 0.15 m push, then unstable",
    "fig13": "FLC on the 4.3 deg slope (theta ~ 0.1 rad, mean u > 0)",
    "fig15": "FLC tracking reference (3)-(4): reach time, settling, backward motion",
    "fig9": "another gain: linear k (half of fig10's) must fall within 10 s",
    "fig12": "another controller: the coupled SMC recovers from a push and settles at ~30 s",
    "fig16": "another reference: (15) on the flat, reach at 13 s, no backward motion",
    "fig17": "(15) on the 2.45 deg slope: reach at 10 s, no steady-state error, theta ~ 0.05 rad",
}

#: The experiments the search scores by default.
DEFAULT_EXPERIMENTS = FIT_SET

#: Duration caps that cannot change a verdict, applied to fitted experiments when
#: ``search(durations=None)``: Fig. 9's only check is "falls by t = 12 s" (used only when fig9 is
#: fitted with ``--only``).  The validation runs always take the scenarios' full durations.
DEFAULT_DURATIONS = {"fig9": 12.5}

#: Candidates per round of the Gaussian refinement (fixed, so that results do not depend on the
#: workers).
REFINE_BATCH = 2

#: New points per parameter in the line scan (a grid of SCAN_POINTS + 1 over the range, minus the
#: current).
SCAN_POINTS = 4

#: Weight of the mean margin in the score (< 1, so the number of agreements dominates).
MARGIN_WEIGHT = 0.4

#: Sensor-noise seeds of the chosen profile's verdicts: the scenarios' seed (0) and the next ones,
#: as many as ``reproduce`` takes (:data:`twmr_drake.analysis.verdicts.DEFAULT_SEEDS`).
VERDICT_SEEDS = tuple(seeds_for(0, DEFAULT_SEEDS))

#: The extra seeds the best candidates are re-scored with before the choice (with the search's 0).
ROBUST_SEEDS = (1, 2)


_DEG = math.pi / 180.0

_CHOSEN = ("index", "values", "score", "agreeing")  # what result["chosen"] keeps of a candidate


@dataclass(frozen=True)
class Parameter:
    """One searched figure: a path into :class:`~twmr_drake.hardware.system.HardwareConfig` and its
    range.

    ``name`` is a dotted attribute path, with ``[i]`` for a list element, e.g.
    ``"drive_resistance.viscous"`` or ``"imu.accelerometer.bias[0]"``.  ``log``: sample the range
    logarithmically (needs ``low > 0``).  ``reason``: why the range is physically plausible.
    ``choices``: a categorical parameter (:meth:`categorical`) takes one of these values; ``low``
    and ``high`` are then 0 and the last index.
    """

    name: str
    low: float
    high: float
    unit: str = ""
    reason: str = ""
    log: bool = False
    choices: tuple = ()

    @classmethod
    def categorical(cls, name: str, choices: Sequence[str], reason: str = "") -> Parameter:
        """A parameter that takes one of ``choices`` (strings)."""
        return cls(name, 0.0, float(len(choices) - 1), "", reason, choices=tuple(choices))

    @property
    def is_categorical(self) -> bool:
        return bool(self.choices)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["choices"] = list(self.choices)
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> Parameter:
        return cls(**{**d, "choices": tuple(d.get("choices") or ())})


#: The searched box: 7 continuous figures and the estimator variant.  Figures at the wheel shaft
#: unless stated; g = 9.81 m/s², (m_p+m_w) = 3.151 kg.
DEFAULT_BOX: tuple = (
    Parameter(
        "drive_resistance.viscous",
        0.0,
        0.15,
        "N*m*s/rad",
        "motor + gearhead viscous loss reflected through 132:1: a no-load current of 0.1-0.3 A at "
        "~6000 rpm (the order of EC-i 40 data) is 1.7-5 mN*m at the motor, i.e. 3-8e-6 N*m*s/rad, "
        "x N^2 = 0.05-0.14 at the wheel if it were all viscous; 0 = the ideal lower bound",
    ),
    Parameter(
        "drive_resistance.coulomb",
        0.0,
        0.25,
        "N*m",
        "the same no-load loss taken as dry friction: 1.7-5 mN*m x 132 x 0.8 = 0.18-0.53 N*m; the "
        "box stops at 0.25 so that Coulomb + stiction stays below the explicit-friction stability "
        "bound T(tau_c + tau_s)/(eps J_eff) < 2, i.e. tau_c + tau_s < 0.42 N*m (drivetrain.py)",
    ),
    Parameter(
        "drive_resistance.stiction",
        0.0,
        0.15,
        "N*m",
        "breakaway above the Coulomb level: typically 20-60 % of the dry friction in geared "
        "drives; 0.15 N*m with the 0.25 N*m Coulomb bound keeps the sum under 0.42 N*m (see "
        "coulomb)",
    ),
    Parameter(
        "rolling_resistance.viscous",
        0.0,
        0.02,
        "N*m*s/rad",
        "the part of the rolling loss that grows with speed (tyre hysteresis): at the robot's top "
        "wheel rate, 0.35 m/s / 0.08 m = 4.4 rad/s, 0.02 adds 0.087 N*m, i.e. 0.035 to the rolling "
        "coefficient (the Coulomb range's top is 0.03); 0 = a rate-independent rolling loss",
    ),
    Parameter(
        "rolling_resistance.coulomb",
        0.0,
        0.075,
        "N*m",
        "C_rr (m_p+m_w) g r with C_rr = 0-0.03 (rubber tyres on a lab floor: 0.005-0.03); "
        "(m_p+m_w) g r = 2.47 N*m",
    ),
    Parameter(
        "gearbox.backlash_width",
        0.25 * _DEG,
        1.0 * _DEG,
        "rad",
        "total play 2*beta at the output shaft: planetary gearheads of this size are specified at "
        "about 0.5-1 deg no-load backlash (maxon GP 42 C class: <= 1 deg); 0.25 deg = a tight one",
    ),
    Parameter(
        "estimator.crossover_time_constant",
        0.1,
        2.0,
        "s",
        "complementary-filter weights alpha = tau/(tau+T) = 0.91-0.995 at 100 Hz, the span of "
        "published balancing-robot firmware (0.98 = 0.49 s is the most common); acts only with "
        "estimator.kind complementary",
        log=True,
    ),
    Parameter.categorical(
        "estimator.kind",
        ("complementary", "kalman"),
        "the paper does not say how the firmware fuses the IMU (Section II): the two uncompensated "
        "filters of docs/hardware-model.md (Estimator; the Kalman filter's figures come from the "
        "IMU datasheet noise, none is fitted).  Not searched: the encoder and commanded-torque "
        "compensations (their models break in the gearbox play: 3-4 of 13 hardware agreements, "
        "fig7's LQR falls at 0.5 s) and passthrough (ideal sensing, not a firmware)",
    ),
)

#: Figures deliberately not fitted: (path, value, unit, source).  The shipped profile holds these
#: values (a test checks it); the search leaves them at the base profile's values.
FIXED_FIGURES = (
    (
        "imu.accelerometer.noise_density",
        0.00025,
        "g/sqrt(Hz)",
        "ADXL320 datasheet typical, 250 ug/sqrt(Hz)",
    ),
    ("imu.gyro.noise_density", 0.04, "(deg/s)/sqrt(Hz)", "ADXRS613 datasheet typical"),
    (
        "imu.accelerometer.bias",
        [0.0, 0.0],
        "g",
        "datasheet typical: the ADXL320's zero-g output is nominally V_s/2 (the sensor model's "
        "zero_g_voltage); the part spread is removed by the start-up calibration, and what "
        "remains is not known",
    ),
    (
        "imu.gyro.bias",
        0.0,
        "deg/s",
        "datasheet typical: the ADXRS613's null is nominally 2.5 V (null_voltage); removed by the "
        "start-up calibration",
    ),
)


#: Plausible ranges of the sensor figures the calibration does not fit (:data:`FIXED_FIGURES`),
#: for sensitivity studies (:mod:`twmr_drake.analysis.sensitivity`); never searched here.
SENSOR_RANGES: tuple = (
    Parameter(
        "imu.accelerometer.bias[0]",
        -0.02,
        0.02,
        "g",
        "residual forward-axis zero-g offset after a level calibration: ADXL320 offset drift with "
        "temperature plus a mounting misalignment of up to ~1 deg (17 mg) of the board",
    ),
    Parameter(
        "imu.gyro.bias",
        -0.5,
        0.5,
        "deg/s",
        "residual null after start-up calibration: ADXRS613 null drift over temperature and time "
        "amounts to a few tenths of a deg/s within a run",
    ),
    Parameter(
        "imu.accelerometer.noise_density",
        1.5e-4,
        5e-4,
        "g/sqrt(Hz)",
        "0.6-2x the ADXL320 typical 250 ug/sqrt(Hz) (part spread, board and supply noise)",
    ),
    Parameter(
        "imu.gyro.noise_density",
        0.02,
        0.08,
        "(deg/s)/sqrt(Hz)",
        "0.5-2x the ADXRS613 typical 0.04 (deg/s)/sqrt(Hz)",
    ),
)


def get_value(config, name: str):
    """The value at a parameter's path: a number (a string for a categorical parameter's path,
    e.g. ``estimator.kind``).  CalibrationError naming the path if missing or of another type."""
    value = overlay_value(config, name)
    if isinstance(value, str):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CalibrationError(
            f"parameter {name!r}: the field is not a number ({type(value).__name__})"
        )
    return float(value)


def validate_box(box: Sequence[Parameter], base=None) -> tuple:
    """Check a box; returns it as a tuple.  ValueError naming the offending parameter.

    Each parameter needs a parseable name (unique), finite bounds with low <= high, low > 0 when
    ``log``, distinct string choices when categorical; with ``base`` (a HardwareConfig) the path
    must exist in it and the box's extreme values (every choice) must give a valid profile.
    """
    box = tuple(box)
    if not box:
        raise CalibrationError("calibration box is empty")
    seen = set()
    for p in box:
        if not isinstance(p, Parameter):
            raise CalibrationError(
                f"calibration box entries must be Parameter, got {type(p).__name__}"
            )
        parse_path(p.name)
        if p.name in seen:
            raise CalibrationError(f"parameter {p.name!r} appears twice in the box")
        seen.add(p.name)
        if p.is_categorical:
            if not all(isinstance(c, str) for c in p.choices) or len(set(p.choices)) != len(
                p.choices
            ):
                raise CalibrationError(
                    f"parameter {p.name!r}: choices must be distinct strings, got {p.choices!r}"
                )
            continue
        for which in ("low", "high"):
            v = getattr(p, which)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise CalibrationError(
                    f"parameter {p.name!r}: {which} must be a finite number, got {v!r}"
                )
        if p.low > p.high:
            raise CalibrationError(f"parameter {p.name!r}: low {p.low!r} > high {p.high!r}")
        if p.log and p.low <= 0:
            raise CalibrationError(
                f"parameter {p.name!r}: a logarithmic range needs low > 0, got {p.low!r}"
            )
    if base is not None:
        for p in box:
            get_value(base, p.name)
        corners = [{p.name: _corner(p, i) for p in box} for i in range(_corner_count(box))]
        for corner in corners:
            try:
                apply_values(base, corner)
            except ValueError as err:
                names = [p.name for p in box if p.name.split("[")[0].split(".")[-1] in str(err)]
                who = names[0] if names else "the box"
                raise CalibrationError(
                    f"parameter {who!r}: a corner of the box is not a valid profile: {err}"
                ) from None
    return box


def _corner_count(box) -> int:
    return max([2] + [len(p.choices) for p in box])


def _corner(p: Parameter, i: int):
    """The i-th extreme value of a parameter: low, high (then high again); a categorical one's
    i-th choice (the last one beyond)."""
    if p.is_categorical:
        return p.choices[min(i, len(p.choices) - 1)]
    return p.low if i == 0 else p.high


def apply_values(base, values: Mapping[str, float]):
    """A validated copy of the HardwareConfig ``base`` with ``values`` (path → value) set: the
    parameters' names are the keys of a :func:`~twmr_drake.hardware.overlay.apply_overlay`."""
    return apply_overlay(base, values)


def values_of(config, box: Sequence[Parameter]) -> dict:
    """The box's parameters as they are in ``config``."""
    return {p.name: get_value(config, p.name) for p in box}


def outside_box(values: Mapping[str, float], box: Sequence[Parameter], tol: float = 1e-12) -> list:
    """(name, value, low, high) of every value outside its range (a categorical value: not one
    of its choices, reported with the choices as low and high)."""
    out = []
    for p in box:
        v = values[p.name]
        if p.is_categorical:
            if v not in p.choices:
                out.append((p.name, v, p.choices[0], p.choices[-1]))
        elif isinstance(v, str) or not (p.low - tol <= v <= p.high + tol):
            out.append((p.name, v, p.low, p.high))
    return out


def _from_unit(p: Parameter, u: float):
    if p.is_categorical:
        k = len(p.choices)
        return p.choices[min(k - 1, max(0, int(math.floor(u * k))))]
    if p.low == p.high:
        return float(p.low)
    if p.log:
        return float(math.exp(math.log(p.low) + u * (math.log(p.high) - math.log(p.low))))
    return float(p.low + u * (p.high - p.low))


def _to_unit(p: Parameter, v) -> float:
    if p.is_categorical:
        return (p.choices.index(v) + 0.5) / len(p.choices)
    if p.low == p.high:
        return 0.5
    if p.log:
        return (math.log(v) - math.log(p.low)) / (math.log(p.high) - math.log(p.low))
    return (v - p.low) / (p.high - p.low)


def _unit_point(box, values: Mapping[str, float]) -> np.ndarray:
    """The values' point of the unit cube (log scale where a parameter is logarithmic)."""
    return np.array([_to_unit(p, values[p.name]) for p in box])


def _values_at(box, u) -> dict:
    """The values at the point ``u`` of the unit cube."""
    return {p.name: _from_unit(p, float(u[j])) for j, p in enumerate(box)}


def latin_hypercube(box: Sequence[Parameter], n: int, rng: np.random.Generator) -> list:
    """n points of a Latin hypercube over the box (one sample per stratum and parameter; a
    categorical parameter's choices take equal shares of the strata)."""
    u = np.empty((n, len(box)))
    for j in range(len(box)):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return [_values_at(box, u[i]) for i in range(n)]


def _value(v):
    """A value as stored in the results: a float, or a categorical parameter's string."""
    return v if isinstance(v, str) else float(v)


# ----------------------------------------------------------------------------- one candidate
_KEPT_METRICS = (
    "max_abs_x",
    "max_abs_theta",
    "max_abs_u",
    "settling_time",
    "reach_time",
    "recovery_time",
    "backward_motion",
    "backward_motion_after_2s",
    "steady_state_error",
    "mean_theta_last_10s",
    "mean_u_last_10s",
    "max_abs_theta_before_push",
    "max_abs_x_after_push",
    "zero_crossings_x",
    "push_displacement",
    "eq13_relative_error",
    "eq13_measured_e1",
    "eq13_predicted_e1",
    "fig15_first_extreme",
    "fig15_backward_travel",
    "fig15_tilt_peak",
    "fig16_first_extreme",
    "fig16_backward_travel",
    "fig16_tilt_peak",
)


def simulated_experiments() -> list:
    """Experiments the calibration can run: those of :data:`EXPERIMENTS` with a scenario of their
    own (not fig18) or measured on other scenarios' runs (remark1)."""
    names = set(builtin_scenario_names())
    return [
        n for n, e in EXPERIMENTS.items() if (n in names and n != "fig18") or e.evaluate is not None
    ]


def _experiment_spec(experiments, durations) -> tuple:
    durations = dict(durations or {})
    names = tuple(experiments)
    if not names:
        raise CalibrationError("no experiments to calibrate against")
    known = simulated_experiments()
    for n in names:
        if n not in known:
            raise CalibrationError(
                f"unknown or unsimulated experiment {n!r}; known: {', '.join(known)}"
            )
    if len(set(names)) != len(names):
        raise CalibrationError(f"an experiment appears twice: {', '.join(names)}")
    for n, d in durations.items():
        if n not in names:
            continue  # a cap for an experiment not run here
        if EXPERIMENTS[n].evaluate is not None:
            raise CalibrationError(f"{n!r} is measured on other runs: it takes no duration")
        if not (isinstance(d, (int, float)) and math.isfinite(d) and d > 0):
            raise CalibrationError(f"duration of {n!r} must be positive, got {d!r}")
    return tuple((n, None if n not in durations else float(durations[n])) for n in names)


def _run_one(name: str, duration, config, seed, accuracy) -> dict:
    """One experiment under ``config``: verdict, failed checks, margin, status, main metrics."""
    exp = EXPERIMENTS[name]
    try:
        if exp.evaluate is not None:
            # the profile's name only picks the scenarios; every run is under ``config``
            metrics, status, fell_at = exp.evaluate(
                "hardware", seed=seed, accuracy=accuracy, hardware=config
            )
            span = REMARK1_HORIZON  # the checks of a measured experiment do not read it
        else:
            scenario = builtin_scenario(name)
            if duration is not None:
                scenario = dataclasses.replace(scenario, duration=float(duration))
            result = simulate(scenario, hardware=config, seed=seed, accuracy=accuracy)
            metrics = experiment_metrics(name, scenario, result)
            status, fell_at, span = result.status, result.fell_at, scenario.duration
        error = None
    except Exception as err:  # a candidate that breaks the integrator counts as disagreeing
        metrics, status, fell_at, error = {}, "error", None, f"{type(err).__name__}: {err}"
    if error is None:
        agrees = judge(name, metrics, status, fell_at)
        failed = exp.failed_checks(metrics, status, fell_at)
        signed = margin(name, metrics, status, fell_at, span)
    else:
        agrees, failed, signed = False, [error], -1.0
    return {
        "agrees": bool(agrees),
        "failed_checks": failed,
        "margin": float(signed),
        "status": status,
        "fell_at": None if fell_at is None else float(fell_at),
        "metrics": {k: jsonable(metrics.get(k)) for k in _KEPT_METRICS if k in metrics},
    }


def run_experiments(task: tuple) -> dict:
    """Simulate one profile on a set of experiments (runs in a worker).

    ``task`` = (index, profile YAML text, values {path: value}, experiments ((name, duration or
    None), …), noise seed or None[, integrator accuracy or None]).  Returns plain data: the values,
    per experiment its verdict, failed checks, margin, status and main metrics, and the wall time;
    no score (:func:`fit_score` is the search's).
    """
    index, profile_text, values, spec, noise_seed = task[:5]
    accuracy = task[5] if len(task) > 5 else None
    started = time.perf_counter()
    config = apply_values(load_profile_text(profile_text), values)
    out = {name: _run_one(name, duration, config, noise_seed, accuracy) for name, duration in spec}
    return {
        "index": int(index),
        "values": {k: _value(v) for k, v in values.items()},
        "experiments": out,
        "noise_seed": noise_seed,
        "accuracy": accuracy,
        "wall_time_s": time.perf_counter() - started,
    }


def fit_score(experiments: Mapping[str, dict], fit: Sequence[str]) -> dict:
    """The search's score of one run: over the ``fit`` experiments only, ``agreeing`` (their count
    of agreeing verdicts), ``mean_margin`` and ``score`` = agreeing + :data:`MARGIN_WEIGHT` × mean
    margin.  Entries of ``experiments`` not in ``fit`` (validation, extras) are ignored."""
    fit = tuple(fit)
    missing = [n for n in fit if n not in experiments]
    if not fit or missing:
        raise CalibrationError(f"fit score: no results for {', '.join(missing) or 'an empty set'}")
    agreeing = sum(bool(experiments[n]["agrees"]) for n in fit)
    mean_margin = float(np.mean([experiments[n]["margin"] for n in fit]))
    return {
        "agreeing": int(agreeing),
        "mean_margin": mean_margin,
        "score": float(agreeing + MARGIN_WEIGHT * mean_margin),
    }


def evaluate_candidate(task: tuple) -> dict:
    """:func:`run_experiments` and the :func:`fit_score` of the task's experiments (all fitted)."""
    out = run_experiments(task)
    out.update(fit_score(out["experiments"], [name for name, _ in task[3]]))
    return out


# ----------------------------------------------------------------------------- the search
def _scan_points(p: Parameter, at: float) -> list:
    """The line scan's points of one parameter in the unit cube, around ``at``: the grid 0, ¼, …, 1
    except the point nearest ``at``; a categorical parameter's other choices."""
    if p.is_categorical:
        return [_to_unit(p, c) for c in p.choices if _to_unit(p, c) != at]
    grid = np.linspace(0.0, 1.0, SCAN_POINTS + 1)
    nearest = int(np.argmin(np.abs(grid - at)))
    return [float(g) for k, g in enumerate(grid) if k != nearest]


def _scan_size(p: Parameter) -> int:
    return len(p.choices) - 1 if p.is_categorical else SCAN_POINTS


def _bar(total: int, stage: str, progress) -> tqdm:
    """The ``tqdm.auto`` bar of a stage: shown with ``progress`` (a widget in a notebook; in a
    terminal only when stderr is one), whose lines are written beside it (``tqdm.write``)."""
    return tqdm(
        total=total,
        desc=f"calibrate: {stage}",
        unit="run",
        disable=None if progress is not None else True,  # None: off when stderr is no terminal
    )


def _line(c: dict, best: dict, total: int) -> str:
    verdicts = " ".join(f"{n}:{'Y' if e['agrees'] else '-'}" for n, e in c["experiments"].items())
    return (
        f"[{c['index'] + 1}/{total}] {c.get('stage', '')} agrees "
        f"{c['agreeing']}/{len(c['experiments'])} score {c['score']:.3f} ({verdicts}; "
        f"{c['wall_time_s']:.1f} s) | best #{best['index'] + 1} score {best['score']:.3f} "
        f"({best['agreeing']}/{len(best['experiments'])})"
    )


def search(
    box: Sequence[Parameter] = DEFAULT_BOX,
    *,
    budget: int = 100,
    seed: int = 0,
    workers: int = 2,
    base="hardware",
    experiments: Sequence[str] = DEFAULT_EXPERIMENTS,
    durations: Mapping[str, float] | None = None,
    refine_fraction: float = 0.3,
    polish_fraction: float = 0.2,
    scan: bool = True,
    include_base: bool = True,
    noise_seed: int | None = None,
    progress: Callable[[str], None] | None = tqdm.write,
) -> dict:
    """Search the box (module docstring); returns a JSON-ready dict (see :func:`write_outputs`).

    ``budget``: candidates simulated in all (>= 1); ``seed``: of the candidate generator, not of the
    sensor noise (``noise_seed``, None: each scenario's ``seed``); ``workers``: processes (1: this
    one); ``base``: the profile whose other figures stay fixed (a built-in name, a YAML path or a
    HardwareConfig).  ``experiments``: the fit set, the only experiments simulated and scored.
    ``durations`` overrides their durations {name: seconds} (None: :data:`DEFAULT_DURATIONS`,
    verdict-preserving caps).  ``refine_fraction`` (in [0, 1)) of the budget left after the scan and
    the polish goes to the Gaussian refinement, ``polish_fraction`` of the budget to the coordinate
    search; ``scan`` runs the line scan when the budget is at least twice its size;
    ``include_base`` evaluates the base's own values first (when inside the box).
    """
    for name, value in (("budget", budget), ("workers", workers)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise CalibrationError(f"{name} must be a positive integer, got {value!r}")
    for name, value in (("refine_fraction", refine_fraction), ("polish_fraction", polish_fraction)):
        if not (0.0 <= value < 1.0):
            raise CalibrationError(f"{name} must be in [0, 1), got {value!r}")
    base_config = base if isinstance(base, HardwareConfig) else load_profile(base)
    box = validate_box(box, base_config)
    if durations is None:
        durations = {n: d for n, d in DEFAULT_DURATIONS.items() if n in tuple(experiments)}
    spec = _experiment_spec(experiments, durations)
    profile_text = dump_profile(base_config)
    rng = np.random.default_rng(seed)
    budget, workers = int(budget), int(workers)
    started = time.perf_counter()

    planned = []  # (stage, values)
    base_values = values_of(base_config, box)
    if include_base and not outside_box(base_values, box):
        planned.append(("base", base_values))
    n_polish = int(round(polish_fraction * budget)) if budget > len(planned) + 2 else 0
    scan_size = sum(_scan_size(p) for p in box)
    n_scan = scan_size if scan and budget >= 2 * scan_size + len(planned) else 0
    global_budget = budget - n_polish - n_scan  # base + Latin hypercube + Gaussian refinement
    n_refine = (
        int(round(refine_fraction * global_budget)) if global_budget > len(planned) + 1 else 0
    )
    n_lhs = max(0, global_budget - len(planned) - n_refine)
    planned += [("lhs", v) for v in latin_hypercube(box, n_lhs, rng)] if n_lhs else []

    candidates = []
    best = None

    def run(batch, executor):
        nonlocal best
        tasks = [
            (len(candidates) + i, profile_text, values, spec, noise_seed)
            for i, (_, values) in enumerate(batch)
        ]
        improved = False
        for (stage, _), c in zip(batch, process_map(evaluate_candidate, tasks, pool=executor)):
            c["stage"] = stage
            candidates.append(c)
            if best is None or c["score"] > best["score"]:
                best, improved = c, True
            bar.update()
            if progress is not None:
                progress(_line(c, best, budget))
        return improved

    def refine(executor, end):  # step 3 of the module docstring; σ stays >= 0.02
        sigma = 0.15
        while len(candidates) < end:
            centre = _unit_point(box, best["values"])
            batch = []
            for _ in range(min(REFINE_BATCH, end - len(candidates))):
                u = np.clip(centre + sigma * rng.standard_normal(len(box)), 0.0, 1.0)
                batch.append(("refine", _values_at(box, u)))
            if not run(batch, executor):
                sigma = max(0.02, 0.7 * sigma)

    def polish(executor, end):  # step 5; the step stays >= 0.01
        step, axis, quiet = 0.15, 0, 0
        while len(candidates) < end:
            centre = _unit_point(box, best["values"])
            if box[axis].is_categorical:
                moves = [_to_unit(box[axis], c) for c in box[axis].choices]
            else:
                moves = [min(1.0, max(0.0, centre[axis] + sign * step)) for sign in (+1.0, -1.0)]
            batch = []
            for target in moves:
                u = centre.copy()
                u[axis] = target
                if u[axis] != centre[axis] and len(candidates) + len(batch) < end:
                    batch.append(("polish", _values_at(box, u)))
            improved = run(batch, executor) if batch else False
            quiet = 0 if improved else quiet + 1
            axis = (axis + 1) % len(box)
            if quiet >= len(box):
                step, quiet = max(0.01, 0.5 * step), 0

    def line_scan(executor, end):  # step 4
        for j in range(len(box)):
            centre = _unit_point(box, best["values"])
            batch = []
            for g in _scan_points(box[j], centre[j]):
                if len(candidates) + len(batch) < end:
                    u = centre.copy()
                    u[j] = g
                    batch.append(("scan", _values_at(box, u)))
            if batch:
                run(batch, executor)

    def stages(executor):
        run(planned, executor)
        refine(executor, budget - n_polish - n_scan)
        line_scan(executor, budget - n_polish)
        polish(executor, budget)

    with process_pool(workers) as executor, _bar(budget, "search", progress) as bar:
        stages(executor)

    chosen = max(candidates, key=lambda c: (c["score"], -c["index"]))
    return {
        "box": [p.to_dict() for p in box],
        "seed": int(seed),
        "budget": budget,
        "workers": workers,
        "experiments": [n for n, _ in spec],
        "durations": {n: d for n, d in spec if d is not None},
        "noise_seed": noise_seed,
        "margin_weight": MARGIN_WEIGHT,
        "refine_fraction": refine_fraction,
        "polish_fraction": polish_fraction,
        "scan": bool(n_scan),
        "base_values": base_values,
        "base_profile": profile_text,
        "candidates": candidates,
        "chosen": {k: chosen[k] for k in _CHOSEN},
        "wall_time_s": time.perf_counter() - started,
    }


def chosen_profile(result: dict):
    """The HardwareConfig of the chosen candidate."""
    return apply_values(load_profile_text(result["base_profile"]), result["chosen"]["values"])


def select_robust(
    result: dict,
    noise_seeds: Sequence[int],
    *,
    top: int = 4,
    workers: int = 2,
    progress: Callable[[str], None] | None = tqdm.write,
) -> dict:
    """Re-run the ``top`` best-scoring distinct candidates with other sensor-noise seeds (on the
    fit set only) and choose the one with the best mean fit score over the search's runs and these
    (a guard against values that agree only for one noise realization).  Updates
    ``result["chosen"]`` and adds ``result["robustness"]``."""
    seeds = [int(x) for x in noise_seeds]
    if not seeds:
        return result
    if top < 1:
        raise CalibrationError(f"top must be at least 1, got {top!r}")
    ranked = sorted(result["candidates"], key=lambda c: (-c["score"], c["index"]))
    picked, seen = [], set()
    for c in ranked:
        key = tuple(sorted(c["values"].items()))
        if key not in seen:
            seen.add(key)
            picked.append(c)
        if len(picked) == top:
            break
    started = time.perf_counter()
    spec = tuple((n, result["durations"].get(n)) for n in result["experiments"])
    tasks = [
        (c["index"], result["base_profile"], c["values"], spec, s) for c in picked for s in seeds
    ]
    with _bar(len(tasks), "robustness", progress) as bar:
        runs = []
        for r in process_map(evaluate_candidate, tasks, workers):
            runs.append(r)
            bar.update()
    table = []
    for i, c in enumerate(picked):
        mine = runs[i * len(seeds) : (i + 1) * len(seeds)]
        for s, r in zip(seeds, mine):
            r["noise_seed"] = s
        scores = [c["score"]] + [r["score"] for r in mine]
        row = {
            "index": c["index"],
            "score": c["score"],
            "agreeing": c["agreeing"],
            "seed_scores": [r["score"] for r in mine],
            "seed_agreeing": [r["agreeing"] for r in mine],
            "robust_score": float(np.mean(scores)),
            "runs": mine,
        }
        table.append(row)
        if progress is not None:
            progress(
                f"robustness #{c['index'] + 1}: agrees {c['agreeing']} (search seed), "
                + ", ".join(f"{r['agreeing']} (seed {s})" for s, r in zip(seeds, mine))
                + f"; mean score {row['robust_score']:.3f}"
            )
    best = max(table, key=lambda r: (r["robust_score"], -r["index"]))
    chosen = next(c for c in result["candidates"] if c["index"] == best["index"])
    elapsed = time.perf_counter() - started
    result["robustness"] = {
        "noise_seeds": seeds,
        "top": top,
        "candidates": table,
        "wall_time_s": elapsed,
    }
    result["wall_time_s"] = result["wall_time_s"] + elapsed
    result["chosen"] = {
        **{k: chosen[k] for k in _CHOSEN},
        "robust_score": best["robust_score"],
        "selection": f"best mean score over the search's noise seed and seeds {seeds} among the "
        f"{len(table)} best-scoring distinct candidates",
    }
    return result


def _search_seed(result: dict) -> int | None:
    """The sensor-noise seed the search's runs used: its ``noise_seed``, else the scenarios' common
    seed (None if the fitted scenarios differ)."""
    if result.get("noise_seed") is not None:
        return int(result["noise_seed"])
    seeds = {
        builtin_scenario(n).seed for n in result["experiments"] if n in builtin_scenario_names()
    }
    return int(seeds.pop()) if len(seeds) == 1 else None


def evaluate_chosen(
    result: dict,
    *,
    seeds: Sequence[int] = VERDICT_SEEDS,
    validation: Sequence[str] = VALIDATION_SET,
    extras: Sequence[str] = NOT_FITTED,
    tighter: float | None = TIGHTER,
    durations: Mapping[str, float] | None = None,
    workers: int = 2,
    progress: Callable[[str], None] | None = tqdm.write,
) -> dict:
    """The chosen profile's verdicts over sensor-noise ``seeds`` (the default seed first) for the
    fit set, the held-out ``validation`` set and the not-fitted ``extras``, and the default seed
    again at the profile's integrator accuracy / ``tighter`` (None: no tolerance check).

    The fit set's runs of the search and of :func:`select_robust` for the chosen values are reused
    (the same seeds give the same runs).  An experiment of ``validation`` or ``extras`` that is
    fitted is reported as fitted only.  ``durations`` shortens runs (quick tests only; the default
    takes the scenarios' full durations).  Stores ``result["verdicts"]``: per experiment its
    ``role`` (fit / validation / not fitted), ``per_seed`` runs, ``passes``, ``runs``, ``label``,
    ``agrees`` (>= 4/5) and ``tolerance``; returns it.
    """
    seeds = [int(x) for x in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise CalibrationError(f"verdict seeds must be distinct and at least one, got {seeds}")
    fit = list(result["experiments"])
    validation = [n for n in validation if n not in fit]
    extras = [n for n in extras if n not in fit and n not in validation]
    roles = {n: "fit" for n in fit}
    roles.update({n: "validation" for n in validation})
    roles.update({n: "not fitted" for n in extras})
    durations = dict(durations or {})
    spec = dict(_experiment_spec(list(roles), durations))
    chosen = next(c for c in result["candidates"] if c["index"] == result["chosen"]["index"])
    values = chosen["values"]
    known = {}  # seed -> the fit set's results already simulated for the chosen values
    default = _search_seed(result)
    if default is not None:
        known[default] = chosen["experiments"]
    for row in (result.get("robustness") or {}).get("candidates", []):
        if row["index"] == chosen["index"]:
            for run in row["runs"]:
                known[int(run["noise_seed"])] = run["experiments"]
    base = load_profile_text(result["base_profile"])
    accuracy = integrator_accuracy(apply_values(base, values))
    tight = None if tighter is None else accuracy / float(tighter)
    tasks, keys = [], []
    for s in seeds:
        for n in roles:
            if roles[n] == "fit" and s in known and result["durations"].get(n) == spec[n]:
                continue
            keys.append((n, s, "seed"))
            tasks.append((len(tasks), result["base_profile"], values, ((n, spec[n]),), s, None))
    if tight is not None:
        for n in roles:
            keys.append((n, seeds[0], "tolerance"))
            tasks.append(
                (len(tasks), result["base_profile"], values, ((n, spec[n]),), seeds[0], tight)
            )
    started = time.perf_counter()
    runs = {}
    bar = _bar(len(tasks), "verdicts", progress)
    for key, r in zip(keys, process_map(run_experiments, tasks, workers)):
        runs[key] = r["experiments"][key[0]]
        bar.update()
        if progress is not None:
            e = runs[key]
            progress(
                f"verdict {key[0]} seed {key[1]}{' (tolerance)' if key[2] == 'tolerance' else ''}: "
                f"{'agrees' if e['agrees'] else 'disagrees'} (margin {e['margin']:+.2f}; "
                f"{r['wall_time_s']:.1f} s)"
            )
    bar.close()
    table = {}
    for n, role in roles.items():
        per = []
        for s in seeds:
            e = runs.get((n, s, "seed")) or known[s][n]
            per.append({"seed": s, **e})
        passes = sum(e["agrees"] for e in per)
        row = {
            "role": role,
            "per_seed": per,
            "seeds": seeds,
            "passes": int(passes),
            "runs": len(per),
            "class": verdict_class(passes, len(per)),
            "label": verdict_label(passes, len(per)),
            "agrees": verdict_agrees(passes, len(per)),
            "reused_seeds": [s for s in seeds if (n, s, "seed") not in runs],
        }
        if tight is not None:
            t = runs[(n, seeds[0], "tolerance")]
            row["tolerance"] = {
                "accuracy": tight,
                "agrees": t["agrees"],
                "matches": t["agrees"] == per[0]["agrees"],
                "margin": t["margin"],
                "failed_checks": t["failed_checks"],
                "status": t["status"],
                "fell_at": t["fell_at"],
                "metrics": t["metrics"],
            }
        table[n] = row
    elapsed = time.perf_counter() - started
    result["verdicts"] = {
        "seeds": seeds,
        "accuracy": accuracy,
        "tolerance_accuracy": tight,
        "rule": f"agrees only when at least {AGREE_AT:.0%} of the seeds agree (4/5); "
        f"'no' at most {DISAGREE_AT:.0%}; 'marginal' between",
        "experiments": table,
        "wall_time_s": elapsed,
    }
    result["wall_time_s"] = result["wall_time_s"] + elapsed
    return result["verdicts"]


def post_hoc(
    result: dict,
    names: Sequence[str] = VALIDATION_SET,
    *,
    durations: Mapping[str, float] | None = None,
    workers: int = 2,
    progress: Callable[[str], None] | None = tqdm.write,
) -> dict:
    """After the choice: experiments ``names`` (not fitted) run for every searched candidate on the
    search's seed — whether *any* value of the box reproduces a held-out observation, which the
    chosen profile's verdict alone cannot say.  Never read by the search or the selection (call it
    after :func:`select_robust`); stored as ``result["post_hoc"]``: per experiment the number of
    candidates agreeing, the best margin and its candidate, and which of them also agree with
    the fit set's agreements of the chosen profile.  ``durations``: as for
    :func:`evaluate_chosen` (quick tests only)."""
    fit = list(result["experiments"])
    names = [n for n in names if n not in fit]
    spec = _experiment_spec(names, durations)
    noise_seed = result.get("noise_seed")
    tasks = [
        (c["index"], result["base_profile"], c["values"], spec, noise_seed)
        for c in result["candidates"]
    ]
    started = time.perf_counter()
    runs = []
    bar = _bar(len(tasks), "post hoc", progress)
    for r in process_map(run_experiments, tasks, workers):
        runs.append({"index": r["index"], "experiments": r["experiments"]})
        bar.update()
        if progress is not None:
            verdicts = " ".join(
                f"{n}:{'Y' if e['agrees'] else '-'}" for n, e in r["experiments"].items()
            )
            progress(f"post hoc #{r['index'] + 1}: {verdicts} ({r['wall_time_s']:.1f} s)")
    bar.close()
    by_index = {c["index"]: c for c in result["candidates"]}
    chosen_fit = {n for n in fit if by_index[result["chosen"]["index"]]["experiments"][n]["agrees"]}
    summary = {}
    for n in names:
        agree = [r for r in runs if r["experiments"][n]["agrees"]]
        best = max(runs, key=lambda r: r["experiments"][n]["margin"])
        summary[n] = {
            "agreeing_candidates": len(agree),
            "agreeing": [r["index"] for r in agree],
            "with_chosen_fit_agreements": sum(
                all(by_index[r["index"]]["experiments"][m]["agrees"] for m in chosen_fit)
                for r in agree
            ),
            "best_margin": best["experiments"][n]["margin"],
            "best_margin_candidate": best["index"],
            "best_margin_outcome": _observed(best["experiments"][n], n),
        }
    result["post_hoc"] = {
        "names": names,
        "noise_seed": noise_seed,
        "runs": runs,
        "summary": summary,
        "wall_time_s": time.perf_counter() - started,
    }
    result["wall_time_s"] = result["wall_time_s"] + result["post_hoc"]["wall_time_s"]
    result.setdefault("timing", {})["post hoc"] = result["post_hoc"]["wall_time_s"]
    return result["post_hoc"]


def sensitivity(
    result: dict, *, workers: int = 2, progress: Callable[[str], None] | None = tqdm.write
) -> list:
    """One-at-a-time study around the chosen values: each parameter over the grid 0, ¼, ½, ¾, 1 of
    its range (log scale where logarithmic), the others held; stored as ``result["sensitivity"]``
    (not candidates)."""
    box = [Parameter.from_dict(p) for p in result["box"]]
    chosen = result["chosen"]["values"]
    spec = tuple((n, result["durations"].get(n)) for n in result["experiments"])
    noise_seed = result.get("noise_seed")
    started = time.perf_counter()
    tasks = []
    for p in box:
        grid = p.choices if p.is_categorical else np.linspace(0.0, 1.0, SCAN_POINTS + 1)
        for g in grid:
            v = g if p.is_categorical else _from_unit(p, float(g))
            if v != chosen[p.name]:
                values = {**chosen, p.name: v}
                tasks.append((-1 - len(tasks), result["base_profile"], values, spec, noise_seed))
    runs = []
    bar = _bar(len(tasks), "sensitivity", progress)
    for r in process_map(evaluate_candidate, tasks, workers):
        runs.append(r)
        bar.update()
        r["stage"] = "sensitivity"
        if progress is not None:
            moved = next(k for k in chosen if r["values"][k] != chosen[k])
            progress(
                f"sensitivity {moved} = {_fmt(r['values'][moved])}: agrees "
                f"{r['agreeing']}/{len(r['experiments'])}"
            )
    bar.close()
    result["sensitivity"] = runs
    result["wall_time_s"] = result["wall_time_s"] + time.perf_counter() - started
    return runs


# ----------------------------------------------------------------------------- reports
def _fmt(v, unit=""):
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}{(' ' + unit) if unit else ''}"
    return str(v)


#: What a run's outcome is shown by, per experiment (metric key, label); others: the general keys.
_SHOWN = {
    "fig8": (("push_displacement", "push"), ("recovery_time", "recovers")),
    "fig9": (("max_abs_theta", "max|θ|"),),
    "fig10": (("push_displacement", "push"), ("max_abs_theta_before_push", "max|θ| before")),
    "fig11": (("steady_state_error", "ss err"),),
    "fig11_delta0": (("steady_state_error", "ss err"),),
    "fig12": (("settling_time", "settles"), ("zero_crossings_x", "x crossings")),
    "fig12_lqr_surface": (("recovery_time", "recovers"),),
    "fig13": (("mean_theta_last_10s", "mean θ"), ("mean_u_last_10s", "mean u")),
    "eq13": (("eq13_measured_e1", "e1,s"), ("eq13_predicted_e1", "(13)")),
    "remark1": (("fig15_first_extreme", "fig15 first u"), ("fig16_first_extreme", "fig16 first u")),
    "fig15": (("reach_time", "reach"), ("settling_time", "settles"), ("backward_motion", "back")),
    "fig16": (
        ("reach_time", "reach"),
        ("settling_time", "settles"),
        ("backward_motion_after_2s", "back after 2 s"),
    ),
    "fig17": (
        ("reach_time", "reach"),
        ("steady_state_error", "ss err"),
        ("mean_theta_last_10s", "mean θ"),
    ),
}
_GENERAL = (
    ("recovery_time", "recovers"),
    ("reach_time", "reach"),
    ("settling_time", "settles"),
    ("steady_state_error", "ss err"),
    ("max_abs_x", "max|x|"),
)


def _observed(e: dict, name: str | None = None) -> str:
    """A run's outcome in a few words: its status and the metrics its checks read."""
    k = e["metrics"]
    bits = [f"fell at {e['fell_at']:.2f} s" if e["status"] == "fell" else e["status"]]
    for key, label in _SHOWN.get(name, _GENERAL):
        bits.append(f"{label} {_fmt(k.get(key))}")
    return ", ".join(bits)


#: The metrics whose spread over the search is reported as evidence, per experiment.
KEY_METRICS = {
    "fig8": ("recovery_time", "max_abs_x", "steady_state_error"),
    "fig9": ("fell_at", "max_abs_theta"),
    "fig10": ("fell_at", "max_abs_theta_before_push"),
    "fig12": ("fell_at", "settling_time", "zero_crossings_x"),
    "fig13": ("mean_theta_last_10s", "mean_u_last_10s", "max_abs_x"),
    "fig15": ("reach_time", "settling_time", "backward_motion"),
    "fig16": ("reach_time", "settling_time", "backward_motion_after_2s"),
    "fig17": ("reach_time", "steady_state_error", "mean_theta_last_10s"),
}


def _spread(values: list) -> dict:
    present = [float(v) for v in values if v is not None]
    out = {"missing": len(values) - len(present)}
    if present:
        out.update(
            min=float(np.min(present)), median=float(np.median(present)), max=float(np.max(present))
        )
    return out


def evidence(result: dict) -> dict:
    """Per fitted experiment: how many candidates agreed (search seed), the best margin, which
    experiments it agreed together with (co-agreement counts), per choice of each categorical
    parameter the agreeing count, and the spread of its key metrics (:data:`KEY_METRICS`) over the
    search."""
    cands = result["candidates"]
    names = result["experiments"]
    box = [Parameter.from_dict(p) for p in result["box"]]
    out = {}
    for n in names:
        agree = [c for c in cands if c["experiments"][n]["agrees"]]
        best = max(cands, key=lambda c: c["experiments"][n]["margin"])
        co = {m: sum(1 for c in agree if c["experiments"][m]["agrees"]) for m in names if m != n}
        spread = {}
        for key in KEY_METRICS.get(n, ()):
            vals = [
                c["experiments"][n]["fell_at"]
                if key == "fell_at"
                else c["experiments"][n]["metrics"].get(key)
                for c in cands
            ]
            spread[key] = _spread(vals)
        by_choice = {
            p.name: {
                ch: [
                    sum(1 for c in agree if c["values"][p.name] == ch),
                    sum(1 for c in cands if c["values"][p.name] == ch),
                ]
                for ch in p.choices
            }
            for p in box
            if p.is_categorical
        }
        out[n] = {
            "agreeing_candidates": len(agree),
            "best_margin": best["experiments"][n]["margin"],
            "best_margin_candidate": best["index"],
            "best_margin_outcome": _observed(best["experiments"][n], n),
            "co_agreement": co,
            "by_choice": by_choice,
            "spread": spread,
        }
    return out


def value_reasons(result: dict) -> dict:
    """An automatic reason per chosen value: where it lies in its range, and how the score
    correlates with the parameter over the Latin-hypercube candidates (the refinement's cluster
    would bias it; a categorical parameter: the best and mean score per choice)."""
    box = [Parameter.from_dict(p) for p in result["box"]]
    chosen = result["chosen"]["values"]
    lhs = [c for c in result["candidates"] if c.get("stage") in ("lhs", "base")]
    scores = np.array([c["score"] for c in lhs])
    out = {}
    for p in box:
        if p.is_categorical:
            bits = []
            for ch in p.choices:
                mine = [c["score"] for c in result["candidates"] if c["values"][p.name] == ch]
                if mine:
                    bits.append(
                        f"{ch}: {len(mine)} candidates, best score {max(mine):.3f}, mean "
                        f"{np.mean(mine):.3f}"
                    )
            text = "one of " + ", ".join(p.choices) + "; over the search: " + "; ".join(bits)
        else:
            u = _to_unit(p, chosen[p.name])
            text = (
                "at the lower bound"
                if u < 0.02
                else "at the upper bound"
                if u > 0.98
                else f"inside the range ({100 * u:.0f} % of it{', log scale' if p.log else ''})"
            )
            if len(lhs) >= 3 and np.std(scores) > 0:
                x = np.array([_to_unit(p, c["values"][p.name]) for c in lhs])
                if np.std(x) > 0:
                    r = np.corrcoef(x, scores)[0, 1]
                    text += f"; score correlation over {len(lhs)} sampled candidates {r:+.2f}"
        # one-at-a-time neighbours (the line scan, the polish): the other values equal to the chosen
        # ones
        others = [q.name for q in box if q.name != p.name]
        seen = {}
        for c in result["candidates"] + result.get("sensitivity", []):
            if c["values"][p.name] != chosen[p.name] and all(
                c["values"][o] == chosen[o] for o in others
            ):
                seen.setdefault(c["values"][p.name], c["agreeing"])
        line = sorted(seen.items(), key=lambda kv: str(kv[0]) if p.is_categorical else kv[0])
        if line:
            n = len(result["experiments"])
            text += (
                "; with only this value changed: "
                + ", ".join(
                    f"{v if isinstance(v, str) else format(v, '.3g')} -> {a}/{n}" for v, a in line
                )
                + f" (chosen: {result['chosen']['agreeing']}/{n})"
            )
        out[p.name] = text
    return out


def _spread_text(key: str, s: dict) -> str:
    if "min" not in s:
        return f"{key}: never ({s['missing']} runs)"
    never = f", none in {s['missing']}" if s["missing"] else ""
    return f"{key} {s['min']:.3g} … {s['max']:.3g} (median {s['median']:.3g}{never})"


def command_line(result: dict) -> str:
    """The ``python -m twmr_drake calibrate`` command that reproduces a result (the output
    directory aside)."""
    names = result["experiments"]
    cmd = (
        f"python -m twmr_drake calibrate --budget {result['budget']} --seed {result['seed']} "
        f"--workers {result['workers']}"
    )
    if tuple(names) != DEFAULT_EXPERIMENTS:
        cmd += f" --only {','.join(names)}"
    if result.get("refine_fraction", 0.3) != 0.3:
        cmd += f" --refine-fraction {result['refine_fraction']:g}"
    if result.get("polish_fraction", 0.2) != 0.2:
        cmd += f" --polish-fraction {result['polish_fraction']:g}"
    if not any(c.get("stage") == "base" for c in result["candidates"]):
        cmd += " --skip-base"
    box = [Parameter.from_dict(p) for p in result["box"]]
    if not result.get("scan", True) and result["budget"] >= 2 * sum(_scan_size(p) for p in box):
        cmd += " --no-scan"
    if result.get("base_label", "hardware") != "hardware":
        cmd += f" --base {result['base_label']}"
    rob = result.get("robustness")
    if rob is None:
        cmd += " --robustness-seeds ''"
    else:
        if tuple(rob["noise_seeds"]) != ROBUST_SEEDS:
            cmd += f" --robustness-seeds {','.join(map(str, rob['noise_seeds']))}"
        if rob["top"] != 4:
            cmd += f" --robust-top {rob['top']}"
    ver = result.get("verdicts")
    if ver is None:
        cmd += " --verdict-seeds 0"
    elif ver["seeds"] != list(range(len(VERDICT_SEEDS))):
        cmd += f" --verdict-seeds {len(ver['seeds'])}"
    if result.get("post_hoc"):
        cmd += " --post-hoc"
    if result.get("sensitivity"):
        cmd += " --sensitivity"
    return cmd


def _short(path: str) -> str:
    """A parameter's path without its first part's suffix: drive.viscous, estimator.kind."""
    parts = path.split(".")
    return ".".join([parts[0].split("_")[0]] + parts[1:]) if len(parts) > 1 else path


def _verdict_rows(result: dict, role: str) -> list:
    ver = result["verdicts"]
    rows = []
    for n, v in ver["experiments"].items():
        if v["role"] != role:
            continue
        per = " ".join(("Y" if e["agrees"] else "·") for e in v["per_seed"])
        margins = ", ".join(f"{e['margin']:+.2f}" for e in v["per_seed"])
        t = v.get("tolerance")
        tol = (
            "—"
            if t is None
            else f"{'yes' if t['agrees'] else 'no'}{'' if t['matches'] else ' (**differs**)'}"
        )
        first = v["per_seed"][0]
        rows.append(
            f"| {n} | **{v['label']}** | {per} | {margins} | {tol} | {_observed(first, n)} | "
            f"{'; '.join(first['failed_checks']) or '—'} |"
        )
    return rows


def _count(result: dict, role: str) -> tuple:
    rows = [v for v in result["verdicts"]["experiments"].values() if v["role"] == role]
    return sum(v["agrees"] for v in rows), len(rows)


def write_outputs(
    result: dict,
    out: Path,
    *,
    reasons: Mapping[str, str] | None = None,
    notes: Sequence[str] | None = None,
) -> None:
    """DIR/calibration.json and DIR/calibration.md."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ev = evidence(result)
    data = dict(result)
    data["evidence"] = ev
    files.write_text(out / "calibration.json", json_text(data, indent=1))

    box = {p["name"]: Parameter.from_dict(p) for p in result["box"]}
    chosen = next(c for c in result["candidates"] if c["index"] == result["chosen"]["index"])
    names = result["experiments"]
    ver = result.get("verdicts")
    timing = result.get("timing", {})
    lines = [
        "# Calibration of the hardware profile, with held-out validation",
        "",
        f"Generated by `{command_line(result)}` "
        f"(twmr_drake/analysis/calibration.py): {len(result['candidates'])} candidates "
        f"in {result['wall_time_s']:.0f} s of wall time"
        + (" (" + ", ".join(f"{k} {v:.0f} s" for k, v in timing.items()) + ")" if timing else "")
        + ".",
        "",
        f"**{len(box)} parameters fitted against {len(names)} observations** "
        f"({', '.join(names)}). "
        + (
            "Held out for validation: "
            + ", ".join(n for n, v in ver["experiments"].items() if v["role"] == "validation")
            + " — no stage of the search or of the selection simulates them."
            if ver
            else ""
        ),
        "",
        f"Score of a candidate = agreeing fit experiments + {result['margin_weight']} × their mean "
        "margin (`fit_score`; verdicts and margins are `analysis/experiments.py`'s `judge` and "
        "`margin`), on the scenarios' sensor-noise seed.",
        "",
    ]
    if ver:
        fa, fn = _count(result, "fit")
        va, vn = _count(result, "validation")
        xa, xn = _count(result, "not fitted")
        lines += [
            "## Result",
            "",
            f"Verdicts over sensor-noise seeds {', '.join(map(str, ver['seeds']))} "
            f"({ver['rule']}); the tolerance column is the default seed at integrator accuracy "
            f"{_fmt(ver['tolerance_accuracy'])} (the profile's {_fmt(ver['accuracy'])} / "
            f"{TIGHTER:g}). Columns: verdict, agreement per seed, margin per seed, the "
            "tolerance run's verdict, the default seed's run and its failed checks.",
            "",
            f"- fit set: **{fa} of {fn}** agree — fitted, so not evidence of the model;",
            f"- validation set (held out): **{va} of {vn}** agree;",
            f"- not fitted extras: {xa} of {xn} agree.",
            "",
        ]
        head = [
            "| experiment | verdict | per seed | margins | tolerance / 10 | default seed's run | "
            "failed checks (default seed) |",
            "|---|---|---|---|---|---|---|",
        ]
        for role, title in (
            ("fit", "Fit set (fitted — not independent evidence)"),
            ("validation", "Validation set (held out)"),
            ("not fitted", "Not fitted extras (reported, not counted as validation)"),
        ):
            rows = _verdict_rows(result, role)
            if rows:
                lines += [f"### {title}", ""] + head + rows + [""]
    lines += [
        "## The split (fixed before the search: `FIT_SET`, `VALIDATION_SET`)",
        "",
        "| experiment | role | what it tests |",
        "|---|---|---|",
    ]
    for n in names:
        lines.append(f"| {n} | fit | {SPLIT_REASONS.get(n, EXPERIMENTS[n].paper)} |")
    if ver:
        for n, v in ver["experiments"].items():
            if v["role"] != "fit":
                lines.append(
                    f"| {n} | {v['role']} | {SPLIT_REASONS.get(n, EXPERIMENTS[n].paper)} |"
                )
    for n, why in NOT_OBSERVATIONS.items():
        lines.append(f"| {n} | not an observation | {why} |")
    lines += [
        "",
        "## Chosen values (box and reason)",
        "",
        f"Chosen: candidate #{chosen['index'] + 1} ({chosen.get('stage', '')}), "
        f"{chosen['agreeing']}/{len(names)} fit experiments agreeing on the search's seed, "
        f"score {chosen['score']:.3f}"
        + (
            f"; {result['chosen']['selection']} (mean {result['chosen']['robust_score']:.3f})"
            if "selection" in result["chosen"]
            else ""
        )
        + ".",
        "",
        "| parameter | chosen | range searched | unit | why the range is plausible |",
        "|---|---|---|---|---|",
    ]
    for name, v in chosen["values"].items():
        p = box[name]
        rng = (
            "{" + ", ".join(p.choices) + "}"
            if p.is_categorical
            else f"[{p.low:.4g}, {p.high:.4g}]{' (log)' if p.log else ''}"
        )
        lines.append(f"| `{name}` | {_fmt(v)} | {rng} | {p.unit or '—'} | {p.reason} |")
    base = load_profile_text(result["base_profile"])
    lines += [
        "",
        "Not fitted (held at the base profile's values; `FIXED_FIGURES`):",
        "",
        "| figure | value | unit | source |",
        "|---|---|---|---|",
    ]
    for path, _, unit, source in FIXED_FIGURES:
        lines.append(f"| `{path}` | {overlay_value(base, path)} | {unit} | {source} |")
    lines += [
        "",
        "Nor are the computation delay, the rotor inertia, the current and voltage limits, the "
        "encoder, the ADC and the IMU's filters and scales (the paper's or datasheet figures, or "
        "assumptions stated in the profile).",
    ]
    rob = result.get("robustness")
    if rob:
        seeds = rob["noise_seeds"]
        lines += [
            "",
            "## Selection: the best candidates re-scored over seeds",
            "",
            f"The {len(rob['candidates'])} best-scoring distinct candidates (search seed) re-run "
            f"on the fit set with noise seeds {', '.join(map(str, seeds))}; the chosen one has the "
            "best mean fit score.",
            "",
            "| candidate | stage | score (search seed) | fit agreeing per seed | mean score | "
            "values | chosen |",
            "|---|---|---|---|---|---|---|",
        ]
        by_index = {c["index"]: c for c in result["candidates"]}
        for r in rob["candidates"]:
            per = ", ".join([f"{r['agreeing']}"] + [f"{a}" for a in r["seed_agreeing"]])
            vals = ", ".join(
                f"{_short(k)} {_fmt(v)}" for k, v in by_index[r["index"]]["values"].items()
            )
            lines.append(
                f"| #{r['index'] + 1} | {by_index[r['index']].get('stage', '')} | "
                f"{r['score']:.3f} | {per} | {r['robust_score']:.3f} | {vals} | "
                f"{'**yes**' if r['index'] == chosen['index'] else ''} |"
            )
    auto = value_reasons(result)
    lines += [
        "",
        "## Reasons for the choice",
        "",
        "Per value of the chosen candidate: where it lies in its range, how the score varied with "
        "it over the sampled (base and Latin-hypercube) candidates, and the fit agreement counts "
        "with only this value changed (line scan, polish, or the --sensitivity study; search "
        "seed):",
        "",
    ]
    lines += [
        f"- `{k}` = {_fmt(chosen['values'][k])}: {v}"
        + (f". {reasons[k]}" if reasons and k in reasons else "")
        for k, v in auto.items()
    ]
    total = len(result["candidates"])
    lines += [
        "",
        "## Evidence: how often each fitted observation was reproduced in the search",
        "",
        "| experiment | candidates agreeing | by variant (agreeing/candidates) | best margin "
        "(candidate: outcome) | agreeing together with |",
        "|---|---|---|---|---|",
    ]
    for n in names:
        e = ev[n]
        co = ", ".join(f"{m} {c}" for m, c in e["co_agreement"].items())
        var = "; ".join(
            ", ".join(f"{ch} {a}/{t}" for ch, (a, t) in d.items()) for d in e["by_choice"].values()
        )
        lines.append(
            f"| {n} | {e['agreeing_candidates']}/{total} | {var or '—'} | {e['best_margin']:+.2f} "
            f"(#{e['best_margin_candidate'] + 1}: {e['best_margin_outcome']}) | {co} |"
        )
    ph = result.get("post_hoc")
    if ph:
        lines += [
            "",
            "## After the choice: the held-out experiments over all searched candidates",
            "",
            f"Run after the selection (`post_hoc`; never read by the search or the choice), on the "
            f"search's seed, for each of the {total} candidates: does any value of the box "
            "reproduce a held-out observation?",
            "",
            "| experiment | candidates agreeing | of them also agreeing with the chosen profile's "
            "fit agreements | best margin (candidate: outcome) |",
            "|---|---|---|---|",
        ]
        for n, e in ph["summary"].items():
            lines.append(
                f"| {n} | {e['agreeing_candidates']}/{total} | {e['with_chosen_fit_agreements']} "
                f"| {e['best_margin']:+.2f} (#{e['best_margin_candidate'] + 1}: "
                f"{e['best_margin_outcome']}) |"
            )
    tried = "; ".join(
        f"{p.name} "
        + ("{" + ", ".join(p.choices) + "}" if p.is_categorical else f"[{p.low:.3g}, {p.high:.3g}]")
        for p in box.values()
    )
    lines += ["", "## Observations not reproduced", ""]
    if ver:
        missing = [(n, v) for n, v in ver["experiments"].items() if not v["agrees"]]
    else:
        missing = [(n, None) for n in names if not chosen["experiments"][n]["agrees"]]
    if not missing:
        lines.append("None.")
    else:
        lines.append(
            f"What was tried: {total} candidates over the box ({tried}), scored on the fit set."
        )
        lines.append("")
    for n, v in missing:
        ce = v["per_seed"][0] if v else chosen["experiments"][n]
        seen = (
            "; ".join(f"seed {e['seed']}: {_observed(e, n)}" for e in v["per_seed"][1:])
            if v
            else ""
        )
        verdict = f"{v['label']}, " if v else ""
        role = v["role"] if v else "fit"
        head = (
            f"- **{n}** ({role}; {verdict}default seed: {_observed(ce, n)}; failed: "
            f"{'; '.join(ce['failed_checks']) or 'none'}" + (f"; {seen}" if seen else "") + "). "
        )
        if role == "fit":
            e = ev[n]
            if e["agreeing_candidates"] == 0:
                what = (
                    f"No candidate of the {total} reproduced it on the search's seed; the closest "
                    f"(#{e['best_margin_candidate'] + 1}, margin {e['best_margin']:+.2f}) does: "
                    f"{e['best_margin_outcome']}."
                )
            else:
                what = (
                    f"{e['agreeing_candidates']} of {total} candidates reproduced it on the "
                    "search's seed, but not together with the others the chosen values reproduce, "
                    "or not over the seeds (co-agreement counts above)."
                )
            spread = "; ".join(_spread_text(k, s) for k, s in e["spread"].items())
            lines.append(head + what + f" Over all {total} candidates: {spread}.")
        elif role == "validation":
            phe = (ph or {}).get("summary", {}).get(n)
            if phe is None:
                what = (
                    "Held out: it was not searched for, so this is the calibrated model's "
                    "prediction, not a statement that no value in the box reproduces it."
                )
            elif phe["agreeing_candidates"] == 0:
                what = (
                    f"Held out; after the choice it was run for all {total} searched candidates "
                    "and none reproduced it on the search's seed: the closest "
                    f"(#{phe['best_margin_candidate'] + 1}, margin {phe['best_margin']:+.2f}) "
                    f"does: {phe['best_margin_outcome']}."
                )
            else:
                what = (
                    f"Held out; after the choice it was run for all {total} searched candidates: "
                    f"{phe['agreeing_candidates']} reproduce it on the search's seed, "
                    f"{phe['with_chosen_fit_agreements']} of them together with the fit "
                    "experiments the chosen profile agrees with."
                )
            lines.append(head + what)
        else:
            lines.append(head + "Not fitted; reported for information, not counted as validation.")
    if notes:
        lines += ["", "## Notes", ""] + [f"- {t}" for t in notes]
    files.write_text(out / "calibration.md", "\n".join(lines) + "\n")
