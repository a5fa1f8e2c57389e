"""Sensor models of the paper's hardware (Section II): motor encoder, IMU accelerometer and rate
gyro, ADC.

What is modeled, per sample t_k = k·T (T = the controller period, 0.01 s on the SH7216)
-------------------------------------------------------------------------------------------
**Encoder** (three-channel magnetic encoder on the motor, 500 counts per motor turn, gear 132:1).
The motor housing is the body, so the encoder measures the wheel's rotation *relative to the body*.
The wheel rolls without slip, so its absolute angle (clockwise = rightward positive, like θ) is x/r,
and the relative angle is::

    ψ_w = x/r − θ                                                      [rad]

(the same rate ẋ/r − θ̇ on which the paper's τ_r,m acts, :func:`dynamics.relative_wheel_rate`).
The counter reads ``floor(ψ_w · N_c / 2π)`` with N_c = 500·132 = 66000 counts per relative wheel
turn, zeroed at x = 0, θ = 0 (the paper's convention x = r(φ_rel + θ)).  One count is
2π/66000 rad = 95.2 µrad of relative angle, i.e. 2πr/66000 = 7.616 µm of wheel travel at fixed θ.

**Accelerometer** (ADXL320, ±5 g, two axes in the plane of motion, mounted on the body at height h
above the axle).  With the axle at A = x·(cosφ, sinφ) on a slope φ and the body's up axis
e_up = (sinθ, cosθ) (θ clockwise from the true vertical), the sensor point is P = A + h·e_up and::

    P̈ = ẍ (cosφ, sinφ) + h θ̈ (cosθ, −sinθ) − h θ̇² (sinθ, cosθ)

The accelerometer measures the specific force f = P̈ − g⃗ (g⃗ = (0, −g)) along its axes, the body's
forward axis e_fwd = (cosθ, −sinθ) and e_up::

    f_fwd = ẍ cos(θ+φ) + h θ̈ − g sinθ                                 [m/s²]
    f_up  = ẍ sin(θ+φ) − h θ̇² + g cosθ

so at rest it reads the tilt, atan2(−f_fwd, f_up) = θ.  ẍ and θ̈ come from the plant's own
equations (1)–(2), :func:`dynamics.accelerations`, fed with the plant state and the torque the plant
receives.  An *ideal* accelerometer reads gravity only, g(−sinθ, cosθ): its tilt is exact.

**Rate gyro** (ADXRS613, ±150 °/s) about the wheel axis: θ̇.

**On-board low-pass filters** (SparkFun IMU combo board: 500 Hz accelerometer, 40 Hz gyro), first
order, τ = 1/(2π f_c).  Implemented *exactly at the sample instants*, without continuous state
(which would make the integrator take steps ≪ τ = 0.32 ms): the signal part with a first-order-hold
input (the true signal linear between samples),
y_k = Φy_{k−1} + (1−Φ)u_{k−1} + [1 − (τ/T)(1−Φ)](u_k − u_{k−1}), Φ = e^{−T/τ}, exact for ramps
(lag τ); the noise part as the exact sampling of white noise through the filter — an AR(1) sequence
w_k = Φw_{k−1} + σ√(1−Φ²)ε_k with σ² = ρ²·(π/2)f_c (ρ the noise density, (π/2)f_c the filter's
noise bandwidth).  With the low-pass switched off, the noise is white over the sampler's Nyquist
band: σ = ρ√(f_s/2).

**Analog outputs and ADC**: each channel gives V = V₀ + S·(reading) [V] (reading in g or °/s, after
filter, noise and bias, clipped at the sensor's range), converted by the SH7216's 12-bit ADC,
code = floor(V·4096/V_ref), clipped at the rails to 0…4095.

Figures used (datasheets; values not re-checked against the documents here are marked *assumption*)
---------------------------------------------------------------------------------------------------
- Encoder: 500 CPT, 132:1 (paper, Section II).
- ADXL320: ±5 g (paper); sensitivity 174 mV/g and zero-g at V_S/2 at V_S = 3 V, ratiometric
  (ADXL320 datasheet) → 290 mV/g, 2.5 V at the 5 V supply the paper's 0–5 V outputs imply
  (*assumption*: the ratiometric scaling is nominal); noise density 250 µg/√Hz (ADXL320 datasheet,
  typical); residual zero-g bias after calibration 10 mg (*assumption*).
- ADXRS613: ±150 °/s (paper); 12.5 mV/(°/s), null 2.5 V at 5 V (ADXRS613 datasheet, ratiometric);
  rate noise density 0.04 °/s/√Hz (ADXRS613 datasheet, typical); residual null bias after
  calibration 0.2 °/s (*assumption*; the raw null tolerance is far larger and must be calibrated out
  at start-up).
- Low-pass 500 Hz / 40 Hz (paper).  ADC 12 bit (paper), V_ref = 5 V (*assumption*: AVcc = 5 V).
- Sensor range clipping: the output (after filter, noise and bias) is clipped at ±range
  (*assumption*: the output stage saturates just beyond the specified range).

Noise is seeded and indexed by the sample number: sample k of channel c always gets the same draw
for the same seed (tables of standard normals generated in blocks by ``default_rng((seed, stream,
block))``), so results do not depend on how often or in which order outputs are evaluated.

Drake systems
-------------
:class:`SampledSystem_` is the one LeafSystem pattern used by all sampled hardware models (sensors,
estimator, drive-train logic and their fusion in :mod:`twmr_drake.hardware.system`): a *memoryless*,
direct-feedthrough output "sample" = [outputs, next memory], computed from one "inputs" vector (the
model's inputs and its memory, gathered by a C++ Multiplexer) and evaluated at t_k; a C++
``ZeroOrderHold`` at the same period holds the next memory and feeds it back (see
:func:`add_sampled_system`).  Why not a discrete state with ``DeclareStateOutputPort``: a consumer
updating at t_k (the controller) reads the value stored at t_{k−1} — one sample late.  Here the
controller, the loggers (which publish before the discrete updates at t_k) and the hold all read the
*same cached* evaluation at t_k, so a sample costs one Python callback (no per-evaluation callback:
nothing evaluates the output between samples), and the controller at t_k sees the measurement of the
state at t_k.  The ZeroOrderHold starts at zero, which the models read as "not initialized": they
initialize on the first sample, at t = 0.  The sample index is k = round(t/T).
"""

