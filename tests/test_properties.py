"""Property-based checks of the reliability contract (hypothesis).

- Any value in any of a scenario's fields (numbers including nan, inf, huge and negative ones,
  strings, lists, null, booleans) ends either in a :class:`~twmr_drake.errors.TwmrError` with one
  line, or in a completed or fallen run whose series hold no NaN, in bounded time.
- Any text given to a numeric command option is either refused (exit status 2, one line naming
  the option) or parsed to a value inside the option's documented bounds (docs/limits.md).
- Any LQR design input either raises DesignError or gives a design whose loop is stable.
"""

import contextlib
import io
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from twmr_drake import design_lqr
from twmr_drake.analysis.pool import MAX_WORKERS
from twmr_drake.analysis.sweeps import MAX_SAMPLES
from twmr_drake.cli import args as cli
from twmr_drake.cli.app import build_parser
from twmr_drake.control.design import MAX_TIME_CONSTANT
from twmr_drake.errors import DesignError, TwmrError
from twmr_drake.scenarios import MAX_DURATION, MAX_SEED, load_scenario_text
from twmr_drake.sim.runner import simulate

#: A short run (the property is about the checks, not the dynamics), with a push.
BASE = {
    "name": "prop",
    "duration": 0.3,
    "initial_state": [0.0, 0.0, 0.05, 0.0],
    "push": {"start": 0.1, "force": 5.0, "duration": 0.05},
    "seed": 0,
}

#: Field paths into the scenario mapping: a top-level key, a nested key, or a list index.
FIELDS = [
    ("duration",),
    ("slope_deg",),
    ("controller_period",),
    ("torque_limit",),
    ("fall_angle_deg",),
    ("pendulum_reference",),
    ("feedforward_torque",),
    ("seed",),
    ("computation_delay",),
    ("initial_state",),
    ("initial_state", 0),
    ("initial_state", 1),
    ("initial_state", 2),
    ("initial_state", 3),
    ("push", "start"),
    ("push", "force"),
    ("push", "duration"),
    ("push", "window"),
    ("plant", "params", "wheel_mass"),
    ("plant", "params", "com_distance"),
    ("plant", "drive_resistance", "viscous"),
    ("reference", "position"),
]

BAD_VALUES = st.sampled_from(
    [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e12, -1.0, 0.0, "abc", "", None, True, [1, 2]]
    + [{"a": 1}, [0.0, 0.0, 0.0, 0.0, 0.0], 1.7, -5, 2**40]
)
VALUES = st.one_of(
    BAD_VALUES,
    st.floats(min_value=-2.0, max_value=2.0),
    st.integers(min_value=-3, max_value=100),
    st.text(max_size=5),
)


def _with(path, value) -> dict:
    data = yaml.safe_load(yaml.safe_dump(BASE))
    node = data
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    if path[0] == "reference":
        data["reference"] = {"position": value}
    return data


def _text(data) -> str:
    text = yaml.safe_dump(data)
    if "reference" in data:  # a reference is chosen by its YAML tag
        text = text.replace("reference:", "reference: !Regulation", 1)
    return text


@settings(
    max_examples=60, deadline=10_000, suppress_health_check=[HealthCheck.too_slow], database=None
)
@given(path=st.sampled_from(FIELDS), value=VALUES)
def test_any_scenario_field_value_ends_cleanly(path, value):
    try:
        scenario = load_scenario_text(_text(_with(path, value)))
        result = simulate(scenario, compute_metrics=False)
    except TwmrError as err:
        assert len(str(err).splitlines()) == 1
        return
    assert result.status in ("completed", "fell")
    for series in (result.state, result.torque, result.measured, result.reference):
        assert not np.isnan(series).any()


#: (command, option, the bounds an accepted value must lie in).
NUMERIC_OPTIONS = [
    ("design", "--period", (-math.inf, math.inf)),
    ("roa-map", "--grid", (2, cli.MAX_GRID)),
    ("roa-map", "--duration", (0.0, MAX_DURATION)),
    ("roa-map", "--samples", (0, cli.MAX_MAP_SAMPLES)),
    ("roa-map", "--seed", (0, MAX_SEED)),
    ("roa-map", "--workers", (1, MAX_WORKERS)),
    ("sweep", "--samples", (1, MAX_SAMPLES)),
    ("sweep", "--seed", (0, MAX_SEED)),
    ("bench", "--repeats", (1, cli.MAX_REPEATS)),
    ("bench", "--samples", (1, cli.MAX_BENCH_SAMPLES)),
    ("roa", "--samples", (2, cli.MAX_CHECK_SAMPLES)),
    ("calibrate", "--budget", (1, cli.MAX_BUDGET)),
    ("calibrate", "--verdict-seeds", (0, cli.MAX_SEEDS)),
    ("reproduce", "--seeds", (1, cli.MAX_SEEDS)),
    ("animate", "--fps", (0.0, 240.0)),
]
_REQUIRED = {"roa": ["--controller", "lqr"], "roa-map": ["--controller", "lqr"], "animate": ["x"]}

NUMBER_TEXT = st.one_of(
    st.sampled_from(["0", "-1", "nan", "inf", "-inf", "1e12", "1e308", "abc", "", "1.7", "0x10"]),
    st.integers(min_value=-(2**40), max_value=2**40).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=6),
)


@settings(max_examples=150, deadline=2_000, database=None)
@given(option=st.sampled_from(NUMERIC_OPTIONS), text=NUMBER_TEXT)
def test_numeric_options_are_refused_or_inside_their_bounds(option, text):
    command, flag, (low, high) = option
    parser = build_parser()
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            args = parser.parse_args([command, *_REQUIRED.get(command, []), f"{flag}={text}"])
        except SystemExit as exc:
            assert exc.code == 2
            lines = err.getvalue().strip().splitlines()
            assert len(lines) == 1 and flag in lines[0]
            return
    value = getattr(args, flag.lstrip("-").replace("-", "_"))
    assert math.isfinite(value) and low <= value <= high


@settings(max_examples=60, deadline=5_000, database=None)
@given(
    q=st.lists(
        st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 1e-6])),
        min_size=4,
        max_size=4,
    ),
    r=st.floats(allow_nan=True, allow_infinity=True),
    period=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True), st.floats(min_value=1e-4, max_value=0.2)
    ),
    discrete=st.booleans(),
)
def test_any_design_input_raises_or_is_stable(q, r, period, discrete):
    try:
        d = design_lqr(q=q, r=r, period=period, discrete=discrete)
    except DesignError as err:
        assert len(str(err).splitlines()) == 1
        return
    if discrete:
        assert np.max(np.abs(d.closed_loop_poles_zoh)) < math.exp(-d.period / MAX_TIME_CONSTANT)
    else:
        assert np.max(np.real(d.closed_loop_poles)) < -1.0 / MAX_TIME_CONSTANT


@pytest.mark.parametrize("text", ["1.7", "-1", "abc", str(MAX_SEED + 1)])
def test_seed_options_name_the_option(text):
    """Seeds are non-negative integers everywhere (the brief's 1.7, -1 and "abc")."""
    for command in (["sweep"], ["calibrate"], ["roa-map", "--controller", "lqr"]):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), pytest.raises(SystemExit):
            build_parser().parse_args([*command, "--seed", text])
        assert "--seed" in err.getvalue()
