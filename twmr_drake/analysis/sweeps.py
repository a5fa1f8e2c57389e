"""Robustness sweeps: Monte Carlo over parameter errors × initial states, success rate per
controller.

A sweep is a YAML document (schema :class:`SweepConfig`, loaded with pydrake's ``yaml_load_typed``:
unknown keys and wrong types fail, and :func:`validate_config` names the field of a value that makes
no sense); the shipped default, with every field explained, is :data:`DEFAULT_CONFIG_PATH`
(``sweep_default.yml`` beside this module).

Sample i of a sweep is one joint draw of every parameter error and of an initial state; the *same*
draws are used for every controller (common random numbers: the controllers are compared on equal
terms).  Success = settled (:mod:`twmr_drake.analysis.batch`: upright, and inside the config's
``settle`` bands around the target for its final ``hold`` seconds; by default the bands of
:mod:`twmr_drake.sim.metrics`); the 95 % interval is Wilson's score interval
(:func:`wilson_interval`).

Randomness: samples are generated in blocks of ``block_size`` (a config value, not the worker
count); block b draws from ``numpy.random.default_rng(SeedSequence([seed, b]))`` — every field's
normal and uniform variates are always drawn, in a fixed order, whether or not the field varies — so
the numbers depend on (seed, sample index) only: never on the backend, the number of workers or the
order in which workers finish.

Execution: one task per (controller, block), run by a local ``ProcessPoolExecutor`` (``spawn``; the
default, 2 workers) or on a Dask cluster (``backend="dask"``: ``distributed.Client(scheduler)``, or
a ``LocalCluster`` of worker processes bound to 127.0.0.1 when no scheduler is given).  A task
receives the config as YAML text and returns numpy arrays; no Drake object crosses a process
boundary.

Models: ``nominal`` evaluates the paper's model (1)–(2) with
:class:`twmr_drake.analysis.batch.BatchLoop` (per-sample masses, inertias, l and drive friction
broadcast through the same equations; thousands of trajectories per second).  Backlash and sensor
biases exist only in the Drake hardware diagram: they need ``model: hardware``, which runs
:func:`twmr_drake.sim.runner.simulate` with the hardware profile per sample (its drive friction,
backlash width and biases replaced by the drawn values, its sensor noise seeded per sample) — tens
of trajectories per second at best.
"""

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from tqdm.auto import tqdm

from twmr_drake import files
from twmr_drake.analysis import batch
from twmr_drake.analysis.pool import process_map
from twmr_drake.control.registry import CONTROLLER_NAMES, SELECTABLE_CONTROLLER_NAMES
from twmr_drake.errors import HardwareConfigError, SweepConfigError
from twmr_drake.hardware.overlay import apply_overlay, overlay_value
from twmr_drake.hardware.system import load_profile
from twmr_drake.model.params import TwmrParams
from twmr_drake.model.serialize import json_text
from twmr_drake.model.typed_yaml import load_typed
from twmr_drake.scenarios import MAX_DURATION, MAX_SEED
from twmr_drake.sim.metrics import SETTLE_BAND_THETA, SETTLE_BAND_X, SETTLE_HOLD
from twmr_drake.sim.runner import simulate

__all__ = [
    "MAX_SAMPLES",
    "Distribution",
    "ParameterErrors",
    "InitialStates",
    "SettleConfig",
    "SweepConfig",
    "DEFAULT_CONFIG_PATH",
    "HARDWARE_FIELDS",
    "load_config",
    "load_config_text",
    "dump_config",
    "validate_config",
    "wilson_interval",
    "draw_block",
    "run_task",
    "run_sweep",
    "format_table",
    "write_sweep",
    "n_blocks",
]

#: Two-sided 95 % standard normal quantile.
Z95 = 1.959963984540054
#: The shipped default sweep.
#: The most Monte Carlo samples per controller a sweep runs (each sample's outcome is kept in
#: memory and in sweep.json, a few hundred bytes each).
MAX_SAMPLES = 100_000

DEFAULT_CONFIG_PATH = Path(__file__).resolve().parent / "sweep_default.yml"