import math
from dataclasses import dataclass, field
from typing import ClassVar, Self

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.primitives import Demultiplexer, Multiplexer, ZeroOrderHold
from pydrake.systems.scalar_conversion import TemplateSystem

from twmr_drake.model import dynamics, scalar
from twmr_drake.model.params import ResistanceModel, TwmrParams, validate_finite, validate_positive

__all__ = [
    "STANDARD_GRAVITY",
    "EncoderConfig",
    "AccelerometerConfig",
    "GyroConfig",
    "AdcConfig",
    "ImuConfig",
    "NoiseTable",
    "AnalogChannel",
    "relative_wheel_angle",
    "specific_force",
    "encoder_counts",
    "adc_code",
    "adc_voltage",
    "SensorSuite",
    "SampledSystem_",
    "SampledSystem",
    "add_sampled_system",
]

#: g₀ [m/s²], the unit "g" of the accelerometer (not the plant's g, which is a model parameter).
STANDARD_GRAVITY = 9.80665


# ----------------------------------------------------------------------------- configuration
@dataclass
class EncoderConfig:
    """The motor encoder (Section II).

    Counts per relative wheel turn = counts_per_motor_turn × gear_ratio.
    """

    counts_per_motor_turn: int = 500  # [counts/turn] of the motor shaft (paper)
    gear_ratio: float = 132.0  # motor turns per wheel turn relative to the body (paper)
    #: True: integer counts; False: the exact relative angle in counts (a real number).
    quantize: bool = True

    @property
    def counts_per_wheel_turn(self) -> float:
        """N_c = 66000 counts per turn of the wheel relative to the body."""
        return self.counts_per_motor_turn * self.gear_ratio

    def validate(self) -> "EncoderConfig":
        _positive("EncoderConfig", "counts_per_motor_turn", self.counts_per_motor_turn)
        _positive("EncoderConfig", "gear_ratio", self.gear_ratio)
        return self


class _AnalogSensorConfig:
    """``validate`` of an analog IMU sensor's figures (range, sensitivity, cut-off, noise, bias)."""

    _range_name: ClassVar[str]
    _bias_entries: ClassVar[int | None]

    def validate(self) -> Self:
        owner = type(self).__name__
        for name in (self._range_name, "sensitivity", "lowpass_cutoff"):
            _positive(owner, name, getattr(self, name))
        _nonnegative(owner, "noise_density", self.noise_density)
        if self._bias_entries is None:
            validate_finite(owner, "bias", self.bias)
        else:
            _finite_list(owner, "bias", self.bias, self._bias_entries)
        return self


