"""The hardware-realism layer: sensors + estimator on the measurement side, driver + motor + gearbox
on the actuation side.

``add_hardware(builder, plant, config, period=..., seed=...)`` inserts between the plant and the
controller (diagram.py's "[measurement]" and "[actuator]" stages)::

    controller "torque" ─▶ hardware_command ─┬─────────▶ hardware_drivetrain (C++) ─▶ plant "torque"
                           (PassThrough)     │            ▲ plant state, push,
                                             │            │ held memory (C++ MatrixGain)
    plant "state", push, applied torque ─▶ hardware_inputs (C++ Mux) ─▶ hardware (Python)
                                            ▲                                │ sample = [estimate,
                                            │                                │   raw, memory]
                                            └─ hardware_memory (C++ ZOH) ◀── hardware_split (Demux)
                                                                             │
                          controller "state" ◀── estimate ◀──────────────────┘  (raw codes → logs)

Everything sampled (sensor readings, ADC, estimator, backlash modes, current loop, held friction) is
computed in **one** Python evaluation per sample t_k, shared through Drake's cache by the
controller, the loggers and the hold (:mod:`twmr_drake.hardware.sensors`, "Drake systems").  The
controller at t_k reads the estimate of the state at t_k (no extra sample of delay: a test checks
u_k = −k·x(t_k) in pass-through mode).  Between samples only the C++ drive-train output runs, at
each derivative evaluation.

Profiles (``twmr_drake/hardware/profiles/*.yaml``, :func:`load_profile`): ``nominal`` is the
paper's model (``sensing: false``, ``actuation: false``: the controller reads the true state, its
torque reaches the plant as it is; add_hardware then adds no system at all), ``hardware`` every
effect on.

The plant must be built with :func:`resolve_plant_config` (the profile's resistances; with
``actuation`` on, the drive friction moves from the plant to the drive train and the plant carries
the reflected rotor inertia).

Logs (``HardwarePorts.log_ports``: the sampled model's whole output vector, "sample", and the
applied torque, "applied_torque", to be logged at the period; with ``log`` two VectorLogSinks of
them, ``HardwarePorts.logs``, read by :meth:`HardwarePorts.read_logs`; ``make_closed_loop`` logs
them in the loop's one log instead; row names in ``HardwarePorts.log_names``): ``sensor_raw``
[encoder counts, accel forward code, accel up code, gyro code] read at t_k; ``applied_torque``
the torque the plant receives, at t_k⁻ (before the command update at t_k); ``drivetrain``
[current (as wheel torque), face, momentum-transfer torque, gap δ, rotor rate] as set at t_k for
the period that starts.
"""

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed
from pydrake.systems.framework import InputPort, OutputPort
from pydrake.systems.primitives import (
    ConstantVectorSource,
    MatrixGain,
    Multiplexer,
    PassThrough,
    VectorLogSink,
)

from twmr_drake.errors import HardwareConfigError
from twmr_drake.hardware.drivetrain import (
    DRIVE_MEMORY_FIELDS,
    DrivetrainLogic,
    GearboxConfig,
    MotorConfig,
    make_drivetrain_output,
)
from twmr_drake.hardware.estimator import EstimatorConfig, StateEstimator
from twmr_drake.hardware.sensors import EncoderConfig, ImuConfig, SensorSuite, add_sampled_system
from twmr_drake.model.params import ResistanceModel
from twmr_drake.model.typed_yaml import load_typed

__all__ = [
    "HardwareConfig",
    "HardwarePorts",
    "HardwareModel",
    "add_hardware",
    "make_drivetrain_logic",
    "resolve_plant_config",
    "PROFILE_SECTIONS",
    "MIN_PROFILE_VALUE",
    "MAX_PROFILE_VALUE",
    "load_profile",
    "load_profile_text",
    "dump_profile",
    "builtin_profile_names",
    # re-exported sub-configurations
    "EncoderConfig",
    "ImuConfig",
    "EstimatorConfig",
    "MotorConfig",
    "GearboxConfig",
]


_RESISTANCES = ("drive_resistance", "rolling_resistance")

#: Every number of a profile is 0 or has a magnitude in [MIN_PROFILE_VALUE, MAX_PROFILE_VALUE]
#: (SI and the profile's own units: counts, volts, ...): beyond, the sensors' integer conversions
#: overflow and the drive train's law divides by round-off.  The figures of the shipped profiles
#: lie between 1e-6 and 1e5.
MIN_PROFILE_VALUE = 1e-12
MAX_PROFILE_VALUE = 1e6


