"""The state estimator of the SH7216 firmware: [x̂, x̂̇, θ̂, θ̂̇] from the encoder counts and the
accelerometer and gyro codes.

The paper does not say how θ is estimated (Section II names the sensors only).  Two usual choices
are modeled, a complementary filter and a Kalman filter on [θ, gyro bias], stated here so that they
can be judged and changed (docs/hardware-model.md, "Estimator", has the evidence for the profile's
choice).

Per sample t_k (T = the controller period), from the raw readings of :class:`sensors.SensorSuite`:

1. Conversion with the *nominal* sensor figures (the firmware does not know the residual biases):
   gyro ω_k [rad/s], accelerometer (f_fwd, f_up) [m/s²], encoder relative angle ψ_k = (n + ½)·2π/N_c
   (mid-count; the exact ψ when the encoder is not quantized).
2. Tilt from the accelerometer, θ_a = atan2(−f_fwd, f_up) (exact for gravity alone, see
   :func:`sensors.specific_force`).  With ``compensation`` other than "none", the estimated
   kinematic part ẍ̂ (cos(θ̂⁻+φ), sin(θ̂⁻+φ)) + h(θ̈̂, −ω²) is subtracted from (f_fwd, f_up) first
   (θ̂⁻ the tilt predicted from the last estimate and the gyro, step 3), with ẍ̂, θ̈̂ from

   - "encoder": differences of the velocity estimates, ẍ̂ = r((ψ̇̂_k − ψ̇̂_{k−1}) + (ω_k − ω_{k−1}))/T
     (the encoder's wheel acceleration: ψ̇̂ is the encoder rate of step 6, ω the gyro) and
     θ̈̂ = (ω_k − ω_{k−1})/T, low-passed with ``acceleration_filter_time_constant``;
   - "commanded_torque": the model, ẍ̂, θ̈̂ of (1)–(2) (:func:`dynamics.accelerations` with the
     plant's parameters, rotor inertia included when the profile reflects it, no resistances) at
     the estimated state (θ̂⁻, θ̇ = ω_k, ẋ = x̂̇_k) and the command u_{k−1} held over [t_{k−1}, t_k)
     — the torque the accelerometer's reading at t_k was taken under.  No differencing, no filter;
     its errors are the model's (drive friction, backlash play, the current limit: the firmware
     knows only its command).

   A raw second difference of the encoder angle is not offered as a third option: it differs from
   "encoder" only by the velocity low-pass τ_v (10 ms in the profile), which the acceleration
   low-pass τ_a dominates.
3. Tilt fusion, by ``kind``:

   - "complementary", crossover time constant τ_c (crossover frequency 1/(2πτ_c); 0.5 s →
     0.32 Hz): θ̂⁻ = θ̂_{k−1} + T(ω_k + ω_{k−1})/2, θ̂_k = αθ̂⁻ + (1 − α)θ_a, α = τ_c/(τ_c + T).
     Below the crossover θ̂ follows the accelerometer (no drift), above it the integrated gyro (no
     motion-induced error).  A constant gyro bias b gives a steady tilt error of about b·τ_c; a
     constant horizontal acceleration a without compensation a steady error of about −a/g (the
     accelerometer cannot tell it from tilt).
   - "kalman": a discrete Kalman filter on s = [θ, b] (b the gyro bias [rad/s]) with the gyro as
     input and θ_a as the measurement, see "Kalman filter" below.  The bias estimate is removed
     from the rate: θ̂̇ = ω_k − b̂_k.
4. θ̂̇ = ω_k (the gyro, already low-passed on the board; minus b̂_k with the Kalman filter).
5. x̂ = r(ψ_k + θ̂_k) (x = r(φ_rel + θ), the encoder being zero at x = 0, θ = 0).
6. x̂̇ = r(ψ̇̂_k + θ̂̇_k), with ψ̇̂ the backward difference (ψ_k − ψ_{k−1})/T or the second-order one
   (3ψ_k − 4ψ_{k−1} + ψ_{k−2})/(2T), optionally low-passed (``velocity_filter_time_constant``).
   On the first sample (``initialization``): "true_state" starts θ̂ and ψ̇̂ at the true values (and
   the Kalman filter's bias estimate at the gyro's residual bias, its covariance at the steady
   state), as if the robot had been held still before release and the filter had converged (the
   scenarios start from a tilt); "accelerometer" starts θ̂ at the accelerometer's tilt, ψ̇̂ = 0 and
   b̂ = 0 (power-up at rest).

Kalman filter
-------------
Model, per period: θ_k = θ_{k−1} + T(ω_k + ω_{k−1})/2 − T b_{k−1} + w_θ, b_k = b_{k−1} + w_b (F =
[[1, −T], [0, 1]]); measurement θ_a,k = θ_k + v (H = [1, 0]).  Noise figures from the profile's IMU
configuration at the sample rate (the firmware's design figures, used whether or not the simulated
noise is switched on):

- per-sample noise of a channel σ = ρ·√B (ρ the noise density, B the noise bandwidth: (π/2)f_c of
  the board's first-order low-pass, or the Nyquist band f_s/2 without it; exactly the sensor
  model's :class:`sensors.AnalogChannel` figure), plus the ADC's quantization, LSB²/12 with
  LSB = V_ref/(2^bits·S) (like the densities, whatever the simulation's ``quantize`` switch);
- R = (σ_acc·g₀/g)² [rad²]: the tilt noise of the forward accelerometer axis (θ_a ≈ −f_fwd/g);
  the hardware profile gives σ_acc = 7.11 mg, R = 5.1e-5 rad²;
- Q = diag((T σ_gyro)², β² T): the gyro's per-sample noise integrated over one period (σ_gyro =
  0.318 °/s in the profile), and the bias random walk β = ``gyro_bias_random_walk`` [(°/s)/√s]
  (*assumption*, 0.01 (°/s)/√s: a drift of 0.1 °/s in 100 s, the "few tenths of a °/s within a
  run" of the ADXRS613 null; the datasheet gives no random-walk figure).

Gain (``kalman_gain``): "steady_state" uses the constant gain K = P⁻Hᵀ/(HP⁻Hᵀ + R) of the
stabilizing solution P⁻ of the filter's discrete algebraic Riccati equation
P = FPFᵀ − FPHᵀ(HPHᵀ + R)⁻¹HPFᵀ + Q (computed once, by the structured doubling algorithm,
:func:`kalman_prior_covariance`); "time_varying" propagates the covariance per sample
(P⁻ = FPFᵀ + Q, update in Joseph form (I − KH)P⁻(I − KH)ᵀ + KRKᵀ, which keeps P symmetric and
positive), from P₀ = the steady-state posterior with "true_state" initialization, else
diag(R, σ_b0²) with σ_b0 = ``initial_bias_std`` [°/s].  With the profile's figures the steady gain
is K = [0.0104, −0.00244]: the tilt follows the accelerometer with an equivalent crossover
T/K₁ ≈ 0.96 s (the complementary filter's τ_c would be 0.96 s), and the bias estimate settles with
a time constant of about 3 s.

With ``kind = "passthrough"`` the estimate is the true plant state at t_k (the ideal-sensing mode;
exactly the state, bit for bit).  With every sensor effect off but the complementary filter on, the
estimate differs from the truth only by the filter's own discretization (trapezoidal integration of
θ̇, differencing for ẋ): of order T² — a test bounds it in closed loop.

Timing: the estimate of sample k is computed from the readings of sample k (direct feedthrough in
:class:`sensors.SampledSystem`), so a controller updating at t_k uses the estimate of the state at
t_k.  The command input is the controller's command held over [t_{k−1}, t_k) (the hardware model's
"command" input, read at t_k before the controller updates).
"""

