"""The paper's experiments: what each reports, how agreement is judged, and the measured metrics.

Each experiment is a shipped scenario (``twmr_drake/scenarios/NAME.yaml``) plus an entry here with
the paper's reported outcome (Section V, in words), the criterion that turns it into numbers, and a
judge computing ``agrees`` from a simulation's metrics.  A disagreement is a finding: the report
explains it, it is not an error.
"""

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from twmr_drake.control.registry import fuzzy_rule_base
from twmr_drake.errors import HardwareConfigError
from twmr_drake.hardware.system import builtin_profile_names
from twmr_drake.model.dynamics import equilibrium
from twmr_drake.scenarios import Fuzzy, Regulation, Scenario, builtin_scenario
from twmr_drake.sim import metrics as m
from twmr_drake.sim.runner import SimulationResult, simulate

__all__ = [
    "Check",
    "Experiment",
    "EXPERIMENTS",
    "PROFILES",
    "scenario_for",
    "has_own_scenario",
    "experiment_metrics",
    "judge",
    "margin",
    "equivalent_gain_study",
    "EQ13_WINDOW",
    "EQ13_TOLERANCE",
    "eq13_prediction",
    "eq13_metrics",
    "REMARK1_RUNS",
    "REMARK1_THRESHOLD",
    "REMARK1_HORIZON",
    "move_start",
    "rest_twin",
    "remark1_metrics",
    "remark1_evaluate",
]


def _profiles() -> tuple:
    names = builtin_profile_names()
    return tuple(["nominal"] + [n for n in names if n != "nominal"])


#: Model profiles the experiments run in (``reproduce --profile``; the YAML files in
#: twmr_drake/hardware/profiles/), nominal first.
PROFILES = _profiles()


def has_own_scenario(name: str) -> bool:
    """Whether the experiment runs a scenario of its own: not fig18 (a computation on the plant,
    not a run) nor one measured on other scenarios' runs (``Experiment.evaluate``, remark1)."""
    return name != "fig18" and EXPERIMENTS[name].evaluate is None


def scenario_for(name: str, profile: str = "nominal") -> Scenario:
    """The shipped scenario ``name``; the profile (checked here) is applied when simulating."""
    if profile not in PROFILES:
        raise HardwareConfigError(f"unknown profile {profile!r}; known: {', '.join(PROFILES)}")
    return builtin_scenario(name)


@dataclass(frozen=True)
class Check:
    """One part of a criterion: a description with the metric it reads, its verdict and its margin.

    ``ok(metrics, status, fell_at) -> bool`` is the verdict.  ``slack(metrics, status, fell_at,
    duration) -> float`` (``duration``: the scenario's [s]) is signed and normalized by a scale of
    the check: > 0 passes with that much room, < 0 misses by that much; :meth:`margin` clips it to
    [-1, 1].  The constructors below make both from one threshold.
    """

    text: str
    ok: Callable[[dict, str, float | None], bool]
    slack: Callable[[dict, str, float | None, float], float]

    def margin(self, metrics: dict, status: str, fell_at: float | None, duration: float) -> float:
        """The slack clipped to [-1, 1] (a missing metric, NaN, counts as the worst miss, -1)."""
        v = self.slack(metrics, status, fell_at, duration)
        return -1.0 if not math.isfinite(v) else max(-1.0, min(1.0, v))


@dataclass(frozen=True)
class Experiment:
    """A paper experiment: its reported outcome and the criterion turned into checks.

    Most experiments are the run of their own scenario, judged on its metrics.  ``measure``
    (scenario, result) → dict adds metrics of that run before judging (eq13: the steady offset
    beside (13)'s prediction); ``evaluate`` (profile) → (metrics, status, fell_at) replaces the run
    for an experiment measured on other scenarios' runs (remark1, on fig15 and fig16).
    """

    name: str
    paper: str  # the paper's outcome, in words
    checks: tuple  # of Check; agreement = all pass
    measure: Callable[[Scenario, SimulationResult], dict] | None = None
    evaluate: Callable[[str], tuple[dict, str, float | None]] | None = None

    @property
    def criterion(self) -> str:
        """How agreement is judged, in words."""
        return "; ".join(c.text for c in self.checks)

    def failed_checks(self, metrics: dict, status: str, fell_at: float | None) -> list[str]:
        """The texts of the checks a run fails."""
        return [c.text for c in self.checks if not c.ok(metrics, status, fell_at)]

    def margin(self, metrics: dict, status: str, fell_at: float | None, duration: float) -> float:
        """The smallest margin of the checks, in [-1, 1]: > 0 agrees with room, < 0 misses."""
        return min(c.margin(metrics, status, fell_at, duration) for c in self.checks)