@dataclass
class AccelerometerConfig(_AnalogSensorConfig):
    """The ADXL320 accelerometer, two axes (body forward, body up).  Units: g = 9.80665 m/s²."""

    ideal: bool = False  # True: reads gravity only, g(−sinθ, cosθ) (exact tilt; no ẍ, θ̈, θ̇² terms)
    range_g: float = 5.0  # ±range [g] (paper)
    saturate: bool = True  # clip the reading at ±range
    sensitivity: float = 0.290  # S [V/g]: 174 mV/g at 3 V, ratiometric to 5 V (assumption)
    zero_g_voltage: float = 2.5  # V₀ [V] at 0 g (V_S/2)
    noise: bool = True
    noise_density: float = 250e-6  # ρ [g/√Hz] (datasheet, typical)
    #: [g] (forward, up) residual zero-g offset after calibration.
    bias: list[float] = field(default_factory=lambda: [0.0, 0.0])
    lowpass: bool = True
    lowpass_cutoff: float = 500.0  # f_c [Hz] of the board's first-order filter (paper)
    _range_name = "range_g"
    _bias_entries = 2


@dataclass
class GyroConfig(_AnalogSensorConfig):
    """The ADXRS613 rate gyro about the wheel axis (θ̇).  Units: °/s."""

    range_dps: float = 150.0  # ±range [°/s] (paper)
    saturate: bool = True  # clip the reading at ±range
    sensitivity: float = 0.0125  # S [V/(°/s)] (datasheet, 5 V)
    null_voltage: float = 2.5  # V₀ [V] at zero rate (datasheet, 5 V)
    noise: bool = True
    noise_density: float = 0.04  # ρ [(°/s)/√Hz] (datasheet, typical)
    bias: float = 0.0  # [°/s] residual null offset after start-up calibration
    lowpass: bool = True
    lowpass_cutoff: float = 40.0  # f_c [Hz] of the board's first-order filter (paper)
    _range_name = "range_dps"
    _bias_entries = None  # one number


@dataclass
class AdcConfig:
    """The SH7216's A/D converter reading the IMU's 0–5 V outputs."""

    bits: int = 12  # resolution (paper): codes 0 … 2^bits − 1
    reference_voltage: float = 5.0  # V_ref [V] (assumption: AVcc = 5 V)
    quantize: bool = True  # integer codes; False: the exact voltage in code units (a real number)
    clip: bool = True  # clip at the rails, 0 … 2^bits − 1

    def validate(self) -> "AdcConfig":
        _positive("AdcConfig", "bits", self.bits)
        _positive("AdcConfig", "reference_voltage", self.reference_voltage)
        return self

    @property
    def full_scale(self) -> int:
        """2^bits (4096)."""
        return 1 << int(self.bits)


@dataclass
class ImuConfig:
    """The SparkFun IMU combo board on the body at ``height`` above the axle."""

    height: float = 0.10  # h [m] of the sensor above the axle, along the body (assumption)
    accelerometer: AccelerometerConfig = field(default_factory=AccelerometerConfig)
    gyro: GyroConfig = field(default_factory=GyroConfig)
    adc: AdcConfig = field(default_factory=AdcConfig)

    def validate(self) -> "ImuConfig":
        _nonnegative("ImuConfig", "height", self.height)
        self.accelerometer.validate()
        self.gyro.validate()
        self.adc.validate()
        return self


def _positive(owner, name, value):
    return validate_positive(owner, name, value)


def _nonnegative(owner, name, value):
    return validate_positive(owner, name, value, allow_zero=True)


def _finite_list(owner, name, value, n):
    if len(value) != n:
        raise ValueError(f"{owner}.{name} must have {n} entries, got {value!r}")
    for v in value:
        validate_finite(owner, name, v)


# ----------------------------------------------------------------------------- kinematics (float)
def relative_wheel_angle(params: TwmrParams, position, angle):
    """ψ_w = x/r − θ [rad]: the wheel's angle relative to the body, which the encoder measures
    (the map of :func:`~twmr_drake.model.dynamics.relative_wheel_rate`, on positions)."""
    return dynamics.relative_wheel_rate(params, position, angle)