# ------------------------------------------------------------------------------------------ schema
@dataclass
class Distribution:
    """The error distribution of one parameter.

    ``kind: normal`` draws nominal + s·N(0, 1) (s = ``spread``, a standard deviation); ``uniform``
    draws nominal + s·U(−1, 1) (s a half-width).  With ``relative: true`` (default) s =
    spread·|nominal| (spread a fraction: 0.1 = 10 %); with ``relative: false`` spread is in the
    parameter's own unit. ``nominal`` overrides the model's value (needed for a relative spread of a
    parameter whose model value is 0, e.g. the nominal model's drive friction).
    """

    kind: str = "normal"
    spread: float = 0.0
    relative: bool = True
    nominal: float | None = None


@dataclass
class ParameterErrors:
    """Which parameters vary (None: held at the model's value) and how; units of each field
    below."""

    wheel_mass: Distribution | None = None  # m_w [kg]
    pendulum_mass: Distribution | None = None  # m_p [kg]
    wheel_inertia: Distribution | None = None  # I_w [kg m^2]
    pendulum_inertia: Distribution | None = None  # I_p [kg m^2]
    com_distance: Distribution | None = None  # l [m]
    drive_viscous: Distribution | None = None  # viscous drive friction of tau_r,m [N m s/rad]
    drive_coulomb: Distribution | None = None  # Coulomb drive friction of tau_r,m [N m]
    backlash_width: Distribution | None = None  # gearbox play 2*beta [rad] (model: hardware)
    gyro_bias: Distribution | None = None  # rate-gyro null bias [deg/s] (model: hardware)
    accel_bias: Distribution | None = None  # forward accelerometer zero-g bias [g] (hardware)


#: ParameterErrors fields, in the fixed order of the random draws.
PARAMETER_FIELDS = tuple(f.name for f in dataclasses.fields(ParameterErrors))
#: Fields that exist only in the Drake hardware diagram (model: hardware).
HARDWARE_FIELDS = ("backlash_width", "gyro_bias", "accel_bias")
_FIXED = Distribution()  # spread 0: a field that does not vary
_POSITIVE = ("wheel_mass", "pendulum_mass", "wheel_inertia", "pendulum_inertia", "com_distance")
_NON_NEGATIVE = ("drive_viscous", "drive_coulomb", "backlash_width")


@dataclass
class InitialStates:
    """Initial states uniform in the box [low, high] ([x m, ẋ m/s, θ rad, θ̇ rad/s])."""

    low: list[float] = field(default_factory=lambda: [-0.1, -0.1, -0.1, -0.3])
    high: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1, 0.3])


@dataclass
class SettleConfig:
    """The settling rule (:class:`twmr_drake.analysis.batch.SettleCriteria`)."""

    position_tolerance: float = SETTLE_BAND_X  # [m]
    angle_tolerance: float = SETTLE_BAND_THETA  # [rad]
    hold: float = SETTLE_HOLD  # [s]


@dataclass
class SweepConfig:
    """A robustness sweep (module docstring)."""

    seed: int = 0
    samples: int = 1000  # Monte Carlo samples per controller
    controllers: list[str] = field(default_factory=lambda: list(CONTROLLER_NAMES))
    duration: float = 10.0  # [s]
    torque_limit: float | None = 17.85  # [N m]; None: unlimited
    computation_delay: bool = False
    fall_angle_deg: float = 80.0
    model: str = "nominal"  # "nominal" (batch evaluator) or "hardware" (Drake hardware diagram)
    hardware_profile: str = "hardware"  # profile name or path (model: hardware)
    block_size: int = 250  # samples per task and per RNG stream
    settle: SettleConfig = field(default_factory=SettleConfig)
    initial_states: InitialStates = field(default_factory=InitialStates)
    parameters: ParameterErrors = field(default_factory=ParameterErrors)