def _get(metrics, key, default=math.nan):
    v = metrics.get(key)
    return default if v is None else v


def _metric(key: str, default: float = math.nan, *, magnitude: bool = False):
    """A reader of one metric (``default`` when missing; its absolute value with ``magnitude``)."""
    if magnitude:
        return lambda k: abs(_get(k, key, default))
    return lambda k: _get(k, key, default)


def _below(text, value, limit, scale, *, inclusive=False, missing=None) -> Check:
    """value < limit (≤ with ``inclusive``); slack (limit − value)/scale, or ``missing(metrics)``
    when the value is missing (NaN)."""

    def slack(k, st, f, duration):
        v = value(k)
        return missing(k) if missing is not None and not math.isfinite(v) else (limit - v) / scale

    if inclusive:
        return Check(text, lambda k, st, f: value(k) <= limit, slack)
    return Check(text, lambda k, st, f: value(k) < limit, slack)


def _above(text, value, limit, scale) -> Check:
    """value > limit; slack (value − limit)/scale."""
    return Check(
        text, lambda k, st, f: value(k) > limit, lambda k, st, f, d: (value(k) - limit) / scale
    )


def _between(text, value, lo, hi) -> Check:
    """lo ≤ value ≤ hi; slack 1 at the centre, 0 at the edges."""
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    return Check(
        text,
        lambda k, st, f: lo <= value(k) <= hi,
        lambda k, st, f, d: (half - abs(value(k) - centre)) / half,
    )


def _flag(key, text) -> Check:
    """A boolean metric that must be true; slack ±1."""
    return Check(
        text, lambda k, st, f: bool(k.get(key)), lambda k, st, f, d: 1.0 if k.get(key) else -1.0
    )


def _off_target(scale):
    """The slack of a run that never settled: −0.2 … −1 as its steady-state error grows to scale."""

    def slack(k):
        sse = abs(_get(k, "steady_state_error"))
        return -(0.2 + 0.8 * min(1.0, (sse if math.isfinite(sse) else 1.0) / scale))

    return slack


def _toward_falling(k) -> float:
    """The slack of a run that should have fallen and did not: −1 … −0.2 as max |θ| grows to 0.5."""
    th = _get(k, "max_abs_theta")
    return -1.0 + 0.8 * min(1.0, (th if math.isfinite(th) else 0.0) / 0.5)


def _fell(st, f) -> bool:
    return st == "fell" and f is not None


def _falls_by(limit, text) -> Check:
    """Falls by t = limit [s]; slack (limit − fall time)/limit, or toward falling if it did not."""
    return Check(
        text,
        lambda k, st, f: _fell(st, f) and f <= limit,
        lambda k, st, f, d: (limit - f) / limit if _fell(st, f) else _toward_falling(k),
    )


def _falls_after(start, text) -> Check:
    """Falls after t = start [s]: slack 0.5 … 1 (the sooner the better), −(start − fall)/start for a
    fall before it, toward falling if it did not fall."""

    def slack(k, st, f, duration):
        if not _fell(st, f):
            return _toward_falling(k)
        if f > start:
            return 0.5 + 0.5 * (duration - f) / max(duration - start, 1e-9)
        return -(start - f) / start

    return Check(text, lambda k, st, f: _fell(st, f) and f > start, slack)


NO_FALL = Check(
    "no fall",
    lambda k, st, f: st == "completed",
    lambda k, st, f, d: 1.0 if st == "completed" else -1.0,
)