def specific_force(
    params: TwmrParams,
    height,
    angle,
    angular_velocity,
    acceleration,
    angular_acceleration,
    slope: float = 0.0,
):
    """(f_fwd, f_up) [m/s²]: specific force at height h [m] on the body, in body axes.

    Derived in the module docstring:

    f_fwd = ẍ cos(θ+φ) + hθ̈ − g sinθ,  f_up = ẍ sin(θ+φ) − hθ̇² + g cosθ.
    """
    th_phi = angle + slope
    g = params.gravity
    f_fwd = acceleration * math.cos(th_phi) + height * angular_acceleration - g * math.sin(angle)
    f_up = (
        acceleration * math.sin(th_phi)
        - height * angular_velocity * angular_velocity
        + g * math.cos(angle)
    )
    return f_fwd, f_up


def encoder_counts(params: TwmrParams, config: EncoderConfig, position, angle) -> float:
    """The encoder reading [counts]: floor(ψ_w N_c / 2π) as a float, or ψ_w N_c / 2π unquantized."""
    c = (
        relative_wheel_angle(params, position, angle)
        * config.counts_per_wheel_turn
        / (2.0 * math.pi)
    )
    return float(math.floor(c)) if config.quantize else c


def adc_code(config: AdcConfig, voltage: float) -> float:
    """The ADC code of a voltage [V]: floor(V·2^bits/V_ref), clipped to 0 … 2^bits − 1."""
    return _adc_code(
        voltage, config.full_scale, config.reference_voltage, config.quantize, config.clip
    )


def adc_voltage(config: AdcConfig, code: float) -> float:
    """The voltage [V] the firmware reconstructs from a code (mid-step when quantized)."""
    return _adc_voltage(code, config.full_scale, config.reference_voltage, config.quantize)


def _adc_code(
    voltage, full_scale: int, reference_voltage: float, quantize: bool, clip: bool
) -> float:
    c = voltage * full_scale / reference_voltage
    if quantize:
        c = float(math.floor(c))
    if clip:  # min(max(c, 0), full_scale − 1), written out (the same float for every c)
        top = float(full_scale - 1)
        c = 0.0 if c < 0.0 else (top if c > top else c)
    return c


def _adc_voltage(code, full_scale: int, reference_voltage: float, quantize: bool) -> float:
    if quantize:
        return (code + 0.5) * reference_voltage / full_scale
    return code * reference_voltage / full_scale


# ----------------------------------------------------------------------------- noise
class NoiseTable:
    """Seeded standard normals indexed by (sample k, channel c), independent of evaluation order.

    Blocks of ``block`` samples are drawn with ``np.random.default_rng((seed, stream, b))`` for
    block b = k // block and cached (one block at a time), so ``normal(k)`` is a list lookup.
    """

    def __init__(self, seed: int, channels: int, stream: int = 0, block: int = 2048):
        self.seed = int(seed)
        self.channels = int(channels)
        self.stream = int(stream)
        self.block = int(block)
        self._block_index = None
        self._rows = None

    def normal(self, k: int) -> list:
        """The ``channels`` standard normals of sample k (k ≥ 0)."""
        b, i = divmod(int(k), self.block)
        if b != self._block_index:
            rng = np.random.default_rng((self.seed, self.stream, b))
            self._rows = rng.standard_normal((self.block, self.channels)).tolist()
            self._block_index = b
        return self._rows[i]