def _check_numbers(obj, where: str) -> None:
    """A ValueError naming the first number of the dataclass ``obj`` (recursively, and in lists)
    that is not finite or whose magnitude is outside [MIN_PROFILE_VALUE, MAX_PROFILE_VALUE]."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        path = f"{where}.{f.name}"
        if dataclasses.is_dataclass(value):
            _check_numbers(value, path)
            continue
        items = list(enumerate(value)) if isinstance(value, (list, tuple)) else [(None, value)]
        for i, v in items:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            name = path if i is None else f"{path}[{i}]"
            if not (
                math.isfinite(v) and (v == 0 or MIN_PROFILE_VALUE <= abs(v) <= MAX_PROFILE_VALUE)
            ):
                raise ValueError(
                    f"{name} must be finite, 0 or of magnitude in [{MIN_PROFILE_VALUE:g}, "
                    f"{MAX_PROFILE_VALUE:g}], got {v!r}"
                )


@dataclass
class HardwareConfig:
    """Which hardware effects sit between the plant and the controller, and their figures.

    ``sensing`` switches the measurement side (False: the controller reads the true plant state);
    ``actuation`` the drive side (False: the command reaches the plant as it is).  Inside, every
    effect has its own switch (quantize, noise, lowpass, saturate, ideal, backlash, …) so that any
    one can be studied alone.
    """

    sensing: bool = False  # encoder + IMU + ADC + estimator
    actuation: bool = False  # current/voltage limits and loop, rotor inertia, friction, backlash
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    motor: MotorConfig = field(default_factory=MotorConfig)
    gearbox: GearboxConfig = field(default_factory=GearboxConfig)
    drive_resistance: ResistanceModel | None = (
        None  # τ_r,m on the wheel–body rate; None: scenario's
    )
    rolling_resistance: ResistanceModel | None = None  # τ_r,w on the wheel rate; None: scenario's
    # Target accuracy of the error-controlled integrator for runs under this profile (simulate's
    # ``accuracy`` when not given); None: simulate.DEFAULT_ACCURACY (1e-6).  A profile with sensor
    # noise can ask for less: the noise keeps the loop moving and roughly doubles the steps at 1e-6
    # (see the hardware profile's comment for the evidence that its verdicts do not depend on it).
    integrator_accuracy: float | None = None

    def validate(self) -> "HardwareConfig":
        """Check every sub-configuration; returns self (raises ValueError naming the field).

        First every number of the profile (at any depth) must be finite, with magnitude 0 or in
        [MIN_PROFILE_VALUE, MAX_PROFILE_VALUE]; then each sub-configuration checks its own ranges.
        """
        _check_numbers(self, "HardwareConfig")
        for name in ("encoder", "imu", "estimator", "motor", "gearbox", *_RESISTANCES):
            part = getattr(self, name)
            if part is not None:
                part.validate()
        a = self.integrator_accuracy
        if a is not None:
            if isinstance(a, bool) or not isinstance(a, (int, float)) or not 0 < a < 1:
                raise ValueError(
                    "HardwareConfig.integrator_accuracy must be a number in (0, 1) or null, got "
                    f"{a!r}"
                )
            self.integrator_accuracy = float(a)
        if self.actuation and self.gearbox.backlash and self.motor.reflected_inertia <= 0:
            raise ValueError(
                "HardwareConfig: gearbox.backlash needs motor.rotor_inertia > 0 and "
                "motor.reflect_rotor_inertia = true"
            )
        return self

    @property
    def is_nominal(self) -> bool:
        """True when add_hardware adds nothing (the paper's model)."""
        return not self.sensing and not self.actuation


@dataclass
class HardwarePorts:
    """What :func:`add_hardware` returns: where to connect the controller, and what to log."""

    measured_state: OutputPort  # to the controller's "state" (and whatever reads the measured x)
    torque_input: InputPort  # connect the controller's "torque" here
    applied_torque: OutputPort  # the torque the plant receives [N·m]
    systems: dict = field(default_factory=dict)  # name → System added
    logs: dict = field(default_factory=dict)  # sink name → VectorLogSink (sampled at the period)
    log_names: dict = field(default_factory=dict)  # log name → tuple of row names
    log_rows: dict = field(default_factory=dict)  # log name → (sink name, row indices in that sink)
    log_ports: dict = field(default_factory=dict)  # sink name → the OutputPort it logs

    def read_logs(self, root_context, series=None) -> dict:
        """Each log (``log_names``) as (sample times (N,), data (N, rows)) from a finished
        simulation: from the sinks ``logs``, or with ``series(root_context, sink name) -> (times,
        data (N, sink rows))`` from wherever the caller logged ``log_ports``.

        Several logs share one sink (the sampled model's whole output vector is logged once: a
        logger per signal would cost dependency tracking at every derivative evaluation).
        """
        if series is None:

            def series(root, sink_name):
                log = self.logs[sink_name].FindLog(root)
                return log.sample_times(), log.data().T

        out = {}
        for name, (sink_name, rows) in self.log_rows.items():
            t, data = series(root_context, sink_name)
            out[name] = (t.copy(), data[:, list(rows)].copy())
        return out


# -------------------------------------------------------------------------- the fused sampled model
class HardwareModel:
    """Sensors → estimator and the drive-train logic, sampled together (one Python callback per
    sample).

    Inputs: "state" (4, plant), "torque" (1, what the plant receives), "command" (1, the
    controller's held command, read by the drive train and the estimator), "disturbance" (1, push
    [N]).  Outputs: [estimate (4), raw readings (4)] when sensing. Memory: [sensors (10), estimator
    (12)] when sensing, then [drive train (17)] when actuation.
    """

    input_ports = (("state", 4), ("torque", 1), ("command", 1), ("disturbance", 1))

    def __init__(
        self,
        *,
        period: float,
        sensors: SensorSuite | None = None,
        estimator: StateEstimator | None = None,
        drivetrain: DrivetrainLogic | None = None,
    ):
        if (sensors is None) != (estimator is None):
            raise ValueError("HardwareModel: sensors and estimator go together")
        self.period = float(period)
        self.sensors = sensors
        self.estimator = estimator
        self.drivetrain = drivetrain
        self.output_size = 8 if sensors is not None else 0
        n_s = SensorSuite.memory_size if sensors is not None else 0
        n_e = StateEstimator.memory_size if estimator is not None else 0
        self.drivetrain_offset = n_s + n_e
        n_d = DrivetrainLogic.memory_size if drivetrain is not None else 0
        self.memory_size = n_s + n_e + n_d
        m = 7  # memory starts after [state (4), torque, command, disturbance]
        self._s = slice(m, m + n_s)
        self._e = slice(m + n_s, m + n_s + n_e)
        self._d = slice(m + n_s + n_e, m + n_s + n_e + n_d)

    def step(self, k, values) -> list:
        """values = [state (4), torque, command, push, memory] → [estimate, raw, memory]."""
        state = values[0:4]
        push = values[6]
        known = None
        if self.sensors is not None:
            self.sensors.last_accelerations = None
            raw, m_s = self.sensors.sample(k, state, values[4], push, values[self._s])
            estimate, m_e = self.estimator.update(raw, state, values[self._e], values[5])
            out = estimate + raw + m_s + m_e
            acc = self.sensors.last_accelerations  # the plant's, under the torque it receives
            if acc is not None:  # reuse them
                known = (acc[0] / self.sensors.params.wheel_radius - acc[1], values[4])
        else:
            out = []
        if self.drivetrain is not None:
            out += self.drivetrain.update(state, push, values[5], values[self._d], known)
        return out

    def step_nonfloat(self, values) -> list:
        if self.sensors is None:
            return []
        return list(values[0:4]) + [0.0] * 4


# ----------------------------------------------------------------------------- plant configuration
def resolve_plant_config(config: HardwareConfig, plant_config):
    """The PlantConfig (``scenarios.PlantConfig``) to build the plant from under a hardware profile.

    - rolling resistance: the profile's if set, else the scenario's;
    - drive resistance: the profile's if set, else the scenario's; but with ``actuation`` on and the
      profile's set, the drive train applies it on the motor side and the plant gets none;
    - reflected rotor inertia: with ``actuation`` on, the plant carries the rotor,
      ``reflected_rotor_inertia`` = J_r N² (0 when ``motor.reflect_rotor_inertia`` is off); the
      drive train makes the wheel side move without it while the gear is in its play.
    """
    pc = copy.deepcopy(plant_config)
    zero = ResistanceModel()
    if config.rolling_resistance is not None:
        pc.rolling_resistance = copy.deepcopy(config.rolling_resistance)
    if config.drive_resistance is not None:
        pc.drive_resistance = zero if config.actuation else copy.deepcopy(config.drive_resistance)
    if config.actuation:
        pc.params = pc.params.replace(reflected_rotor_inertia=config.motor.reflected_inertia)
    return pc


def _nonzero(model: ResistanceModel | None) -> ResistanceModel | None:
    return None if model is None or model.is_zero else model


def make_drivetrain_logic(
    config: HardwareConfig,
    params,
    *,
    period: float,
    slope: float = 0.0,
    plant_drive_resistance: ResistanceModel | None = None,
    plant_rolling_resistance: ResistanceModel | None = None,
) -> DrivetrainLogic | None:
    """The profile's drive-train logic for a plant (None when ``actuation`` is off).

    ``params``, ``slope`` and the plant's own resistance laws are those the plant is built with
    (from :func:`resolve_plant_config`).  :func:`add_hardware` makes it for a plant that does not
    carry one; ``diagram.make_closed_loop`` makes it first and builds the compiled plant around it
    (``CompiledTwmrPlant(drivetrain=...)``), and add_hardware then uses the plant's.
    """
    config = config.validate()
    if not config.actuation:
        return None
    drive_resistance = _nonzero(config.drive_resistance)
    if drive_resistance is not None and _nonzero(plant_drive_resistance) is not None:
        raise ValueError(
            "add_hardware: the profile's drive_resistance is applied by the drive train, but the "
            "plant has its own too: build the plant with resolve_plant_config()"
        )
    return DrivetrainLogic(
        params,
        config.motor,
        config.gearbox,
        period=period,
        drive_resistance=drive_resistance,
        slope=slope,
        rolling_resistance=_nonzero(plant_rolling_resistance),
        plant_drive_resistance=_nonzero(plant_drive_resistance),
    )


def _source_of(builder, input_port) -> OutputPort | None:
    """The output port already connected to ``input_port`` in ``builder``, or None."""
    system = input_port.get_system()
    for (dst, index), (src, out_index) in builder.connection_map().items():
        if dst is system and int(index) == int(input_port.get_index()):
            return src.get_output_port(int(out_index))
    return None


# ----------------------------------------------------------------------------- the builder function
def add_hardware(
    builder,
    plant,
    config: HardwareConfig,
    *,
    period: float,
    seed: int = 0,
    disturbance: OutputPort | None = None,
    log: bool = True,
    prefix: str = "hardware",
) -> HardwarePorts:
    """Add the hardware model of ``config`` between ``plant`` and a controller (module docstring).

    The plant is already added, its "torque" input still free, and built with
    :func:`resolve_plant_config` (raises if the drive friction or the rotor inertia would be
    counted twice).  ``period`` is the controller's T [s]: sensors, estimator and drive-train logic
    sample at t_k = kT, together with it; ``seed`` seeds the noise (same seed → identical runs).
    ``disturbance``, the push force [N] source (the accelerometer and the rotor coupling need ẍ, θ̈,
    which depend on it), defaults to whatever already feeds the plant's "disturbance" input, else
    zero — so connect the push to the plant *before* calling this, or pass it here.  ``log`` adds
    VectorLogSinks (at the period) of ``HardwarePorts.log_ports`` (the raw readings and the drive
    train); without it the caller logs those ports.  Returns the :class:`HardwarePorts`.
    """
    config = config.validate()
    period = float(period)
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"add_hardware: period must be positive, got {period!r}")
    if config.is_nominal:
        return HardwarePorts(
            measured_state=plant.GetOutputPort("state"),
            torque_input=plant.GetInputPort("torque"),
            applied_torque=None,
        )
    params = plant.params
    carried = getattr(plant, "drivetrain", None)  # a compiled plant built around its drive train
    if carried is not None:
        if not config.actuation:
            raise ValueError(
                "add_hardware: the plant carries a drive train but the profile has actuation off"
            )
        if abs(carried.period - period) > 1e-12 * max(1.0, period):
            raise ValueError(
                f"add_hardware: the plant's drive train samples at {carried.period!r} s, "
                f"not at the period {period!r} s"
            )
        drivetrain = carried
    else:
        drivetrain = make_drivetrain_logic(
            config,
            params,
            period=period,
            slope=plant.slope,
            plant_drive_resistance=plant.drive_resistance,
            plant_rolling_resistance=plant.rolling_resistance,
        )
    systems = {}
    logs = {}
    log_names = {}

    if disturbance is None:
        disturbance = _source_of(builder, plant.GetInputPort("disturbance"))
    if disturbance is None:
        zero = builder.AddNamedSystem(f"{prefix}_no_push", ConstantVectorSource(np.zeros(1)))
        systems["no_push"] = zero
        disturbance = zero.get_output_port()

    command = builder.AddNamedSystem(f"{prefix}_command", PassThrough(1))
    systems["command"] = command

    sensors = estimator = None
    if config.sensing:
        sensors = SensorSuite(
            params,
            config.encoder,
            config.imu,
            period=period,
            seed=seed,
            slope=plant.slope,
            drive_resistance=plant.drive_resistance,
            rolling_resistance=plant.rolling_resistance,
        )
        estimator = StateEstimator(
            params, config.estimator, config.encoder, config.imu, period=period, slope=plant.slope
        )
    model = HardwareModel(
        period=period, sensors=sensors, estimator=estimator, drivetrain=drivetrain
    )

    groups = (4, 4) if sensors is not None else None  # [estimate, raw readings]
    sampler, inputs, outputs, held = add_sampled_system(
        builder, model, prefix, output_groups=groups
    )
    systems.update(sampler=sampler)
    sample_port = sampler.GetOutputPort("sample")
    if outputs is not None:
        measured, raw = outputs
    else:
        measured = plant.GetOutputPort("state")
        raw = None
    builder.Connect(plant.GetOutputPort("state"), inputs["state"])
    builder.Connect(command.get_output_port(), inputs["command"])
    builder.Connect(disturbance, inputs["disturbance"])

    if drivetrain is not None:
        pick = np.zeros((len(DRIVE_MEMORY_FIELDS), model.memory_size))
        for i, j in enumerate(DRIVE_MEMORY_FIELDS):
            pick[i, model.drivetrain_offset + j] = 1.0
        fields = builder.AddNamedSystem(f"{prefix}_drive_memory", MatrixGain(pick))
        systems.update(drive_memory=fields)
        builder.Connect(held, fields.get_input_port())
        if carried is not None:  # the compiled plant evaluates the drive-train law itself
            builder.Connect(command.get_output_port(), plant.GetInputPort("command"))
            builder.Connect(fields.get_output_port(), plant.GetInputPort("drive_memory"))
            applied = plant.GetOutputPort("applied_torque")
        else:
            mux = builder.AddNamedSystem(
                f"{prefix}_drive_inputs", Multiplexer([4, 1, 1, len(DRIVE_MEMORY_FIELDS)])
            )
            drive = builder.AddNamedSystem(
                f"{prefix}_drivetrain", make_drivetrain_output(drivetrain)
            )
            systems.update(drive_inputs=mux, drivetrain=drive)
            builder.Connect(plant.GetOutputPort("state"), mux.get_input_port(0))
            builder.Connect(disturbance, mux.get_input_port(1))
            builder.Connect(command.get_output_port(), mux.get_input_port(2))
            builder.Connect(fields.get_output_port(), mux.get_input_port(3))
            builder.Connect(mux.get_output_port(), drive.get_input_port())
            applied = drive.get_output_port()
            builder.Connect(applied, plant.GetInputPort("torque"))
    else:
        applied = command.get_output_port()
        builder.Connect(applied, plant.GetInputPort("torque"))
    builder.Connect(applied, inputs["torque"])

    # One log for everything the sampled model computes at t_k (its whole "sample" vector): the
    # raw readings and the drive-train fields are rows of it.
    log_ports = {"sample": sample_port, "applied_torque": applied}
    log_rows = {}
    if raw is not None:
        log_rows["sensor_raw"] = ("sample", tuple(range(4, 8)))
        log_names["sensor_raw"] = tuple(SensorSuite.raw_names)
    log_rows["applied_torque"] = ("applied_torque", (0,))
    log_names["applied_torque"] = ("applied_torque",)
    if drivetrain is not None:
        fields = (
            DrivetrainLogic.I_CURRENT,
            DrivetrainLogic.I_FACE,
            DrivetrainLogic.I_TRANSFER,
            DrivetrainLogic.I_GAP,
            DrivetrainLogic.I_ROTOR_RATE,
        )
        log_rows["drivetrain"] = (
            "sample",
            tuple(model.output_size + model.drivetrain_offset + j for j in fields),
        )
        log_names["drivetrain"] = tuple(
            "motor_torque_state face transfer_torque gap rotor_rate".split()
        )
    if log:
        for name, port in log_ports.items():
            sink = builder.AddNamedSystem(
                f"{prefix}_{name}_log", VectorLogSink(port.size(), period)
            )
            builder.Connect(port, sink.get_input_port())
            logs[name] = sink
    return HardwarePorts(
        measured_state=measured,
        torque_input=command.get_input_port(),
        applied_torque=applied,
        systems=systems,
        logs=logs,
        log_names=log_names,
        log_rows=log_rows,
        log_ports=log_ports,
    )