_BAND = f"{100 * m.SETTLE_BAND_X:g} cm"  # the settling band in the checks' texts
_SETTLING = _metric("settling_time")
_REACH = _metric("reach_time")
_RECOVERY = _metric("recovery_time")
_SSE = _metric("steady_state_error", magnitude=True)
_TILT_BEFORE_PUSH = _metric("max_abs_theta_before_push")
_MEAN_TILT = _metric("mean_theta_last_10s")


def _upright_before_push(text="|theta| < 0.1 rad before the push") -> Check:
    return _below(text, _TILT_BEFORE_PUSH, 0.1, 0.1)


def _settled_by(by) -> Check:
    text = f"settled within {_BAND} of x_d by {by:g} s"
    return _below(text, _SETTLING, by, 5.0, inclusive=True, missing=_off_target(0.1))


def _reaches_between(lo, hi) -> Check:
    return _between(f"first within {_BAND} of x_d at {lo:g}-{hi:g} s (reach_time)", _REACH, lo, hi)


def _recovers_within(seconds, text) -> Check:
    return _below(text, _RECOVERY, seconds, seconds, inclusive=True, missing=_off_target(0.2))


# ----------------------------------------------------------------------------- eq13
#: eq13's measured steady offset: the mean wheel error x − x_r over the last this many seconds [s].
EQ13_WINDOW = 40.0
#: eq13 agrees when the measured offset is within this fraction of the prediction of (13).
EQ13_TOLERANCE = 0.2


def _inverse_s(c: float) -> float | None:
    """z with S(z) = 2z − z|z| = c (|z| <= 1); None for |c| > 1 (beyond the rule base's reach)."""
    if not math.isfinite(c) or abs(c) > 1.0:
        return None
    return math.copysign(1.0 - math.sqrt(1.0 - abs(c)), c)


def eq13_prediction(scenario: Scenario) -> dict:
    """(13) for a ``!Fuzzy`` scenario without τ_s: the steady wheel error e₁,s with u_flc,s = τ_s.

    At rest with θ_r = θ_e, e₂ = e₃ = e₄ = 0 and the FLC alone must hold the slope's τ_s of (12)
    (:func:`~twmr_drake.model.dynamics.equilibrium`), so e₁,s solves u_flc(e₁, 0, 0, 0) = τ_s.
    Three independent evaluations, in metres:

    * ``e1_rule_base``: the rule base (5)–(6) itself, solved by bisection on [−m₁, m₁] (where it is
      monotone; None if τ_s is beyond its reach);
    * ``e1_corrected_13``: (13) with its factor corrected (NOTES.md: the printed Σnᵢ is a slip),
      u = 0.125 S(e₁/m₁) (n₁+n₂+n₅+n₆−n₃−n₄−n₇−n₈), S(z) = μ_P − μ_N = 2z − z|z|, inverted in closed
      form;
    * ``e1_separable``: the separable identity of the vertex-matched rule base,
      u = −Σ k_j m_j S(e_j/m_j), i.e. −k₁ m₁ S(e₁/m₁) = τ_s (None when ``output_parameters`` are
      given: the identity then does not hold);

    and, for contrast, ``e1_printed_13``: (13) as printed, with 0.125 Σnᵢ.  ``predicted`` is the
    rule base's value.
    """
    c = scenario.controller
    if not isinstance(c, Fuzzy):
        raise ValueError(f"scenario '{scenario.name}': (13) needs a !Fuzzy controller")
    theta_e, tau_s = equilibrium(scenario.plant.params, scenario.slope)
    rb = fuzzy_rule_base(c)
    n = np.asarray(rb.output_parameters, dtype=float)
    m1 = float(rb.ranges[0])

    def u(e1: float) -> float:
        return float(rb.torque(np.array([e1, 0.0, 0.0, 0.0])))

    lo, hi = -m1, m1
    f_lo, f_hi = u(lo) - tau_s, u(hi) - tau_s
    e_rb = None
    if f_lo * f_hi <= 0.0:
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            f_mid = u(mid) - tau_s
            if f_mid == 0.0 or hi - lo < 1e-15:
                break
            if (f_mid > 0.0) == (f_hi > 0.0):
                hi, f_hi = mid, f_mid
            else:
                lo, f_lo = mid, f_mid
        e_rb = 0.5 * (lo + hi)
    factor = 0.125 * float(n[0] + n[1] + n[4] + n[5] - n[2] - n[3] - n[6] - n[7])
    printed = 0.125 * float(n.sum())
    z_corr, z_printed = _inverse_s(tau_s / factor), _inverse_s(tau_s / printed)
    e_sep = None
    if c.output_parameters is None:
        z_sep = _inverse_s(tau_s / (-float(c.gains[0]) * float(c.ranges[0])))
        e_sep = None if z_sep is None else float(c.ranges[0]) * z_sep
    return {
        "theta_e": theta_e,
        "tau_s": tau_s,
        "factor_13": factor,
        "printed_factor_13": printed,
        "e1_rule_base": e_rb,
        "e1_corrected_13": None if z_corr is None else m1 * z_corr,
        "e1_separable": e_sep,
        "e1_printed_13": None if z_printed is None else m1 * z_printed,
        "predicted": e_rb,
    }