# ------------------------------------------------------------------------------------------ loading
def _fail(where: str, message: str):
    raise SweepConfigError(f"{where}: {message}")


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def validate_config(config: SweepConfig, where: str = "sweep config") -> SweepConfig:
    """Check values that parse but make no sense; raise SweepConfigError naming the field."""
    c = config
    for name, minimum, maximum in (
        ("seed", 0, MAX_SEED),
        ("samples", 1, MAX_SAMPLES),
        ("block_size", 1, MAX_SAMPLES),
    ):
        v = getattr(c, name)
        if not isinstance(v, int) or isinstance(v, bool) or not minimum <= v <= maximum:
            _fail(where, f"{name} must be an integer in [{minimum}, {maximum}], got {v!r}")
    if not c.controllers:
        _fail(where, "controllers must name at least one controller")
    bad = [n for n in c.controllers if n not in SELECTABLE_CONTROLLER_NAMES]
    if bad:
        _fail(
            where,
            f"controllers: unknown {', '.join(map(repr, bad))}; known: "
            f"{', '.join(SELECTABLE_CONTROLLER_NAMES)}",
        )
    if len(set(c.controllers)) != len(c.controllers):
        _fail(where, f"controllers must not repeat a name, got {c.controllers!r}")
    if not (_finite(c.duration) and 0 < c.duration <= MAX_DURATION):
        _fail(where, f"duration must be in (0, {MAX_DURATION:g}] s, got {c.duration!r}")
    if c.torque_limit is not None and not (_finite(c.torque_limit) and c.torque_limit > 0):
        _fail(where, f"torque_limit must be positive [N m] or null, got {c.torque_limit!r}")
    if not (_finite(c.fall_angle_deg) and 0 < c.fall_angle_deg <= 180):
        _fail(where, f"fall_angle_deg must be in (0, 180], got {c.fall_angle_deg!r}")
    if c.model not in ("nominal", "hardware"):
        _fail(where, f"model must be 'nominal' or 'hardware', got {c.model!r}")
    for name in ("position_tolerance", "angle_tolerance", "hold"):
        v = getattr(c.settle, name)
        if not (_finite(v) and v >= 0):
            _fail(where, f"settle.{name} must be a non-negative number, got {v!r}")
    if c.settle.hold > c.duration:
        _fail(where, f"settle.hold {c.settle.hold} s is longer than the duration {c.duration} s")
    lo, hi = c.initial_states.low, c.initial_states.high
    for name, v in (("low", lo), ("high", hi)):
        if len(v) != 4 or not all(_finite(x) for x in v):
            _fail(
                where,
                f"initial_states.{name} must be 4 finite numbers [x, xdot, theta, thetadot], got "
                f"{v!r}",
            )
    if any(h < l for l, h in zip(lo, hi)):
        _fail(
            where, f"initial_states.high {hi!r} must be >= initial_states.low {lo!r} componentwise"
        )
    if max(abs(lo[2]), abs(hi[2])) >= math.radians(c.fall_angle_deg):
        _fail(
            where,
            f"initial_states: |theta| up to {max(abs(lo[2]), abs(hi[2]))} rad reaches the fall "
            "angle",
        )
    if c.model == "hardware":
        try:
            load_profile(c.hardware_profile)
        except HardwareConfigError as err:
            _fail(where, f"hardware_profile: {err}")
    nominal = _nominal_values(c)
    for name in PARAMETER_FIELDS:
        d = getattr(c.parameters, name)
        if d is None:
            continue
        w = f"parameters.{name}"
        if d.kind not in ("normal", "uniform"):
            _fail(where, f"{w}.kind must be 'normal' or 'uniform', got {d.kind!r}")
        if not (_finite(d.spread) and d.spread >= 0):
            _fail(where, f"{w}.spread must be a non-negative number, got {d.spread!r}")
        if d.nominal is not None and not _finite(d.nominal):
            _fail(where, f"{w}.nominal must be a finite number or null, got {d.nominal!r}")
        if name in HARDWARE_FIELDS and c.model != "hardware" and d.spread > 0:
            _fail(
                where,
                f"{w} exists only in the Drake hardware diagram: set model: hardware "
                "(slow: the diagram runs per sample)",
            )
        base = nominal[name] if d.nominal is None else float(d.nominal)
        if name in _POSITIVE and not base > 0:
            _fail(where, f"{w}.nominal must be positive, got {base!r}")
        if name in _NON_NEGATIVE and base < 0:
            _fail(where, f"{w}.nominal must be >= 0, got {base!r}")
        if d.relative and d.spread > 0 and base == 0:
            _fail(
                where,
                f"{w}: a relative spread of a zero nominal value is zero; give relative: false "
                "(an absolute spread) or a nominal",
            )
        if name in _POSITIVE and d.kind == "uniform" and d.relative and d.spread >= 1:
            _fail(
                where,
                f"{w}.spread {d.spread} >= 1 (relative, uniform) would draw non-positive values",
            )
    return c


