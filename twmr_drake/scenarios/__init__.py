"""Typed experiment scenarios: dataclasses loaded from YAML with pydrake's ``yaml_load_typed``.

Every experiment of the paper is a YAML document shipped beside this file (``fig7.yaml``, …).  The
controller and the reference are chosen by YAML tag::

    controller: !Fuzzy {gains: [-10, -0.5, -35, -1.5], ranges: [0.5, 0.35, 0.5235987755982988, 0.2]}
    reference: !ModifiedTrajectory {setpoint: 1.5}

Unknown keys, wrong types and unknown tags fail in ``yaml_load_typed``; a controller or reference
without a tag is refused (pydrake would read it as the first variant); values that parse but make no
sense (a non-positive period, a push outside the run, contradictory settings) fail in
:func:`validate_scenario`.  Both raise :class:`ScenarioError` naming the file and the field.
"""

import dataclasses
import functools
import math
import re
import types
import typing
from dataclasses import dataclass, field
from importlib import resources

import yaml
from pydrake.common.yaml import yaml_dump_typed

from twmr_drake.control.configs import Ftpc, Fuzzy, Linear, Smc
from twmr_drake.control.design import MAX_PERIOD, MIN_PERIOD
from twmr_drake.control.references import TrajectoryParams
from twmr_drake.errors import ScenarioError
from twmr_drake.model.dynamics import check_slope
from twmr_drake.model.paper import CONTROLLER_PERIOD
from twmr_drake.model.params import ResistanceModel, TwmrParams
from twmr_drake.model.typed_yaml import load_typed

__all__ = [
    "MAX_DURATION",
    "MAX_SEED",
    "MAX_INITIAL_STATE",
    "MAX_PUSH_FORCE",
    "MIN_PUSH_TIME",
    "MAX_PLANT_VALUE",
    "MIN_PLANT_VALUE",
    "MAX_PUSH_DISPLACEMENT",
    "check_seed",
    "Linear",
    "Fuzzy",
    "Ftpc",
    "Smc",
    "Regulation",
    "Trajectory",
    "ModifiedTrajectory",
    "Push",
    "PushResolution",
    "PlantConfig",
    "Scenario",
    "load_scenario",
    "load_scenario_text",
    "dump_scenario",
    "validate_scenario",
    "builtin_scenario_names",
    "builtin_scenario",
]


# ----------------------------------------------------------------------------- references
@dataclass
class Regulation:
    """A constant reference [x_r, 0, θ_r, 0] (YAML tag ``!Regulation``)."""

    position: float = 0.0  # x_r [m]


@dataclass
class Trajectory(TrajectoryParams):
    """The planned reference (3)–(4) (YAML tag ``!Trajectory``); fields as TrajectoryParams."""


@dataclass
class ModifiedTrajectory(TrajectoryParams):
    """The modified reference (15) (YAML tag ``!ModifiedTrajectory``); fields as
    TrajectoryParams."""


# ----------------------------------------------------------------------------- the rest
@dataclass
class PushResolution:
    """How a push given by its effect was turned into a force (a record, not an input).

    ``make_closed_loop`` fills it in (``twmr_drake.sim.push``); the effective scenario YAML carries
    it beside the resolved ``force``, so the file both runs that force again and says what it was
    solved for.
    """

    displacement: float = 0.0  # the requested push displacement [m]
    achieved: float = 0.0  # the push displacement the resolved force gave in the solver [m]
    tolerance: float = 0.0  # |achieved − displacement| allowed [m]
    profile: str = "nominal"  # the model profile it was solved under ("custom": a config object)
    seed: int = 0  # the sensor-noise seed it was solved with
    trials: int = 0  # simulated trials (one window of ``Push.window`` each)
    note: str = ""  # e.g. why no force was solved (a fall before the push)