def eq13_metrics(scenario: Scenario, result: SimulationResult) -> dict:
    """eq13's metrics: (13)'s prediction (:func:`eq13_prediction`) beside the run's steady offset,
    the mean of x − x_r [m] over the last :data:`EQ13_WINDOW` s, with the mean u [N·m] and the mean
    θ − θ_r [rad] over the same window."""
    pred = eq13_prediction(scenario)
    t = result.t
    lo, hi = max(float(t[0]), float(t[-1]) - EQ13_WINDOW), float(t[-1])
    out = {f"eq13_{k}": v for k, v in pred.items() if k != "predicted"}
    out["eq13_predicted_e1"] = pred["predicted"]
    if hi <= lo:
        return out
    mean = lambda y: m.window_mean(t, y, start=lo, stop=hi)  # noqa: E731
    measured = mean(result.state[:, 0] - result.reference[:, 0])
    out.update(
        {
            "eq13_window_start": lo,
            "eq13_measured_e1": measured,
            "eq13_mean_u": mean(result.torque),
            "eq13_mean_theta_error": mean(result.state[:, 2] - result.reference[:, 2]),
        }
    )
    if pred["predicted"]:
        out["eq13_relative_error"] = abs(measured - pred["predicted"]) / abs(pred["predicted"])
    return out


# ----------------------------------------------------------------------------- remark1
#: The moves Remark 1's non-minimum-phase start is measured on: references (3)–(4) and (15).
REMARK1_RUNS = ("fig15", "fig16")
#: |u| [N·m] that counts as significant (0.1 mN·m: far above rounding, below the torques of a move).
REMARK1_THRESHOLD = 1e-4
#: How much of each move is simulated [s] (the start is over within about 1 s).
REMARK1_HORIZON = 5.0


def move_start(t, reference) -> float:
    """The first sample time [s] at which the reference's (x_r, v_r) leaves its first value."""
    ref = np.asarray(reference, dtype=float)[:, :2]
    moved = np.flatnonzero(np.any(ref != ref[0], axis=1))
    if moved.size == 0:
        raise ValueError("the reference never moves")
    return float(np.asarray(t, dtype=float)[moved[0]])


def rest_twin(scenario: Scenario) -> Scenario:
    """The same scenario (controller, profile seed, θ_r, τ_s) with the reference held at x(0)."""
    return dataclasses.replace(
        scenario,
        name=f"{scenario.name}_rest",
        reference=Regulation(position=float(scenario.initial_state[0])),
    )