# ----------------------------------------------------------------------------- profiles
PROFILE_DIR = Path(__file__).resolve().parent / "profiles"


def builtin_profile_names() -> list[str]:
    """Names of the profiles shipped in ``twmr_drake/hardware/profiles``."""
    return sorted(p.stem for p in PROFILE_DIR.glob("*.yaml"))


#: The sections a profile *file* must give (only ``integrator_accuracy`` may be left out: null,
#: the simulator's default).  A file that lacks one is refused, naming it, rather than run with that
#: section's defaults: a truncated or partial profile would otherwise read as a whole one.
PROFILE_SECTIONS = tuple(
    f.name for f in dataclasses.fields(HardwareConfig) if f.name != "integrator_accuracy"
)


def _check_complete(text: str, source: str) -> None:
    """A profile file ends with a newline (a file cut short mid-line does not) and names every
    section of :data:`PROFILE_SECTIONS`."""
    if text and not text.endswith("\n"):
        raise HardwareConfigError(
            f"hardware profile {source} does not end with a newline: truncated? (the last line "
            f"is {text.splitlines()[-1][:60]!r})"
        )
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return  # load_typed reports it with its line
    if not isinstance(data, dict):
        return  # load_typed reports the shape
    missing = [name for name in PROFILE_SECTIONS if name not in data]
    if missing:
        raise HardwareConfigError(
            f"hardware profile {source} lacks the section(s) {', '.join(missing)}: a profile "
            "file gives every section (" + ", ".join(PROFILE_SECTIONS) + "); truncated?"
        )