import math
from dataclasses import dataclass

import numpy as np

from twmr_drake.hardware.sensors import STANDARD_GRAVITY, EncoderConfig, ImuConfig, SensorSuite
from twmr_drake.model import dynamics, scalar
from twmr_drake.model.params import TwmrParams

__all__ = [
    "EstimatorConfig",
    "StateEstimator",
    "ESTIMATOR_KINDS",
    "COMPENSATIONS",
    "KALMAN_GAINS",
    "VELOCITY_DIFFERENCES",
    "channel_noise_std",
    "kalman_noise",
    "kalman_prior_covariance",
]

ESTIMATOR_KINDS = ("complementary", "kalman", "passthrough")
COMPENSATIONS = ("none", "encoder", "commanded_torque")
KALMAN_GAINS = ("steady_state", "time_varying")
VELOCITY_DIFFERENCES = ("backward", "second_order")
INITIALIZATIONS = ("true_state", "accelerometer")


@dataclass
class EstimatorConfig:
    """The firmware's estimator (module docstring)."""

    #: "complementary", "kalman" ([θ, gyro bias]) or "passthrough" (ideal: the true state).
    kind: str = "complementary"
    #: τ_c [s] of the complementary filter (crossover at 1/(2πτ_c) Hz).
    crossover_time_constant: float = 0.5
    velocity_difference: str = "backward"  # "backward" or "second_order" difference of ψ
    velocity_filter_time_constant: float = 0.01  # τ_v [s] first-order low-pass on ψ̇̂; 0: none
    #: Kinematic acceleration subtracted from the accelerometer reading before its tilt is taken:
    #: "none", "encoder" (differences of the velocity estimates) or "commanded_torque" (the model
    #: (1)–(2) at the estimate and the held command).
    compensation: str = "none"
    #: τ_a [s] of the low-pass on ẍ̂, θ̈̂ of the "encoder" compensation.
    acceleration_filter_time_constant: float = 0.02
    #: First sample: "true_state" (the filter converged while held) or "accelerometer".
    initialization: str = "true_state"
    #: Kalman filter: "steady_state" (constant gain of the Riccati solution) or "time_varying".
    kalman_gain: str = "steady_state"
    #: β [(°/s)/√s] of the Kalman filter's gyro-bias random walk (assumption); must be > 0.
    gyro_bias_random_walk: float = 0.01
    #: σ_b0 [°/s]: the bias's initial standard deviation (time-varying gain, accelerometer start).
    initial_bias_std: float = 0.5

    def validate(self) -> "EstimatorConfig":
        for name, allowed in (
            ("kind", ESTIMATOR_KINDS),
            ("initialization", INITIALIZATIONS),
            ("velocity_difference", VELOCITY_DIFFERENCES),
            ("compensation", COMPENSATIONS),
            ("kalman_gain", KALMAN_GAINS),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"EstimatorConfig.{name} must be one of {allowed}, got {value!r}")
        for name in (
            "crossover_time_constant",
            "velocity_filter_time_constant",
            "acceleration_filter_time_constant",
            "gyro_bias_random_walk",
            "initial_bias_std",
        ):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or v < 0
            ):
                raise ValueError(f"EstimatorConfig.{name} must be a non-negative number, got {v!r}")
        if self.kind == "complementary" and self.crossover_time_constant <= 0:
            raise ValueError(
                "EstimatorConfig.crossover_time_constant must be positive for the complementary "
                "filter"
            )
        if self.kind == "kalman" and self.gyro_bias_random_walk <= 0:
            raise ValueError(
                "EstimatorConfig.gyro_bias_random_walk must be positive for the Kalman filter "
                "(with 0 the bias is unobservable noise-free and the Riccati equation has no "
                "stabilizing solution)"
            )
        return self