def remark1_metrics(move: SimulationResult, rest: SimulationResult) -> dict:
    """Remark 1's numbers for one move (:func:`twmr_drake.sim.metrics.initial_backward_torque`).

    They are read on what the move adds to its rest twin (:func:`rest_twin`, the same run with the
    reference held, the same noise seed): u − u_rest, x − x_rest, θ − θ_rest, from the move's start
    (:func:`move_start`) in the direction of x_d − x(0).  In the nominal model the twin rests, so
    these are the run's own u, x, θ; under a hardware profile the twin's torque (its RMS, reported
    as ``torque_noise_rms``) is noise and backlash dither far larger than the move's first
    torques, which the pairing removes.  ``raw_first_sign`` is the first excursion of the run's
    own u beyond the threshold, without the pairing.
    """
    n = min(len(move.t), len(rest.t))
    t = move.t[:n]
    d = float(np.sign(m.target_position(move.scenario) - move.scenario.initial_state[0]))
    start = move_start(t, move.reference[:n])
    du = move.torque[:n] - rest.torque[:n]
    dx = move.state[:n, 0] - rest.state[:n, 0]
    dth = move.state[:n, 2] - rest.state[:n, 2]
    out = m.initial_backward_torque(
        t, du, dx, dth, start=start, direction=d, threshold=REMARK1_THRESHOLD
    )
    raw = m.first_excursion(t, d * move.torque[:n], threshold=REMARK1_THRESHOLD, start=start)
    out.update(
        {
            "move_start": start,
            "direction": int(d),
            "torque_noise_rms": float(np.sqrt(np.mean(rest.torque[:n] ** 2))),
            "raw_first_sign": 0 if raw is None else int(raw["sign"]),
        }
    )
    return out


def remark1_evaluate(
    profile: str = "nominal", *, seed: int | None = None, accuracy=None, hardware=None
) -> tuple[dict, str, float | None]:
    """Remark 1 on the moves of :data:`REMARK1_RUNS` under a profile: the metrics of
    :func:`remark1_metrics` keyed ``RUN_NAME`` (e.g. ``fig15_backward_duration``), the status
    ("fell" if a move fell within :data:`REMARK1_HORIZON`) and None.  ``seed``, ``accuracy`` and
    ``hardware`` (a config replacing the profile's, e.g. with one effect off) go to every run."""
    metrics: dict = {}
    status = "completed"
    config = profile if hardware is None else hardware
    for run in REMARK1_RUNS:
        s = scenario_for(run, profile)
        s = dataclasses.replace(s, duration=min(s.duration, REMARK1_HORIZON))
        move = simulate(s, hardware=config, seed=seed, accuracy=accuracy)
        rest = simulate(rest_twin(s), hardware=config, seed=seed, accuracy=accuracy)
        if move.status != "completed":
            status = move.status
        metrics.update({f"{run}_{k}": v for k, v in remark1_metrics(move, rest).items()})
        metrics[f"{run}_status"] = move.status
    return metrics, status, None


def _remark1_checks(run: str) -> tuple:
    """Remark 1 on one move: the first torque backward, then the wheel backward and the pendulum
    rightward (1 µm and 1 µrad: beyond rounding, so that none at all is a miss)."""
    ms = f"{1e3 * REMARK1_THRESHOLD:g} mN·m"
    return (
        _below(
            f"{run}: the torque's first excursion beyond ±{ms} is backward, u < -{ms} "
            f"({run}_first_extreme)",
            _metric(f"{run}_first_extreme"),
            -REMARK1_THRESHOLD,
            1e-3,
        ),
        _above(
            f"{run}: the wheel moves backward first ({run}_backward_travel > 1 µm)",
            _metric(f"{run}_backward_travel"),
            1e-6,
            1e-4,
        ),
        _above(
            f"{run}: the pendulum tilts rightward meanwhile ({run}_tilt_peak > 1 µrad)",
            _metric(f"{run}_tilt_peak"),
            1e-6,
            1e-3,
        ),
    )