@dataclass
class Push:
    """A horizontal force pulse at the body's COM, given by its force or by its effect.

    Give either ``force`` [N] or ``displacement`` [m], not both.  The *push displacement* is the
    largest wheel travel the push causes, measured from the push start:
    ``max |x(t) − x(start)|`` over the samples with ``start <= t <= start + window`` (and not after
    the run's end), x the true wheel position [m] (``twmr_drake.sim.metrics.push_displacement``;
    every run with a push reports it as the metric ``push_displacement``).  A ``displacement`` push
    is rightward: before the loop is built, its force is solved by bisection for that displacement
    under the profile and the noise seed being run (``twmr_drake.sim.push``), and ``force`` and
    ``resolved`` are filled in.
    """

    start: float = 15.0  # [s]
    force: float | None = None  # [N], rightward positive; or give displacement
    duration: float = 0.1  # [s]
    displacement: float | None = None  # target push displacement [m], > 0 (see above)
    window: float = 3.0  # [s] after the start over which the push displacement is measured
    resolved: PushResolution | None = None  # filled in when a displacement is solved to a force


@dataclass
class PlantConfig:
    """The plant model: rigid-body parameters and resistances."""

    params: TwmrParams = field(default_factory=TwmrParams)
    drive_resistance: ResistanceModel = field(default_factory=ResistanceModel)  # τ_r,m on ẋ/r − θ̇
    rolling_resistance: ResistanceModel = field(default_factory=ResistanceModel)  # τ_r,w on ẋ/r


@dataclass
class Scenario:
    """One closed-loop experiment."""

    name: str = "scenario"
    description: str = ""
    duration: float = 10.0  # simulated time [s]
    slope_deg: float = 0.0  # φ [deg], > 0 rising to the right
    initial_state: list[float] = field(
        default_factory=lambda: [0.0, 0.0, 0.0, 0.0]
    )  # [m, m/s, rad, rad/s]
    controller: Linear | Fuzzy | Ftpc | Smc = field(default_factory=Linear)
    reference: Regulation | Trajectory | ModifiedTrajectory = field(default_factory=Regulation)
    pendulum_reference: float | None = None  # θ_r [rad]; None: θ_e of the slope, (11)
    feedforward_torque: float | None = None  # τ_s [N·m]; None: (12) for the slope
    push: Push | None = None
    controller_period: float = CONTROLLER_PERIOD  # [s], 100 Hz
    torque_limit: float | None = None  # |u| ≤ limit [N·m]; None: unlimited
    computation_delay: bool = False  # apply each command one sample late
    fall_angle_deg: float = 80.0  # |θ| beyond this [deg] counts as fallen and stops the run
    plant: PlantConfig = field(default_factory=PlantConfig)
    seed: int = 0  # sensor-noise seed (hardware profiles): the same seed gives identical runs

    @property
    def slope(self) -> float:
        """φ [rad]."""
        return math.radians(self.slope_deg)


# ----------------------------------------------------------------------------- bounds
#: The longest simulated run [s] (the paper's longest experiment is 40 s): a run's memory and time
#: grow with it (loggers at 100 Hz), so it is bounded.
MAX_DURATION = 600.0

#: Seeds (a scenario's ``seed``, and every seed option of the commands) are integers in
#: [0, MAX_SEED]: NumPy and Drake take them as unsigned 32-bit words.
MAX_SEED = 2**32 - 1

#: |initial_state| bounds [m, m/s, rad, rad/s] (θ's own bound is ``fall_angle_deg``).  A state
#: beyond them is not a balancing experiment: a rate of 10¹² rad/s only makes the integrator grind.
MAX_INITIAL_STATE = (100.0, 10.0, math.pi, 50.0)

#: Each plant parameter (TwmrParams, SI) and resistance coefficient of a scenario is at most this
#: (and each nonzero parameter at least MIN_PLANT_VALUE): outside, the model's constants overflow
#: or its mass matrix is singular to round-off.
MAX_PLANT_VALUE = 1.0e6
MIN_PLANT_VALUE = 1.0e-6