class AnalogChannel:
    """One analog IMU channel: exact-at-samples low-pass, AR(1) noise, bias, range clipping, and
    the output voltage V = V₀ + S·reading (module docstring).

    ``scale`` converts the SI input (m/s² or rad/s) into the sensor's unit (g or °/s).
    """

    def __init__(
        self,
        *,
        period,
        scale,
        sensitivity,
        zero_voltage,
        range_,
        saturate,
        noise,
        noise_density,
        bias,
        lowpass,
        cutoff,
        adc: AdcConfig,
    ):
        self.scale = float(scale)
        self.sensitivity = float(sensitivity)
        self.zero_voltage = float(zero_voltage)
        self.range = float(range_)
        self.saturate = bool(saturate)
        self.bias = float(bias)
        self.adc = adc
        if lowpass:
            tau = 1.0 / (2.0 * math.pi * float(cutoff))
            self.phi = math.exp(-period / tau)
            self.gamma = 1.0 - (tau / period) * (1.0 - self.phi)
            bandwidth = 0.5 * math.pi * float(cutoff)  # [Hz] noise bandwidth of a 1st-order filter
        else:
            self.phi = 0.0
            self.gamma = 1.0
            bandwidth = 0.5 / period  # Nyquist band of the sampler
        self.lowpass = bool(lowpass)
        sigma = float(noise_density) * math.sqrt(bandwidth) if noise else 0.0
        self.sigma = sigma  # stationary std of the sampled noise [sensor unit]
        self.innovation = sigma * math.sqrt(1.0 - self.phi * self.phi)
        self._hold = 1.0 - self.phi  # the filter's weight on u_{k−1}
        # The ADC's figures, read once (code() and value() run at every sample).
        self._full_scale = adc.full_scale
        self._reference_voltage = float(adc.reference_voltage)
        self._quantize = bool(adc.quantize)
        self._clip = bool(adc.clip)

    def reading(self, u, u_prev, y_prev, w_prev, eps, first: bool):
        """(reading, filtered signal y_k, filtered noise w_k) for the true value u at a sample.

        All in the sensor's unit (g or °/s); ``u_prev``, ``y_prev``, ``w_prev`` are the previous
        sample's, ``eps`` this sample's standard normal, ``first`` true on the first sample.
        """
        if first or not self.lowpass:
            y = u  # no filter, or the filter at rest on the first sample
        else:
            y = self.phi * y_prev + self._hold * u_prev + self.gamma * (u - u_prev)
        if not self.sigma:
            w = 0.0
        elif first:
            w = self.sigma * eps
        else:
            w = self.phi * w_prev + self.innovation * eps
        value = y + w + self.bias
        if self.saturate:  # min(max(value, −range), range), written out
            top = self.range
            value = -top if value < -top else (top if value > top else value)
        return value, y, w

    def code(self, value) -> float:
        """The ADC code of a reading [sensor unit] (:func:`adc_code` of V₀ + S·value)."""
        return _adc_code(
            self.zero_voltage + self.sensitivity * value,
            self._full_scale,
            self._reference_voltage,
            self._quantize,
            self._clip,
        )

    def value(self, code) -> float:
        """The reading [sensor unit] the firmware reconstructs from a code (:func:`adc_voltage`)."""
        volts = _adc_voltage(code, self._full_scale, self._reference_voltage, self._quantize)
        return (volts - self.zero_voltage) / self.sensitivity