EXPERIMENTS = {
    e.name: e
    for e in [
        Experiment(
            "fig7",
            "smooth, fast regulation from theta0 = 0.3 rad, no steady-state error (simulation)",
            (
                NO_FALL,
                _below(
                    f"|x| < {_BAND} from t <= 3 s on (settling_time)",
                    _SETTLING,
                    3.0,
                    3.0,
                    inclusive=True,
                ),
                _below("|steady-state x| < 1 mm", _SSE, 1e-3, 1e-3),
            ),
        ),
        Experiment(
            "fig8",
            "FLC balances near the origin; after a push (~0.15 m) back at the origin within 3 s",
            (
                NO_FALL,
                _upright_before_push(),
                _recovers_within(
                    3.5,
                    f"back within {_BAND} of the origin <= 3.5 s after the push (recovery_time)",
                ),
            ),
        ),
        Experiment(
            "fig9",
            "linear k = [-10, -0.5, -35, -1.5] becomes unstable within 10 s",
            (_falls_by(12.0, "falls (|theta| > fall angle) by t = 12 s"),),
        ),
        Experiment(
            "fig10",
            "linear 2k stable until the disturbance at 20 s, then unstable",
            (
                _upright_before_push("|theta| < 0.1 rad before the push at 20 s"),
                _falls_after(20.0, "falls after the push"),
            ),
        ),
        Experiment(
            "fig11",
            "FTPC of ref. [4]: pendulum balanced, but a steady-state wheel-position error remains",
            (
                NO_FALL,
                _upright_before_push(),
                _above(
                    f"|steady-state x error| > {_BAND}",
                    _metric("steady_state_error", 0.0, magnitude=True),
                    m.SETTLE_BAND_X,
                    m.SETTLE_BAND_X,
                ),
            ),
        ),
        Experiment(
            "fig11_delta0",
            "(variant, not in the paper) FTPC without its zero region: no steady-state error",
            (NO_FALL, _below("|steady-state x error| < 1 cm", _SSE, 0.01, 0.01)),
        ),
        Experiment(
            "fig12",
            "coupled SMC of refs. [12]-[13]: recovers from the push at 6 s, oscillatory x, settles "
            "~30 s",
            (
                NO_FALL,
                _between(
                    f"settled within {_BAND} at 20-35 s (settling_time)", _SETTLING, 20.0, 35.0
                ),
                # a count: > 1.5 is >= 2, and a pass by the least count gets a positive margin
                _above(
                    "x oscillates: >= 2 zero crossings (5 mm hysteresis)",
                    _metric("zero_crossings_x", 0),
                    1.5,
                    2.0,
                ),
            ),
        ),
        Experiment(
            "fig12_lqr_surface",
            "(variant, not in the paper) the SMC with the LQR surface settles fast",
            (
                NO_FALL,
                _recovers_within(5.0, f"back within {_BAND} <= 5 s after the push (recovery_time)"),
            ),
        ),
        Experiment(
            "fig13",
            "FLC on the 4.3 deg slope stays near the origin, theta ~ 0.1 rad, mean u > 0",
            (
                NO_FALL,
                _between(
                    "mean theta over the last 10 s in [0.07, 0.11] rad", _MEAN_TILT, 0.07, 0.11
                ),
                _above("mean u over the last 10 s > 0", _metric("mean_u_last_10s"), 0.0, 0.1),
                _below("|x| < 0.2 m throughout", _metric("max_abs_x"), 0.2, 0.2),
            ),
        ),
        Experiment(
            "eq13",
            "(13): without tau_s (theta_r = theta_e) the FLC holds the slope with a steady wheel "
            "error e1,s != 0, u_flc,s = tau_s",
            (
                NO_FALL,
                _below(
                    f"|measured e1,s - (13)'s e1,s| <= {100 * EQ13_TOLERANCE:g} % of (13)'s "
                    f"(mean x - x_r over the last {EQ13_WINDOW:g} s; eq13_relative_error)",
                    _metric("eq13_relative_error"),
                    EQ13_TOLERANCE,
                    EQ13_TOLERANCE,
                    inclusive=True,
                ),
            ),
            measure=eq13_metrics,
        ),
        Experiment(
            "remark1",
            "Remark 1: to move forward (x_d > 0) a negative torque is applied at first, which "
            "moves the wheels backward and tilts the pendulum rightward (non-minimum phase)",
            tuple(c for run in REMARK1_RUNS for c in _remark1_checks(run)),
            evaluate=remark1_evaluate,
        ),
        Experiment(
            "fig15",
            "reference (3)-(4): reaches x_d = 1.5 m at 16.5 s, with backward motion on the way",
            (
                NO_FALL,
                _reaches_between(15.0, 18.0),
                _settled_by(20.0),
                _above("backward motion > 5 mm", _metric("backward_motion"), 0.005, 0.01),
            ),
        ),
        Experiment(
            "fig16",
            "modified reference (15): reaches x_d at 13 s, no backward motion, smoother",
            (
                NO_FALL,
                _reaches_between(11.5, 14.5),
                _settled_by(20.0),
                _below(
                    "backward motion after 2 s < 5 mm",
                    _metric("backward_motion_after_2s"),
                    0.005,
                    0.005,
                ),
            ),
        ),
        Experiment(
            "fig17",
            "2.45 deg slope with (15): reaches x_d at 10 s, no steady-state error, theta ~ 0.05 "
            "rad",
            (
                NO_FALL,
                _reaches_between(8.5, 11.5),
                _below("|steady-state error| < 1 cm", _SSE, 0.01, 0.01),
                _between("mean theta of the last 10 s in [0.03, 0.07] rad", _MEAN_TILT, 0.03, 0.07),
            ),
        ),
        Experiment(
            "fig18",
            "equivalent gains of the FLC: |k_i| falls as |e_i| grows (high gain near 0, lower far "
            "away)",
            (
                _flag("monotone_decreasing", "|k_i(e)| strictly decreasing in |e| on (0, 1.5 m_i]"),
                _flag("origin_is_2k", "k_i(0) = 2 k_i"),
                _flag("edge_is_k", "k_i(m_i) = k_i"),
            ),
        ),
    ]
}