#: |push.force| [N] (the paper's pushes are 10 N) and push.displacement [m] bounds.
MAX_PUSH_FORCE = 1.0e4

#: The finest push timing [s]: push.start is 0 or at least this, push.duration at least this (the
#: push is a zero-order-hold trajectory whose breaks must be distinct in floating point).
MIN_PUSH_TIME = 1.0e-6
MAX_PUSH_DISPLACEMENT = 10.0


def check_seed(seed, name: str = "seed", error: type[ValueError] = ScenarioError) -> int:
    """``seed`` if it is an integer in [0, MAX_SEED] (not a bool, not a float such as 1.7), else
    ``error`` naming ``name``."""
    ok = isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed <= MAX_SEED
    if not ok:
        raise error(f"{name} must be an integer in [0, {MAX_SEED}], got {seed!r}")
    return int(seed)


# ----------------------------------------------------------------------------- validation
def _require(cond: bool, where: str, message: str):
    if not cond:
        raise ScenarioError(f"{where}: {message}")


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _numbers(values, n: int, ok=lambda v: True) -> bool:
    """``values`` are ``n`` finite numbers, each ``ok``."""
    if not isinstance(values, (list, tuple)):
        return False
    return len(values) == n and all(_finite(v) and ok(v) for v in values)


def _type_name(t) -> str:
    return " or ".join(
        "null" if a is type(None) else getattr(a, "__name__", str(a))
        for a in (typing.get_args(t) or (t,))
    )