# ----------------------------------------------------------------------------- Kalman design
def channel_noise_std(
    noise_density: float, lowpass: bool, cutoff: float, period: float, lsb: float
) -> float:
    """σ [sensor unit] of one sampled channel: ρ√B (B = (π/2)f_c with the board's low-pass, else
    f_s/2), and the ADC's quantization LSB²/12 (``lsb`` in the sensor unit; 0: none)."""
    bandwidth = 0.5 * math.pi * cutoff if lowpass else 0.5 / period
    var = noise_density * noise_density * bandwidth + lsb * lsb / 12.0
    return math.sqrt(var)


def kalman_noise(
    imu: ImuConfig, config: EstimatorConfig, period: float, gravity: float
) -> tuple[np.ndarray, float]:
    """(Q (2×2) [rad², (rad/s)²], R [rad²]) of the Kalman filter on [θ, b] (module docstring)."""
    acc, gyr, adc = imu.accelerometer, imu.gyro, imu.adc
    volts_per_code = adc.reference_voltage / adc.full_scale  # the firmware's ADC, quantized
    sigma_acc = channel_noise_std(
        acc.noise_density,
        acc.lowpass,
        acc.lowpass_cutoff,
        period,
        volts_per_code / acc.sensitivity,
    )  # [g]
    sigma_gyro = channel_noise_std(
        gyr.noise_density,
        gyr.lowpass,
        gyr.lowpass_cutoff,
        period,
        volts_per_code / gyr.sensitivity,
    )  # [°/s]
    tilt = sigma_acc * STANDARD_GRAVITY / gravity  # [rad]
    rate = math.radians(sigma_gyro)
    beta = math.radians(config.gyro_bias_random_walk)
    Q = np.diag([(period * rate) ** 2, beta * beta * period])
    return Q, tilt * tilt