# ----------------------------------------------------------------------------- the sensor suite
class SensorSuite:
    """Encoder + IMU (+ ADC) sampled at t_k: a pure-Python model (float), used by the Drake systems.

    Parameters
    ----------
    params : TwmrParams
        The plant's parameters (r, g, and the inertias for the accelerations).
    encoder : EncoderConfig
    imu : ImuConfig
    period : float
        Sampling period T [s].
    seed : int
        Noise seed.
    slope : float
        φ [rad] (the plant's).
    drive_resistance, rolling_resistance : ResistanceModel or None
        The plant's own resistance laws, so that ẍ, θ̈ are the plant's.

    Inputs of :meth:`sample`: the plant state [x, ẋ, θ, θ̇], the torque the plant receives [N·m]
    and the push force [N].  Raw outputs: [encoder counts, accel forward code, accel up code, gyro
    code].
    """

    raw_names = ("encoder_counts", "accel_forward_code", "accel_up_code", "gyro_code")
    #: memory: [initialized, u_prev(3), y_prev(3), w_prev(3)] for the channels accel forward, accel
    #: up, gyro
    memory_size = 10
    #: As a :class:`SampledSystem` model: inputs, and outputs = the raw readings.
    input_ports = (("state", 4), ("torque", 1), ("disturbance", 1))
    output_size = 4

    def __init__(
        self,
        params: TwmrParams,
        encoder: EncoderConfig,
        imu: ImuConfig,
        *,
        period: float,
        seed: int,
        slope: float = 0.0,
        drive_resistance: ResistanceModel = None,
        rolling_resistance: ResistanceModel = None,
    ):
        self.params = params
        self.encoder = encoder.validate()
        self.imu = imu.validate()
        self.period = float(period)
        self.seed = int(seed)
        self.slope = float(slope)
        self.drive_resistance = drive_resistance
        self.rolling_resistance = rolling_resistance
        acc, gyr = imu.accelerometer, imu.gyro

        def channel(config, scale, zero_voltage, range_, bias):
            return AnalogChannel(
                scale=scale,
                sensitivity=config.sensitivity,
                zero_voltage=zero_voltage,
                range_=range_,
                saturate=config.saturate,
                noise=config.noise,
                noise_density=config.noise_density,
                bias=bias,
                lowpass=config.lowpass,
                cutoff=config.lowpass_cutoff,
                period=self.period,
                adc=imu.adc,
            )

        g = 1.0 / STANDARD_GRAVITY
        self.channels = (
            channel(acc, g, acc.zero_g_voltage, acc.range_g, acc.bias[0]),
            channel(acc, g, acc.zero_g_voltage, acc.range_g, acc.bias[1]),
            channel(gyr, 180.0 / math.pi, gyr.null_voltage, gyr.range_dps, gyr.bias),
        )
        self.noise = NoiseTable(self.seed, 3, stream=1)
        # (1)-(2) with this plant's parameters and laws, replayed as straight-line float code (the
        # same numbers as dynamics.accelerations, fewer Python calls: scalar.compile_float).
        self._accelerations = scalar.compile_float(
            lambda v, th, w, torque, push: dynamics.accelerations(
                params, v, th, w, torque, push, self.slope, drive_resistance, rolling_resistance
            ),
            5,
            "plant_accelerations",
        )
        #: (ẍ, θ̈) of the last sample (when computed), reused by the drive train.
        self.last_accelerations = None
        self._counts_per_rad = encoder.counts_per_wheel_turn / (2.0 * math.pi)
        # The switches sample_kinematic reads at every sample, read once.
        self._ideal = bool(imu.accelerometer.ideal)
        self._quantize = bool(encoder.quantize)

    def accelerations(self, state, torque: float, push: float = 0.0) -> tuple[float, float]:
        """(ẍ [m/s²], θ̈ [rad/s²]) of the plant: :func:`dynamics.accelerations` with its own laws."""
        return self._accelerations(state[1], state[2], state[3], torque, push)

    def initial_memory(self) -> list:
        """Memory before the first sample (all zero: 'not initialized')."""
        return [0.0] * self.memory_size

    def sample(self, k: int, state, torque: float, push: float, memory) -> tuple[list, list]:
        """(raw readings [4], next memory [10]) at sample k, for the plant state and its inputs."""
        if self._ideal:
            return self.sample_kinematic(k, state, 0.0, 0.0, memory)
        xdd, tdd = self.last_accelerations = self._accelerations(
            state[1], state[2], state[3], torque, push
        )
        return self.sample_kinematic(k, state, xdd, tdd, memory)

    def sample_kinematic(
        self, k: int, state, acceleration: float, angular_acceleration: float, memory
    ) -> tuple[list, list]:
        """(raw readings, next memory) for a state [x, ẋ, θ, θ̇] and given ẍ [m/s²], θ̈ [rad/s²]."""
        x, _, th, w = state
        p = self.params
        if self._ideal:
            g = p.gravity
            f_fwd, f_up = -g * math.sin(th), g * math.cos(th)
        else:
            f_fwd, f_up = specific_force(
                p, self.imu.height, th, w, acceleration, angular_acceleration, self.slope
            )
        c = (x / p.wheel_radius - th) * self._counts_per_rad
        counts = float(math.floor(c)) if self._quantize else c
        first = memory[0] < 0.5
        eps_f, eps_u, eps_g = self.noise.normal(k)
        ch_f, ch_u, ch_g = self.channels
        u_f, u_u, u_g = f_fwd * ch_f.scale, f_up * ch_u.scale, w * ch_g.scale
        v_f, y_f, w_f = ch_f.reading(u_f, memory[1], memory[4], memory[7], eps_f, first)
        v_u, y_u, w_u = ch_u.reading(u_u, memory[2], memory[5], memory[8], eps_u, first)
        v_g, y_g, w_g = ch_g.reading(u_g, memory[3], memory[6], memory[9], eps_g, first)
        raw = [counts, ch_f.code(v_f), ch_u.code(v_u), ch_g.code(v_g)]
        return raw, [1.0, u_f, u_u, u_g, y_f, y_u, y_g, w_f, w_u, w_g]

    def step(self, k, values) -> list:
        """The :class:`SampledSystem` step: [state (4), torque, push, memory] → [raw, memory]."""
        raw, new = self.sample(k, values[0:4], values[4], values[5], values[6:])
        return raw + new

    def step_nonfloat(self, values) -> list:
        """Non-float scalars: no readings (zeros)."""
        return [0.0] * self.output_size