def _check_value(value, hint, path: str, w: str) -> None:
    """A value of a scenario built in Python (not from YAML) has its field's type: a finite
    number for a float, an integer for an int, a list of them, a config of the allowed classes."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None:
            _require(type(None) in args, w, f"{path} must not be null")
            return
        options = [a for a in args if a is not type(None)]
        if all(dataclasses.is_dataclass(a) for a in options):
            _require(
                isinstance(value, tuple(options)),
                w,
                f"{path} must be {_type_name(hint)}, got {type(value).__name__}",
            )
            return _check_value(value, type(value), path, w)
        if len(options) == 1:
            return _check_value(value, options[0], path, w)
        return
    if dataclasses.is_dataclass(hint):
        _require(
            isinstance(value, hint),
            w,
            f"{path} must be {hint.__name__}, got {type(value).__name__}",
        )
        hints = typing.get_type_hints(hint)
        for f in dataclasses.fields(hint):
            _check_value(getattr(value, f.name), hints[f.name], f"{path}.{f.name}".lstrip("."), w)
        return
    if origin is list:
        _require(isinstance(value, (list, tuple)), w, f"{path} must be a list, got {value!r}"[:200])
        (item,) = typing.get_args(hint)
        for i, v in enumerate(value):
            _check_value(v, item, f"{path}[{i}]", w)
        return
    if hint is float:
        _require(_finite(value), w, f"{path} must be a finite number, got {value!r}"[:200])
    elif hint is int:
        _require(
            isinstance(value, int) and not isinstance(value, bool),
            w,
            f"{path} must be an integer, got {value!r}"[:200],
        )
    elif hint is bool:
        _require(isinstance(value, bool), w, f"{path} must be true or false, got {value!r}"[:200])
    elif hint is str:
        _require(isinstance(value, str), w, f"{path} must be a string, got {value!r}"[:200])


def _check_gains(gains, where: str) -> None:
    _require(_numbers(gains, 4), where, f"controller.gains must be 4 finite numbers, got {gains!r}")


#: The controllers' fields with a fixed set of values.
_CHOICES = {
    Ftpc: {
        "zero_region_shape": ("deadband", "cut"),
        "inference": ("minmax", "product"),
        "balancing": ("linear", "pdc"),
    },
    Smc: {"surface": ("paper", "lqr")},
}


#: The scenario's own numbers, checked with their ranges in validate_scenario (the other fields are
#: checked for their types by _check_value first).
_OWN_CHECKS = (
    "duration",
    "slope_deg",
    "initial_state",
    "pendulum_reference",
    "feedforward_torque",
    "controller_period",
    "torque_limit",
    "fall_angle_deg",
    "seed",
)


def validate_scenario(scenario: Scenario, where: str = "scenario") -> Scenario:
    """Check values that parse but make no sense; raise ScenarioError naming the field."""
    if not isinstance(scenario, Scenario):
        raise ScenarioError(f"{where}: must be a Scenario, got {type(scenario).__name__}")
    s = scenario
    w = f"{where} '{s.name}'"
    hints = typing.get_type_hints(Scenario)
    for f in dataclasses.fields(Scenario):
        if f.name not in _OWN_CHECKS:
            _check_value(getattr(s, f.name), hints[f.name], f.name, w)
    v = s.duration
    _require(
        _finite(v) and 0 < v <= MAX_DURATION,
        w,
        f"duration must be in (0, {MAX_DURATION:g}] s, got {v!r}",
    )
    v = s.controller_period
    _require(
        _finite(v) and MIN_PERIOD <= v <= MAX_PERIOD,
        w,
        f"controller_period must be in [{MIN_PERIOD:g}, {MAX_PERIOD:g}] s, got {v!r}",
    )
    try:
        check_seed(s.seed)
    except ScenarioError as err:
        raise ScenarioError(f"{w}: {err}") from None
    _require(
        s.controller_period <= s.duration,
        w,
        f"controller_period {s.controller_period} is longer than the duration {s.duration}",
    )
    _require(
        _numbers(s.initial_state, 4),
        w,
        "initial_state must be 4 finite numbers [x, xdot, theta, thetadot], got "
        f"{s.initial_state!r}",
    )
    for i, (value, bound) in enumerate(zip(s.initial_state, MAX_INITIAL_STATE)):
        _require(
            abs(value) <= bound,
            w,
            f"initial_state[{i}] must be in [-{bound:g}, {bound:g}] [m, m/s, rad, rad/s], got "
            f"{value!r}",
        )
    _require(
        _finite(s.fall_angle_deg) and 0 < s.fall_angle_deg <= 180,
        w,
        f"fall_angle_deg must be in (0, 180], got {s.fall_angle_deg!r}",
    )
    _require(
        abs(math.degrees(s.initial_state[2])) < s.fall_angle_deg,
        w,
        f"initial_state theta = {s.initial_state[2]} rad is already beyond fall_angle_deg = "
        f"{s.fall_angle_deg}",
    )
    _require(_finite(s.slope_deg), w, f"slope_deg must be finite, got {s.slope_deg!r}")
    if s.torque_limit is not None:
        _require(
            _finite(s.torque_limit) and s.torque_limit > 0,
            w,
            f"torque_limit must be positive or null, got {s.torque_limit!r}",
        )
    for name in ("pendulum_reference", "feedforward_torque"):
        v = getattr(s, name)
        _require(v is None or _finite(v), w, f"{name} must be finite or null, got {v!r}")
    try:
        s.plant.params.validate()
        s.plant.drive_resistance.validate()
        s.plant.rolling_resistance.validate()
    except ValueError as err:
        raise ScenarioError(f"{w}: {err}") from None
    for part in ("params", "drive_resistance", "rolling_resistance"):
        for f in dataclasses.fields(getattr(s.plant, part)):
            v = getattr(getattr(s.plant, part), f.name)
            low = MIN_PLANT_VALUE if part == "params" and v != 0 else 0.0
            _require(
                low <= abs(v) <= MAX_PLANT_VALUE,
                w,
                f"plant.{part}.{f.name} must be in [{low:g}, {MAX_PLANT_VALUE:g}] (SI), got {v!r}",
            )
    try:
        check_slope(s.plant.params, s.slope)
    except ValueError as err:
        raise ScenarioError(f"{w}: {err}") from None
    c = s.controller
    if isinstance(c, Linear):
        if c.gains is not None:
            _check_gains(c.gains, w)
        _require(
            _numbers(c.q, 4, lambda v: v >= 0),
            w,
            f"controller.q must be 4 non-negative numbers, got {c.q!r}",
        )
        _require(_finite(c.r) and c.r > 0, w, f"controller.r must be positive, got {c.r!r}")
    elif isinstance(c, Fuzzy):
        _require(
            _numbers(c.ranges, 4, lambda v: v > 0),
            w,
            f"controller.ranges must be 4 positive numbers, got {c.ranges!r}",
        )
        _check_gains(c.gains, w)
        if c.output_parameters is not None:
            _require(
                _numbers(c.output_parameters, 8),
                w,
                "controller.output_parameters must be 8 finite numbers, got "
                f"{c.output_parameters!r}",
            )
        if c.rule_outputs is not None:
            _require(
                _numbers(c.rule_outputs, 16),
                w,
                f"controller.rule_outputs must be 16 finite numbers, got {c.rule_outputs!r}",
            )
    elif isinstance(c, Ftpc):
        for name in ("position_range", "velocity_range", "max_lean"):
            _require(
                _finite(getattr(c, name)) and getattr(c, name) > 0,
                w,
                f"controller.{name} must be positive, got {getattr(c, name)!r}",
            )
        _require(
            _finite(c.zero_region) and c.zero_region >= 0,
            w,
            f"controller.zero_region must be >= 0, got {c.zero_region!r}",
        )
    for name, options in _CHOICES.get(type(c), {}).items():
        v = getattr(c, name)
        allowed = " or ".join(map(repr, options))
        _require(v in options, w, f"controller.{name} must be {allowed}, got {v!r}")
    r = s.reference
    if isinstance(r, TrajectoryParams):
        try:
            r.validate()
        except ValueError as err:
            raise ScenarioError(f"{w}: reference: {err}") from None
        _require(
            abs(r.period - s.controller_period) < 1e-12,
            w,
            f"reference.period {r.period} differs from controller_period {s.controller_period}: "
            "the reference and the controller must sample together",
        )
    else:
        _require(_finite(r.position), w, f"reference.position must be finite, got {r.position!r}")
    if s.push is not None:
        p = s.push
        _require(
            _finite(p.start) and (p.start == 0 or p.start >= MIN_PUSH_TIME),
            w,
            f"push.start must be >= 0 (0 or at least {MIN_PUSH_TIME:g} s), got {p.start!r}",
        )
        _require(
            _finite(p.duration) and p.duration >= MIN_PUSH_TIME,
            w,
            f"push.duration must be positive (at least {MIN_PUSH_TIME:g} s), got {p.duration!r}",
        )
        _require(
            p.start + p.duration <= s.duration,
            w,
            f"push from {p.start} s for {p.duration} s ends after the run's duration {s.duration} "
            "s",
        )
        _require(
            _finite(p.window) and p.duration <= p.window <= MAX_DURATION,
            w,
            f"push.window must be at least push.duration ({p.duration} s) and at most "
            f"{MAX_DURATION:g} s, got {p.window!r}",
        )
        _validate_push_size(p, w)
    return s


def _validate_push_size(p: Push, w: str) -> None:
    """Exactly one of push.force and push.displacement; a resolution record only with a force."""
    _require(
        not (p.force is not None and p.displacement is not None),
        w,
        f"push.force ({p.force!r} N) and push.displacement ({p.displacement!r} m) are both given: "
        "give one (a displacement is solved for its force)",
    )
    _require(
        p.force is not None or p.displacement is not None,
        w,
        "push needs push.force [N] or push.displacement [m]",
    )
    if p.force is not None:
        _require(
            _finite(p.force) and abs(p.force) <= MAX_PUSH_FORCE,
            w,
            f"push.force must be in [-{MAX_PUSH_FORCE:g}, {MAX_PUSH_FORCE:g}] N, got {p.force!r}",
        )
    else:
        _require(
            _finite(p.displacement) and 0 < p.displacement <= MAX_PUSH_DISPLACEMENT,
            w,
            "push.displacement must be a positive number of metres, got "
            f"{p.displacement!r} (at most {MAX_PUSH_DISPLACEMENT:g})",
        )
        _require(
            p.resolved is None,
            w,
            "push.resolved records a solved force: it goes with push.force, not push.displacement",
        )


# ----------------------------------------------------------------------------- loading
_TAGGED_FIELDS = {
    "controller": "!Linear, !Fuzzy, !Ftpc or !Smc",
    "reference": "!Regulation, !Trajectory or !ModifiedTrajectory",
}


def _check_tags(text: str, child_name: str | None, src: str) -> None:
    """An untagged controller/reference mapping would silently become the first variant: refuse
    it."""

    try:
        node = yaml.compose(text)
    except yaml.YAMLError:
        return  # load_typed reports it, in one line with its place
    if child_name is not None and isinstance(node, yaml.MappingNode):
        node = next((v for k, v in node.value if k.value == child_name), node)
    if not isinstance(node, yaml.MappingNode):
        return
    for key, value in node.value:
        if (
            key.value in _TAGGED_FIELDS
            and isinstance(value, yaml.MappingNode)
            and not value.tag.startswith("!")
        ):
            raise ScenarioError(
                f"cannot load scenario {src}: '{key.value}' needs a YAML tag "
                f"({_TAGGED_FIELDS[key.value]}), e.g. {key.value}: "
                f"!{'Fuzzy' if key.value == 'controller' else 'Regulation'} {{...}}"
            )


def _hint(message: str) -> str:
    if "unknown to the schema" not in message:
        return ""
    return (
        f" (controller and reference are chosen by YAML tag: {_TAGGED_FIELDS['controller']}, and "
        f"{_TAGGED_FIELDS['reference']}; an untagged mapping is read as the first, "
        "!Linear / !Regulation)"
    )


@functools.cache
def _tag_check(child_name: str | None):
    """The text check of a scenario under ``child_name``: one function per name, so that
    load_typed recognises a text it has checked before."""
    return lambda text, source: _check_tags(text, child_name, source)


def _load(child_name: str | None = None, **kwargs) -> Scenario:
    return load_typed(
        Scenario,
        what="scenario",
        error=ScenarioError,
        child_name=child_name,
        check_text=_tag_check(child_name),
        hint=_hint,
        **kwargs,
    )


def load_scenario(path, *, name: str | None = None) -> Scenario:
    """Load and validate a scenario file (a document, or ``name``: the key of one of several)."""
    return validate_scenario(_load(path=path, child_name=name), where=str(path))


def load_scenario_text(text: str) -> Scenario:
    """Load and validate a scenario from YAML text."""
    return validate_scenario(_load(text=text), where="scenario text")


def dump_scenario(scenario: Scenario) -> str:
    """The effective scenario as YAML (saved beside every result), with every variant tagged."""

    text = yaml_dump_typed(scenario)
    # yaml_dump_typed leaves the first variant of a Union untagged; loading requires the tag.
    for key in _TAGGED_FIELDS:
        tag = type(getattr(scenario, key)).__name__
        text = re.sub(
            rf"^{key}:(\s*)(\{{|$)",
            lambda mt, key=key, tag=tag: f"{key}: !{tag}{mt.group(1)}{mt.group(2)}",
            text,
            count=1,
            flags=re.M,
        )
    return text


def builtin_scenario_names() -> list[str]:
    """Names of the scenarios shipped in the package (the paper's experiments)."""
    files = resources.files(__name__)
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".yaml"))


def builtin_scenario(name: str) -> Scenario:
    """A shipped scenario by name, e.g. ``builtin_scenario("fig7")``."""
    names = builtin_scenario_names()
    if name not in names:
        raise ScenarioError(f"unknown scenario {name!r}; known: {', '.join(names)}")
    with resources.as_file(resources.files(__name__) / f"{name}.yaml") as path:
        return load_scenario(path)