def kalman_prior_covariance(F, H, Q, R, *, tol: float = 1e-15, max_iter: int = 200) -> np.ndarray:
    """P⁻ [(n, n)]: the stabilizing solution of the filter Riccati equation
    P = FPFᵀ − FPHᵀ(HPHᵀ + R)⁻¹HPFᵀ + Q, by the structured doubling algorithm.

    The control-form DARE X = AᵀXA − AᵀXB(BᵀXB + R)⁻¹BᵀXA + Q with A = Fᵀ, B = Hᵀ; iterates
    A ← A(I + GH)⁻¹A, G ← G + A(I + GH)⁻¹GAᵀ, H ← H + Aᵀ(I + HG)⁻¹HA from A₀ = Fᵀ, G₀ = HᵀR⁻¹H,
    H₀ = Q, which converges quadratically to X (a test checks it against Drake's
    ``DiscreteAlgebraicRiccatiEquation``).  Raises ValueError if it does not converge.
    """
    F = np.atleast_2d(np.asarray(F, dtype=float))
    Hm = np.atleast_2d(np.asarray(H, dtype=float))
    Rm = np.atleast_2d(np.asarray(R, dtype=float))
    A = F.T.copy()
    G = Hm.T @ np.linalg.solve(Rm, Hm)
    X = np.asarray(Q, dtype=float).copy()
    eye = np.eye(F.shape[0])
    for _ in range(max_iter):
        W = np.linalg.inv(eye + G @ X)
        A_next = A @ W @ A
        G_next = G + A @ W @ G @ A.T
        X_next = X + A.T @ X @ W @ A
        X_next = 0.5 * (X_next + X_next.T)
        done = np.max(np.abs(X_next - X)) <= tol * max(1.0, np.max(np.abs(X_next)))
        A, G, X = A_next, 0.5 * (G_next + G_next.T), X_next
        if done:
            return X
    raise ValueError("kalman_prior_covariance: the doubling algorithm did not converge")


# ----------------------------------------------------------------------------- the estimator
#: The Kalman filter's memory entries (b̂, P₁₁, P₁₂, P₂₂) of an estimator without it.
_NO_KALMAN = (0.0, 0.0, 0.0, 0.0)