# ----------------------------------------------------------------------------- the Drake pattern
@TemplateSystem.define("SampledSystem_")
def SampledSystem_(T):

    class Impl(LeafSystem_[T]):
        """A sampled hardware model as a memoryless LeafSystem (see the module docstring).

        Input port "inputs": the model's ``input_ports`` (name, size) concatenated, then its memory
        (model.memory_size) — one port, so that a sample costs one ``Eval`` (use
        :func:`add_sampled_system`, which puts a C++ Multiplexer with named inputs in front).
        Output port "sample": [model outputs (model.output_size), next memory (model.memory_size)],
        direct feedthrough, meant to be evaluated at the sample instants t_k = k·period (the sample
        index is k = round(t/period)).

        ``model`` provides ``input_ports``, ``output_size``, ``memory_size``, ``period``,
        ``step(k, values) -> list`` (float; ``values`` the "inputs" vector as a list) and
        ``step_nonfloat(values) -> list`` of model outputs for AutoDiffXd / Expression (scalar
        conversion works; those scalars see an ideal, noise-free pass-through, memory zero).
        """

        def _construct(self, model, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.model = model
            self.period = float(model.period)
            self._float = T is float
            size = sum(n for _, n in model.input_ports) + model.memory_size
            self.inputs_port = self.DeclareVectorInputPort("inputs", size)
            self.sample_output = self.DeclareVectorOutputPort(
                "sample", model.output_size + model.memory_size, self._calc
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.model, converter=converter)

        def _calc(self, context, output):
            values = self.inputs_port.Eval(context)
            if self._float:
                k = int(math.floor(context.get_time() / self.period + 0.5))
                output.SetFromVector(self.model.step(k, values.tolist()))
            else:
                out = list(self.model.step_nonfloat(list(values))) + [0.0] * self.model.memory_size
                output.SetFromVector(np.array(out, dtype=object))

    return Impl


SampledSystem = SampledSystem_[None]


def add_sampled_system(builder, model, name: str, output_groups=None):
    """Add a :class:`SampledSystem` for ``model``, a C++ Multiplexer for its inputs, and close its
    memory loop with a C++ ZeroOrderHold at ``model.period``.

    Returns (system, inputs, outputs, held_memory_port): ``inputs`` maps the model's input names to
    the Multiplexer's input ports (connect them; all must be connected); ``outputs`` is the model
    outputs at t_k (a C++ Demultiplexer output of the same cached Python evaluation; None when the
    model has no outputs) — or, with ``output_groups`` (sizes summing to ``model.output_size``), a
    list of one port per group, split by the same Demultiplexer (one system fewer than splitting
    again: every system downstream of the plant state costs dependency tracking at each derivative
    evaluation); ``held_memory_port`` the memory stored at the last sample.
    """
    system = builder.AddNamedSystem(name, SampledSystem(model))
    sizes = [n for _, n in model.input_ports] + [model.memory_size]
    mux = builder.AddNamedSystem(f"{name}_inputs", Multiplexer(sizes))
    hold = builder.AddNamedSystem(f"{name}_memory", ZeroOrderHold(model.period, model.memory_size))
    builder.Connect(mux.get_output_port(), system.get_input_port())
    builder.Connect(hold.get_output_port(), mux.get_input_port(len(sizes) - 1))
    inputs = {
        port_name: mux.get_input_port(i) for i, (port_name, _) in enumerate(model.input_ports)
    }
    groups = [model.output_size] if output_groups is None else [int(n) for n in output_groups]
    if model.output_size:
        if sum(groups) != model.output_size or min(groups) <= 0:
            raise ValueError(
                f"add_sampled_system: output_groups {list(groups)} must be positive sizes summing "
                f"to the model's output size {model.output_size}"
            )
        split = builder.AddNamedSystem(f"{name}_split", Demultiplexer(groups + [model.memory_size]))
        builder.Connect(system.GetOutputPort("sample"), split.get_input_port())
        builder.Connect(split.get_output_port(len(groups)), hold.get_input_port())
        ports = [split.get_output_port(i) for i in range(len(groups))]
        outputs = ports[0] if output_groups is None else ports
    else:
        builder.Connect(system.GetOutputPort("sample"), hold.get_input_port())
        outputs = None
    return system, inputs, outputs, hold.get_output_port()