def _load(**kwargs) -> SweepConfig:
    return load_typed(
        SweepConfig,
        what="sweep config",
        error=SweepConfigError,
        validate=lambda config, source: validate_config(config, where=f"sweep config {source}"),
        **kwargs,
    )


def load_config(path=None) -> SweepConfig:
    """Load and validate a sweep config file (default :data:`DEFAULT_CONFIG_PATH`)."""
    return _load(path=DEFAULT_CONFIG_PATH if path is None else path)


def load_config_text(text: str) -> SweepConfig:
    """Load and validate a sweep config from YAML text."""
    return _load(text=text)


def dump_config(config: SweepConfig) -> str:
    """The config as YAML (round-trips through :func:`load_config_text`)."""
    return yaml_dump_typed(config)


# --------------------------------------------------------------------------------------- statistics
def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    (p̂ + z²/2n ± z·sqrt(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n), p̂ = successes/n; (0, 1) for n = 0.
    """
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"wilson_interval: successes must be in [0, n], got {successes} of {n}")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


# ----------------------------------------------------------------------------------------- sampling
#: Where each drawn field goes in the hardware profile (an overlay path; the backlash width also
#: switches the play, see _hardware_task).
_OVERLAY_PATHS = {
    "drive_viscous": "drive_resistance.viscous",
    "drive_coulomb": "drive_resistance.coulomb",
    "gyro_bias": "imu.gyro.bias",
    "accel_bias": "imu.accelerometer.bias[0]",
}


def _nominal_values(config: SweepConfig) -> dict:
    """The model's value of every ParameterErrors field (units as in the schema)."""
    p = TwmrParams()
    values = {name: float(getattr(p, name)) for name in _POSITIVE}
    values.update(
        drive_viscous=0.0, drive_coulomb=0.0, backlash_width=0.0, gyro_bias=0.0, accel_bias=0.0
    )
    if config.model == "hardware":
        hw = load_profile(config.hardware_profile)
        for name, path in _OVERLAY_PATHS.items():
            value = overlay_value(hw, path)
            if value is not None:  # None: the profile leaves drive_resistance to the scenario
                values[name] = float(value)
        values["backlash_width"] = float(hw.gearbox.backlash_width) if hw.gearbox.backlash else 0.0
    return values


def _block_range(config: SweepConfig, block: int) -> range:
    start = block * config.block_size
    return range(start, min(config.samples, start + config.block_size))


def n_blocks(config: SweepConfig) -> int:
    """Number of sample blocks (tasks per controller)."""
    return -(-config.samples // config.block_size)


def draw_block(config: SweepConfig, block: int) -> dict:
    """The samples of one block: {"index", "states" (B, 4), field: values (B,) for varying fields,
    "seeds"}.

    Depends only on (config.seed, block, config.block_size, the distributions): see the module
    docstring.
    """
    rows = _block_range(config, block)
    B = len(rows)
    rng = np.random.default_rng(np.random.SeedSequence([int(config.seed), int(block)]))
    nominal = _nominal_values(config)
    out = {"index": np.arange(rows.start, rows.stop)}
    for name in PARAMETER_FIELDS:
        # always drawn, both: a field that does not vary does not shift the others' numbers
        z = rng.standard_normal(config.block_size)[:B]
        u = rng.random(config.block_size)[:B]
        d = getattr(config.parameters, name)
        if d is None or d.spread == 0:
            continue
        base = nominal[name] if d.nominal is None else float(d.nominal)
        s = d.spread * abs(base) if d.relative else d.spread
        values = base + s * (z if d.kind == "normal" else 2.0 * u - 1.0)
        if name in _POSITIVE and np.any(values <= 0):
            k = int(np.flatnonzero(values <= 0)[0])
            raise SweepConfigError(
                f"parameters.{name} drew a non-positive value {values[k]:.4g} at sample "
                f"{rows.start + k}: the spread is too large for a positive parameter"
            )
        if name in _NON_NEGATIVE:
            values = np.maximum(values, 0.0)  # friction and play cannot be negative: clipped at 0
        out[name] = values
    lo = np.asarray(config.initial_states.low, float)
    hi = np.asarray(config.initial_states.high, float)
    out["states"] = lo + (hi - lo) * rng.random((config.block_size, 4))[:B]
    out["seeds"] = rng.integers(0, 2**31 - 1, config.block_size)[:B]  # sensor noise (hardware)
    return out


# ----------------------------------------------------------------------------------------- one task
_CONFIG_CACHE: dict = {}


def _config_from_text(text: str) -> SweepConfig:
    c = _CONFIG_CACHE.get(text)
    if c is None:
        c = load_config_text(text)
        _CONFIG_CACHE.clear()
        _CONFIG_CACHE[text] = c
    return c


def _scenario(config: SweepConfig, controller: str):
    return batch.regulation_scenario(
        controller,
        duration=config.duration,
        torque_limit=config.torque_limit,
        computation_delay=config.computation_delay,
        fall_angle_deg=config.fall_angle_deg,
        name=f"sweep_{controller}",
    )


def _criteria(config: SweepConfig) -> batch.SettleCriteria:
    s = config.settle
    return batch.SettleCriteria(
        position_tolerance=s.position_tolerance, angle_tolerance=s.angle_tolerance, hold=s.hold
    )


def run_task(config_yaml: str, controller: str, block: int) -> dict:
    """Evaluate one (controller, block) task; returns {"controller", "block", "index", "outcome",
    "fell_at"}.

    The entry point of every backend (module-level, so that it pickles by reference); the config
    travels as YAML text.
    """
    config = _config_from_text(config_yaml)
    draws = draw_block(config, block)
    scenario = _scenario(config, controller)
    criteria = _criteria(config)
    if config.model == "nominal":
        params = {k: draws[k] for k in _POSITIVE if k in draws}
        drive = {k: draws[f"drive_{k}"] for k in ("viscous", "coulomb") if f"drive_{k}" in draws}
        r = batch.BatchLoop(scenario, criteria=criteria).simulate(
            draws["states"], params=params or None, drive_resistance=drive or None
        )
        outcome, fell_at = r.outcome, r.fell_at
    else:
        outcome, fell_at = _hardware_task(config, scenario, criteria, draws)
    return {
        "controller": controller,
        "block": int(block),
        "index": draws["index"],
        "outcome": outcome,
        "fell_at": fell_at,
    }


def _hardware_task(config: SweepConfig, scenario, criteria, draws):
    base_hw = load_profile(config.hardware_profile)
    B = len(draws["index"])
    outcome = np.empty(B, dtype=np.int8)
    fell_at = np.full(B, np.nan)
    for k in range(B):
        overlay = {
            path: float(draws[name][k]) for name, path in _OVERLAY_PATHS.items() if name in draws
        }
        if "backlash_width" in draws:  # a drawn width of 0 turns the play off (keeping the width)
            width = float(draws["backlash_width"][k])
            overlay["gearbox.backlash"] = width > 0
            if width > 0:
                overlay["gearbox.backlash_width"] = width
        hw = apply_overlay(base_hw, overlay)
        params = scenario.plant.params.replace(
            **{n: float(draws[n][k]) for n in _POSITIVE if n in draws}
        )
        plant = dataclasses.replace(scenario.plant, params=params)
        s = dataclasses.replace(
            scenario,
            plant=plant,
            initial_state=[float(v) for v in draws["states"][k]],
            seed=int(draws["seeds"][k]),
        )
        res = simulate(s, hardware=hw, compute_metrics=False)
        name, _ = batch.classify_result(res, criteria)
        outcome[k] = batch.OUTCOMES.index(name)
        if res.fell_at is not None:
            fell_at[k] = res.fell_at
    return outcome, fell_at


# ---------------------------------------------------------------------------------------- the sweep
def _tasks(config: SweepConfig):
    return [(c, b) for c in config.controllers for b in range(n_blocks(config))]


def _run_packed(task: tuple) -> dict:
    return run_task(*task)


def _run_local(text: str, tasks, workers: int, progress: tqdm):
    results = {}
    packed = [(text, c, b) for c, b in tasks]
    for task, result in zip(tasks, process_map(_run_packed, packed, workers)):
        results[task] = result
        progress.update()
    return results


#: dask config for the LocalCluster: no HTTP routes on the scheduler or the workers (no dashboard
#: pages, no JSON/info pages, no metrics).
_NO_HTTP_ROUTES = {"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}


def _local_cluster(workers: int):
    """A dask LocalCluster of ``workers`` single-threaded worker processes on 127.0.0.1, with the
    dashboard off, and a Client of it: ``(cluster, client)``.

    ``dashboard_address=None`` is the documented way to turn the scheduler's dashboard off (":0"
    only moves it to a random port), but distributed still starts the scheduler's HTTP server
    on 8787 and reports it as the "dashboard" service (dask/distributed issues 7207 and 8136): it
    is closed here and its entry removed, so the cluster has no dashboard link and no HTTP port.
    The workers' dashboards are off (``worker_dashboard_address=None``); their HTTP servers, which
    distributed starts all the same, serve no route and are closed too once the workers run.
    """
    # dask stays optional (the [dask] extra): imported only when this backend is chosen
    import dask  # noqa: PLC0415
    from distributed import Client, LocalCluster  # noqa: PLC0415

    with dask.config.set(_NO_HTTP_ROUTES):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",  # never bind all interfaces
            dashboard_address=None,
            worker_dashboard_address=None,
        )
    _close_http(cluster.scheduler)
    cluster.scheduler_info.get("services", {}).pop("dashboard", None)  # its cached copy
    client = Client(cluster)
    client.run(_close_http)  # on every worker: ``dask_worker`` is the Worker
    return cluster, client


def _close_http(dask_worker) -> None:
    """Stop a dask server's HTTP server (a Scheduler's, or a Worker's when run by ``client.run``)
    and remove its "dashboard" service entry."""
    http = dask_worker.services.pop("dashboard", None)
    if http is not None:
        http.stop()


def _run_dask(text: str, tasks, workers: int, scheduler: str | None, progress: tqdm):
    try:
        # dask stays optional (the [dask] extra): imported only when this backend is chosen
        from distributed import Client, as_completed  # noqa: PLC0415
    except ImportError:
        raise RuntimeError(
            "the dask backend needs dask[distributed] (pip install 'twmr_drake[dask]')"
        ) from None
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster, client = _local_cluster(workers)
    try:
        futures = client.map(
            run_task, [text] * len(tasks), [c for c, _ in tasks], [b for _, b in tasks], pure=False
        )
        keys = {f.key: t for f, t in zip(futures, tasks)}
        results = {}
        for f in as_completed(futures):
            results[keys[f.key]] = f.result()
            progress.update()
        return results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(
    config: SweepConfig,
    *,
    backend: str = "local",
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> dict:
    """Run a sweep on ``backend`` "local" (``workers`` processes; 1: in this process) or "dask" (the
    cluster at ``scheduler``, ``tcp://host:8786``, or a LocalCluster of ``workers``); ``progress``:
    a ``tqdm.auto`` bar over the tasks (a widget in a notebook; default None: in a terminal only
    when stderr is one; True: always; False: never).  Local processes are started
    with ``spawn``: a script calling this with ``workers > 1`` must guard its entry point with
    ``if __name__ == "__main__":``.

    Returns a JSON-ready summary: ``results``, per controller {n, settled, not_settled, fell,
    success_rate, ci95 [low, high], upright_rate, upright_ci95, median_fall_time}; ``outcomes``,
    per controller the outcome code of every sample (in sample order); and the run's ``seed``,
    ``samples``, ``backend``, ``workers``, ``wall_time_s``, ``trajectories``, ``config`` (YAML).
    """
    config = validate_config(config)
    if backend not in ("local", "dask"):
        raise ValueError(f"backend must be 'local' or 'dask', got {backend!r}")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    text = dump_config(config)
    tasks = _tasks(config)
    start = time.perf_counter()
    with tqdm(
        total=len(tasks),
        desc=f"sweep ({backend})",
        unit="task",
        disable=None if progress is None else not progress,  # None: off when stderr is no terminal
    ) as bar:
        if backend == "local":
            results = _run_local(text, tasks, workers, bar)
        else:
            results = _run_dask(text, tasks, workers, scheduler, bar)
    wall = time.perf_counter() - start
    summary = {
        "seed": config.seed,
        "samples": config.samples,
        "model": config.model,
        "backend": backend,
        "workers": workers,
        "scheduler": scheduler,
        "wall_time_s": wall,
        "trajectories": config.samples * len(config.controllers),
        "results": {},
        "outcomes": {},
        "varied": [
            n for n in PARAMETER_FIELDS if (getattr(config.parameters, n) or _FIXED).spread > 0
        ],
        "config": text,
    }
    for c in config.controllers:
        parts = [results[(c, b)] for b in range(n_blocks(config))]
        outcome = np.concatenate([p["outcome"] for p in parts])
        fell_at = np.concatenate([p["fell_at"] for p in parts])
        n = len(outcome)
        ok = int(np.sum(outcome == batch.SETTLED))
        fell = int(np.sum(outcome == batch.FELL))
        lo, hi = wilson_interval(ok, n)
        ulo, uhi = wilson_interval(n - fell, n)
        summary["results"][c] = {
            "n": n,
            "settled": ok,
            "not_settled": int(np.sum(outcome == batch.NOT_SETTLED)),
            "fell": fell,
            "success_rate": ok / n,
            "ci95": [lo, hi],
            "upright_rate": (n - fell) / n,
            "upright_ci95": [ulo, uhi],
            "median_fall_time": float(np.nanmedian(fell_at)) if fell else None,
        }
        summary["outcomes"][c] = outcome.astype(int).tolist()
    return summary


def format_table(summary: dict) -> str:
    """A Markdown table of the summary's success rates."""
    settle = _config_from_text(summary["config"]).settle  # the rule the sweep used
    lines = [
        f"# Robustness sweep: {summary['samples']} samples per controller, seed {summary['seed']}, "
        f"model {summary['model']}",
        "",
        f"Varied: {', '.join(summary['varied']) or 'nothing (initial states only)'}.  Success = "
        f"settled (upright, within {100 * settle.position_tolerance:g} cm / "
        f"{settle.angle_tolerance:g} rad for the final {settle.hold:g} s); 95 % Wilson intervals.",
        "",
        "| controller | settled | 95 % CI | not settled | fell | upright 95 % CI |",
        "|---|---|---|---|---|---|",
    ]
    for c, r in summary["results"].items():
        lines.append(
            f"| {c} | {100 * r['success_rate']:.1f} % ({r['settled']}/{r['n']}) | "
            f"[{100 * r['ci95'][0]:.1f}, {100 * r['ci95'][1]:.1f}] % | {r['not_settled']} | "
            f"{r['fell']} | "
            f"[{100 * r['upright_ci95'][0]:.1f}, {100 * r['upright_ci95'][1]:.1f}] % |"
        )
    lines.append("")
    lines.append(
        f"{summary['trajectories']} trajectories in {summary['wall_time_s']:.1f} s "
        f"({summary['backend']}, {summary['workers']} workers)."
    )
    return "\n".join(lines) + "\n"


def write_sweep(summary: dict, out) -> Path:
    """Write sweep.json (the summary, with per-sample outcomes), sweep.md (:func:`format_table`) and
    sweep_config.yaml (the effective config) into the directory ``out``; each file appears whole
    (written under a temporary name, then renamed).  Returns ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, text in (
        ("sweep.json", json_text(summary, indent=1)),
        ("sweep.md", format_table(summary)),
        ("sweep_config.yaml", summary["config"]),
    ):
        files.write_text(out / name, text)
    return out