class StateEstimator:
    """The estimator as a pure-Python sampled model (float); module docstring for the equations.

    Parameters
    ----------
    params : TwmrParams
        The plant's: r (x = r(ψ + θ)), and the model (1)–(2) of the "commanded_torque"
        compensation.
    config : EstimatorConfig
    encoder : EncoderConfig
    imu : ImuConfig
        The sensor figures the firmware uses to convert codes (nominal: no bias) and to design the
        Kalman filter (noise densities).
    period : float
        T [s].
    slope : float
        φ [rad], known to the firmware (used only by the acceleration compensation).

    As a :class:`sensors.SampledSystem` model: inputs "raw" (4, :attr:`SensorSuite.raw_names`),
    "state" (4, the true state, read only in pass-through mode and on a "true_state" first sample)
    and "command" (1, the controller's command held over the last period [N·m]); outputs the
    estimate (4).
    """

    #: memory: [samples seen (≤ 3), θ̂, ω, ψ, ψ_{k−1}, ψ̇̂, ẍ̂ filtered, θ̈̂ filtered, b̂,
    #: P₁₁, P₁₂, P₂₂] (the last four: the Kalman filter's bias estimate [rad/s] and posterior
    #: covariance)
    memory_size = 12
    input_ports = (("raw", 4), ("state", 4), ("command", 1))
    output_size = 4

    def __init__(
        self,
        params: TwmrParams,
        config: EstimatorConfig,
        encoder: EncoderConfig,
        imu: ImuConfig,
        *,
        period: float,
        slope: float = 0.0,
    ):
        self.params = params
        self.config = config.validate()
        self.encoder = encoder.validate()
        self.imu = imu.validate()
        self.period = float(period)
        self.slope = float(slope)
        T = self.period
        # The firmware's conversion: the sensor suite's channels minus their (unknown) bias.
        conv = SensorSuite(params, encoder, imu, period=T, seed=0, slope=slope)
        self._accel_fwd, self._accel_up, self._gyro = conv.channels
        self._rad_per_count = 2.0 * math.pi / encoder.counts_per_wheel_turn
        self._count_offset = 0.5 if encoder.quantize else 0.0
        tc = config.crossover_time_constant
        self.alpha = tc / (tc + T) if tc > 0 else 0.0
        tv = config.velocity_filter_time_constant
        self.velocity_blend = tv / (tv + T) if tv > 0 else 0.0
        ta = config.acceleration_filter_time_constant
        self.acceleration_blend = ta / (ta + T) if ta > 0 else 0.0
        self.passthrough = config.kind == "passthrough"
        self.kalman = config.kind == "kalman"
        self.second_order = config.velocity_difference == "second_order"
        self.from_truth = config.initialization == "true_state"
        self.compensation = config.compensation
        # The compensation as switches (update() runs at every sample).
        self._compensate = self.compensation != "none"
        self._encoder_compensation = self.compensation == "encoder"
        self._model_compensation = self.compensation == "commanded_torque"
        if self.compensation == "commanded_torque":
            # (1)–(2) without resistances, replayed as straight-line float code.
            self._model_accelerations = scalar.compile_float(
                lambda th, w, u: dynamics.accelerations(params, 0.0, th, w, u, 0.0, self.slope),
                3,
                "estimator_model_accelerations",
            )
        if self.kalman:
            self.F = np.array([[1.0, -T], [0.0, 1.0]])
            self.H = np.array([[1.0, 0.0]])
            self.Q, self.R = kalman_noise(imu, config, T, params.gravity)
            prior = kalman_prior_covariance(self.F, self.H, self.Q, self.R)
            gain = prior[:, 0] / (prior[0, 0] + self.R)
            #: steady-state gain K = P⁻Hᵀ/(HP⁻Hᵀ + R) and the prior/posterior covariances
            self.steady_prior = prior
            self.steady_gain = (float(gain[0]), float(gain[1]))
            KH = np.outer(gain, [1.0, 0.0])
            eye = np.eye(2)
            self.steady_posterior = (eye - KH) @ prior @ (eye - KH).T + self.R * np.outer(
                gain, gain
            )
            self.time_varying = config.kalman_gain == "time_varying"
            self._q = (float(self.Q[0, 0]), float(self.Q[1, 1]))
            post = self.steady_posterior
            self._p_steady = (float(post[0, 0]), float(post[0, 1]), float(post[1, 1]))
            self._bias0 = math.radians(imu.gyro.bias) if self.from_truth else 0.0
            if self.from_truth:
                p0 = self.steady_posterior
            else:
                p0 = np.diag([self.R, math.radians(config.initial_bias_std) ** 2])
            self._p0 = (float(p0[0, 0]), float(p0[0, 1]), float(p0[1, 1]))

    def initial_memory(self) -> list:
        """Memory before the first sample (all zero: 'not initialized')."""
        return [0.0] * self.memory_size

    def readings(self, raw) -> tuple[float, float, float, float]:
        """(ψ [rad], f_fwd [m/s²], f_up [m/s²], ω [rad/s]) as the firmware reconstructs them."""
        psi = (raw[0] + self._count_offset) * self._rad_per_count
        f_fwd = self._accel_fwd.value(raw[1]) * STANDARD_GRAVITY
        f_up = self._accel_up.value(raw[2]) * STANDARD_GRAVITY
        omega = self._gyro.value(raw[3]) * (math.pi / 180.0)
        return psi, f_fwd, f_up, omega

    def update(self, raw, state, memory, command: float = 0.0) -> tuple[list, list]:
        """(estimate [x̂, x̂̇, θ̂, θ̂̇], next memory) at a sample; ``command`` [N·m] is the torque
        command held over the last period (read by the "commanded_torque" compensation only)."""
        if self.passthrough:
            return [float(v) for v in state], [1.0] + [0.0] * (self.memory_size - 1)
        T = self.period
        r = self.params.wheel_radius
        psi, f_fwd, f_up, omega = self.readings(raw)
        n = memory[0]
        bias = memory[8]
        p11, p12, p22 = memory[9], memory[10], memory[11]
        if n < 0.5:  # first sample
            if self.from_truth:
                # As if held still until release: the filter has converged on the true tilt.
                theta = float(state[2])
                psidot = float(state[1]) / r - float(state[3])
            else:  # at rest: tilt from the accelerometer
                theta = math.atan2(-f_fwd, f_up)
                psidot = 0.0
            xdd = tdd = 0.0
            if self.kalman:
                bias = self._bias0
                p11, p12, p22 = self._p0
        else:
            theta_prev, omega_prev, psi_prev, psi_prev2, psidot_prev = (
                memory[1],
                memory[2],
                memory[3],
                memory[4],
                memory[5],
            )
            if self.second_order and n > 1.5:
                raw_rate = (3.0 * psi - 4.0 * psi_prev + psi_prev2) / (2.0 * T)
            else:
                raw_rate = (psi - psi_prev) / T
            b = self.velocity_blend
            psidot = b * psidot_prev + (1.0 - b) * raw_rate if b else raw_rate
            predicted = theta_prev + 0.5 * T * (omega + omega_prev)
            if self.kalman:
                predicted -= T * bias
            xdd = tdd = 0.0
            if self._encoder_compensation:
                xdd, tdd = memory[6], memory[7]
                ba = self.acceleration_blend
                xdd_raw = r * ((psidot - psidot_prev) + (omega - omega_prev)) / T
                tdd_raw = (omega - omega_prev) / T
                xdd = ba * xdd + (1.0 - ba) * xdd_raw
                tdd = ba * tdd + (1.0 - ba) * tdd_raw
            elif self._model_compensation:
                rate = omega - bias if self.kalman else omega
                xdd, tdd = self._model_accelerations(predicted, rate, float(command))
            if self._compensate:
                h = self.imu.height
                th_phi = predicted + self.slope
                f_fwd -= xdd * math.cos(th_phi) + h * tdd
                f_up -= xdd * math.sin(th_phi) - h * omega * omega
            tilt = math.atan2(-f_fwd, f_up)
            if self.kalman:
                theta, bias, p11, p12, p22 = self._kalman_update(
                    predicted, bias, tilt, p11, p12, p22
                )
            else:
                theta = self.alpha * predicted + (1.0 - self.alpha) * tilt
        rate = omega - bias if self.kalman else omega
        estimate = [r * (psi + theta), r * (psidot + rate), theta, rate]
        prev_psi = memory[3] if n > 0.5 else psi
        new = [min(n + 1.0, 3.0), theta, omega, psi, prev_psi, psidot, xdd, tdd]
        if not self.kalman:
            new += _NO_KALMAN
        elif self.time_varying:
            new += [bias, p11, p12, p22]
        else:  # the constant steady-state posterior (P is not propagated)
            new += [bias, *self._p_steady]
        return estimate, new

    def _kalman_update(self, predicted, bias, tilt, p11, p12, p22):
        """One measurement update of the [θ, b] filter at the predicted state; (θ̂, b̂, P)."""
        innovation = tilt - predicted
        if not self.time_varying:
            k1, k2 = self.steady_gain
            return predicted + k1 * innovation, bias + k2 * innovation, p11, p12, p22
        T = self.period
        R = self.R
        # prior P⁻ = F P Fᵀ + Q, F = [[1, −T], [0, 1]]
        m11 = p11 - 2.0 * T * p12 + T * T * p22 + self._q[0]
        m12 = p12 - T * p22
        m22 = p22 + self._q[1]
        s = m11 + R
        k1, k2 = m11 / s, m12 / s
        # Joseph form (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ, H = [1, 0]
        a = 1.0 - k1
        n11 = a * a * m11 + k1 * k1 * R
        n12 = a * (m12 - k2 * m11) + k1 * k2 * R
        n22 = m22 - 2.0 * k2 * m12 + k2 * k2 * m11 + k2 * k2 * R
        return predicted + k1 * innovation, bias + k2 * innovation, n11, n12, n22

    # --------------------------------------------------------------- SampledSystem interface
    def step(self, k, values) -> list:
        """values = [raw (4), state (4), command, memory] → [estimate (4), memory]."""
        est, new = self.update(values[0:4], values[4:8], values[9:], values[8])
        return est + new

    def step_nonfloat(self, values) -> list:
        """Non-float scalars: the ideal estimate (the true state)."""
        return list(values[4:8])