def _load(**kwargs) -> HardwareConfig:
    return load_typed(
        HardwareConfig,
        what="hardware profile",
        error=HardwareConfigError,
        validate=lambda config, source: config.validate(),
        **kwargs,
    )


def load_profile(name_or_path) -> HardwareConfig:
    """A hardware profile by built-in name ("nominal", "hardware") or by YAML file path.

    Raises HardwareConfigError for an unknown name, a missing file, a file that lacks a section of
    :data:`PROFILE_SECTIONS` or its final newline (truncated), an unknown or repeated key or a bad
    value.
    """
    text = str(name_or_path)
    if "/" not in text and not text.endswith((".yaml", ".yml")):
        names = builtin_profile_names()
        if text not in names:
            raise HardwareConfigError(
                f"unknown hardware profile {text!r}; built-in: {', '.join(names)} "
                "(or give a path to a .yaml file)"
            )
        return _load(path=PROFILE_DIR / f"{text}.yaml", check_text=_check_complete)
    return _load(path=text, check_text=_check_complete)


def load_profile_text(text: str) -> HardwareConfig:
    """A hardware profile from YAML text; unlike a profile file, the text may give only some
    sections (the others take the defaults of :class:`HardwareConfig`, which are ideal)."""
    return _load(text=text)


def dump_profile(config: HardwareConfig) -> str:
    """The profile as YAML (round-trips through :func:`load_profile_text`, and, written to a file,
    :func:`load_profile`: every section of :data:`PROFILE_SECTIONS` is written, a null one as
    ``null``, which ``yaml_dump_typed`` would leave out)."""
    text = yaml_dump_typed(config)
    for name in PROFILE_SECTIONS:
        if getattr(config, name) is None:
            text += f"{name}: null\n"
    return text