def experiment_metrics(name: str, scenario: Scenario, result: SimulationResult) -> dict:
    """The metrics experiment ``name`` is judged on: the run's standard metrics and, for an
    experiment with a ``measure`` (eq13), its own."""
    exp = EXPERIMENTS[name]
    if exp.measure is None:
        return result.metrics
    return {**result.metrics, **exp.measure(scenario, result)}


def judge(name: str, metrics: dict, status: str, fell_at: float | None) -> bool:
    """Whether a run agrees with the paper's reported outcome for experiment ``name``."""
    return not EXPERIMENTS[name].failed_checks(metrics, status, fell_at)


def margin(name: str, metrics: dict, status: str, fell_at: float | None, duration: float) -> float:
    """How well a run agrees with experiment ``name``: the smallest signed, normalized margin of its
    checks, in [-1, 1] (> 0: every check passes, with that much room; < 0: the worst check misses by
    that much); ``duration`` is the scenario's [s].  Its sign is :func:`judge`'s verdict."""
    return EXPERIMENTS[name].margin(metrics, status, fell_at, duration)


def equivalent_gain_study(
    scenario: Scenario, num: int = 301, extent: float = 1.5
) -> tuple[dict, dict]:
    """Fig. 18: the equivalent gains k_i(e_i) of the scenario's FLC, computed from the rule base.

    Returns (arrays, metrics): arrays {"errors": (4, num), "gains": (4, num), "fixed_gains": (4,)}.
    """
    c = scenario.controller
    if not isinstance(c, Fuzzy):
        raise ValueError(f"scenario '{scenario.name}': Fig. 18 needs a !Fuzzy controller")
    rb = fuzzy_rule_base(c)
    k = np.asarray(c.gains, dtype=float)
    errors = np.zeros((4, num))
    gains = np.zeros((4, num))
    monotone, origin, edge = True, True, True
    at_range = []
    for j in range(4):
        e = np.linspace(0.0, extent * rb.ranges[j], num)
        g = np.asarray(rb.equivalent_gains(e, j), dtype=float)
        errors[j], gains[j] = e, g
        at_range.append(float(rb.equivalent_gains(np.array([rb.ranges[j]]), j)[0]))
        tol = 1e-6 * max(1.0, abs(k[j]))
        monotone &= bool(np.all(np.diff(np.abs(g[1:])) < 0))
        origin &= bool(abs(g[0] - 2 * k[j]) < tol)
        edge &= bool(abs(at_range[-1] - k[j]) < tol)
    metrics = {
        "monotone_decreasing": monotone,
        "origin_is_2k": origin,
        "edge_is_k": edge,
        "gain_at_origin": gains[:, 0].tolist(),
        "gain_at_range": at_range,
        "fixed_gains": k.tolist(),
    }
    return {"errors": errors, "gains": gains, "fixed_gains": k}, metrics
