"""Motor driver, motor and gearbox between the controller's torque command and the plant's "torque"
input.

Chain (Section II of the paper): the controller's command u [N·m at the wheel] → DEC 70/10 driver
in torque (current) mode, current command i = u/(ηNk_t) limited to ±I_max, optional first-order
current loop → Maxon EC-i 40 (k_t = 16.9 mN·m/A) with its rotor inertia → 132:1 gearbox (η = 80 %)
with friction and backlash → wheels.  What the plant's "torque" input receives is the torque
transmitted through the gear teeth, +τ on the wheels and −τ on the body (the motor housing is the
body).

Figures (paper unless marked *assumption*)
------------------------------------------
- k_t = 16.9 mN·m/A, N = 132, η = 0.8.  The efficiency is taken as a constant torque ratio, in both
  power directions (*assumption*); the driver scales its current command by the same ηNk_t, so an
  unsaturated command reaches the wheel as it is and η only sets the limit.
- I_max = 10 A: the DEC 70/10's continuous current (*assumption*; the driver's peak limit is
  higher, the limit it was set to is not reported).  Wheel-torque limit
  ηNk_t·I_max = 0.8·132·0.0169·10 = 17.85 N·m, below the FLC's largest rule output
  (n₁ = 23.8 N·m, Section IV-B).
- Current loop τ_i (*assumption*, e.g. 0.5 ms).  Implemented exactly in the mean, without
  continuous state (a 0.5 ms pole would force 0.1 ms integrator steps): the command is constant
  between samples, so the current relaxes as i(t) = u_k + (i_k − u_k)e^{−(t−t_k)/τ_i}; the plant
  receives its *mean* over the period, u_k + (i_k − u_k)(τ_i/T)(1 − e^{−T/τ_i}) (the same impulse),
  and i_{k+1} is kept exactly.
- Rotor inertia J_r = 24.2 g·cm² (*assumption*: the EC-i 40 variants span about 24–45 g·cm²
  depending on power and winding; the gearhead's own inertia is ignored).  Reflected to the wheel
  shaft: J = J_r N² = 24.2e-7·132² = 0.0422 kg·m², eight times I_w = 0.005 kg·m².  The rotor spins
  at N(ẋ/r − θ̇) relative to the body; its kinetic energy ½J(ẋ/r − θ̇)² (the 1/N cross term with θ̇
  and the rotor's ½J_rθ̇² are neglected) adds J/r² to a, −J/r to b and J to c of (1)–(2)
  (:attr:`TwmrParams.reflected_rotor_inertia`).
- Backlash 2β = 1° at the output shaft (*assumption*: the order of a planetary gearhead's no-load
  backlash, GP 42 C class), i.e. ±0.5 mm of wheel travel.
- Drive friction τ_r,m (viscous + Coulomb + Stribeck stiction, :class:`ResistanceModel`), acting
  on the rotor's rate relative to the body (at the motor, where it is).

Driver and motor: the voltage (back-EMF) limit (``limit_voltage``)
------------------------------------------------------------------
The current the driver can force through the winding obeys, with ω_m = N(ẋ/r − θ̇) the motor's
speed relative to its housing (the body) and the inductance ignored,

    R·i + k_e·ω_m = v,   v ∈ [−V, V],   |i| ≤ I_max,

so the wheel torque lies in the envelope (:func:`torque_envelope`, g = ηNk_t)

    τ_hi(ω_m) = g·clip((V − k_e ω_m)/R, −I_max, I_max),  τ_lo(ω_m) = g·clip((−V − k_e ω_m)/R, …)

and the driver delivers the command clipped into it.  Driving (ω_m ≥ 0, u > 0): g·I_max up to the
corner speed ω_c = (V − R·I_max)/k_e, then falling linearly, g(V − k_e ω_m)/R, to zero at the
no-load speed ω₀ = V/k_e.  The driver is taken as the paper says, four-quadrant (an H-bridge with
complementary PWM: any mean voltage in [−V, V]), so:

- *braking* (the command opposes the motion, the motor back-driven by gravity or a push below ω₀):
  the bridge reverses the voltage and the back EMF adds to it; the braking current is limited by
  (V + k_e|ω_m|)/R and by I_max — with these figures V/R = 97.6 A, so braking reaches I_max at
  every speed;
- *overspeed* (|ω_m| > ω₀, e.g. the body knocked over by a push): even the full command in the
  direction of motion leaves R·i = V − k_e ω_m < 0, so the motor brakes as a generator, with the
  current (V − k_e ω_m)/R regenerated into the supply, capped at I_max (the driver's current
  limit taken to bound the current in every quadrant; *assumption*: a real driver might trip).

The law is part of the continuous C++ law (:func:`drivetrain_torque`, :func:`motor_torque`) since
ω_m varies within a period; the sampled logic mirrors it (the contact gate at the start and end
rates of the period, the rotor's free flight with the rate-dependent torque, the current i_{k+1}
at the end-of-period rate).  With the current loop (τ_i) the mean u_t + (i_k − u_t)·c of the
envelope-clipped target u_t is clipped into the envelope again: the voltage limit acts at once
(*approximation*: the clip of the mean is not the mean of the clipped exponential; they differ by
at most c·|i_k − u_t|, c = 0.05 for τ_i = 0.5 ms), and i_{k+1} relaxes towards the target at the
end-of-period rate.  On the voltage-limited part the torque falls by ηN²k_t k_e/R = 39.8 N·m·s/rad
at the wheel shaft (the motor's electrical damping: a time constant of about 1 ms with the reflected
rotor inertia), which the error-controlled integrator resolves (about 8 % more CPU per run).

Figures (the hardware profile's; docs/hardware-model.md, "Motor and driver"):

- k_e = k_t = 0.0169 V·s/rad (SI; it follows from the paper's k_t; speed constant 565 rpm/V).
- V = 9.76 V (*assumption*): the largest mean winding voltage, chosen so that the no-load wheel
  speed r·V/(k_e N) = 0.350 m/s is the paper's maximum wheel speed, about 0.35 m/s (Section IV-A,
  the range m₂); 5515 rpm at the motor.  E.g. a 12 V battery at about 81 % maximum PWM duty; the
  DEC 70/10 is rated for up to 70 V (its name, as for the DEC 50/5), a 24 V supply at full duty
  would give 0.86 m/s.
- R = 0.1 Ω (*assumption*): winding phase to phase plus bridge and cables.  Winding-only estimates
  for k_t = 16.9 mN·m/A, with R ∝ k_t² within one motor size: 0.034 Ω from an EC-i 40 48 V
  winding (0.994 Ω, 91 mN·m/A), 0.27 Ω from the maxon EC 40 120 W table (14.2 mN·m/A, 0.191 Ω;
  19.1 mN·m/A, 0.349 Ω).  The corner speed is then at 1 − R·I_max/V = 90 % of ω₀.
- The inductance is ignored: L/R ≈ 0.2 ms (EC 40 120 W, 0.0439 mH / 0.191 Ω) to 1 ms (the EC-i 40
  48 V winding, 0.995 mH / 0.994 Ω; L/R does not depend on the winding), ≪ T = 10 ms and of the
  order of the current loop's τ_i, which is modelled.
- The driver's class: maxon's DEC amplifiers (DEC 24/1, DEC 50/5, DEC Module 50/5, per their
  operating instructions) are *1-quadrant* EC amplifiers; maxon's 4-Q EC amplifier of this size is
  the DES 70/10.  The model follows the paper's "four-quadrant"; a 1-Q driver with a direction
  input drives either way (quadrants I and III) but gives no braking torque while the motor turns
  the other way (not modelled).

How much the reflected inertia changes the model and the LQR design
-------------------------------------------------------------------
J = 0.0422 kg·m², flat ground, computed by
:func:`~twmr_drake.analysis.hardware_effects.reflected_inertia_lqr_change` with
:func:`design.design_lqr` on ``TwmrParams(reflected_rotor_inertia=J)``:
a: 3.932 → 10.52 kg; b(0): 0.208 → −0.319 kg·m (changes sign); c: 0.0540 → 0.0962 kg·m².
A[1,2] = ∂ẍ/∂θ: −2.508 → +0.715 m/s² per rad; A[3,2] = ∂θ̈/∂θ: 47.41 → 23.58 s⁻²;
B = [5.221, −38.60] → [0.971, −7.176] (the torque is 5× less effective); open-loop poles ±6.886 →
±4.856 rad/s.  LQR (Q = diag(100, 0.1, 900, 1), R = 1): k = [−10, −13.22, −35.34, −3.450] →
[−10, −13.77, −40.31, −5.307]; the fast closed-loop pair moves from −31.3 ± 13.5j to −11.5 ± 9.1j
(the slow pair −0.82 ± 0.79j hardly moves).  The paper's gains stay stable on the 100 Hz ZOH model
with J (spectral radius 0.99178 → 0.99118 for the LQR gains; 0.99996 → 0.99998 for the
experimental [−10, −0.5, −35, −1.5]: as marginal as without).  So the rotor dominates the inertia
the motor sees (J against the wheel side's 1/(∂ψ̈/∂τ) = 0.0096 kg·m²) and the paper's model, which
leaves it out, overstates the control authority fivefold.

Gearbox backlash: a hybrid model with sample-rate mode logic (why not a stiff spring)
-----------------------------------------------------------------------------------
The rotor (inertia J, angle ψ_m relative to the body, in wheel-shaft units) drives the wheel side
(angle ψ_w = x/r − θ) through a play of total width 2β: δ = ψ_m − ψ_w ∈ [−β, β].

* *Engaged* on face f = ±1 (δ = fβ) and pushing: rotor and wheel side move rigidly together.  The
  plant carries the rotor (``reflected_rotor_inertia`` = J, see
  :func:`hardware.system.resolve_plant_config`), so the plant simply receives the torque driving
  the rotor, d = u_m − τ_f + τ_x (motor torque, drive friction, momentum-transfer torque).  The
  tooth torque is then (d − Jα)/(1 + Jβ') (α = ψ̈_w of the rotor-free plant at zero torque,
  β' = ∂ψ̈_w/∂τ — :func:`rigid_coupling_torque`; a test checks the rotor-free plant driven by it
  equals the rotor-carrying plant driven by d).  Contact holds while f·(d − Jα) > 0.
* *In the play* (|δ| < β, or separating): no tooth torque.  The plant receives Jα(x), the torque
  that accelerates its rotor together with the rotor-free wheel side, so that the wheel side moves
  exactly as if the rotor were not there ((M + Jeeᵀ)M⁻¹f = f + eJα); the rotor itself moves freely,
  Jψ̈_m = u_m − τ_f(ψ̇_m), integrated in the per-sample Python callback (RK4 substeps).
* The plant's input is continuous at a separation (d = Jα there): for f = +1 it is max(d, Jα), for
  f = −1 min(d, Jα), for f = 0 Jα — evaluated continuously in C++ (a SymbolicVectorSystem).  α is
  computed at each sample with :func:`dynamics.accelerations` (the plant's own equations) and passed
  as its first-order expansion in (ẋ, θ, θ̇, F) for a period that starts in the play (held while
  engaged, where it only places a separation): the expansion is linear, cheap to evaluate at every
  derivative, where the full trigonometric expression is not, and its error is second order
  (energy drift below 1e-6 J per period at 5 rad/s, a test).
* *Impact*: when the rotor reaches a face, rotor and wheel side lock (plastic impact); the rotor's
  excess momentum p = J(ψ̇_m − ψ̇_w) goes to the coupled system as τ_x = p/T over the next period.
  Momentum is conserved exactly and the energy lost is about the plastic loss ½J_rel Δω² (a test
  checks that E never grows and that it is conserved between impacts).
* Mode changes are resolved at the sample instants: a gap closing is detected at the first sample
  after it closes (traversal time quantized to T); a separation inside a period is located by linear
  interpolation of the tooth torque between the samples.

Why not a compliant model (a stiff spring–damper with the dead zone and the rotor as continuous
state): its 100–300 Hz contact mode and the impacts force the integrator into steps far below the
sample period.  The hybrid model keeps the plant's input smooth between samples, so the integrator
takes about the steps of the nominal loop.  Its price: events on the sample grid (errors of order T
in traversal and impact times; the momentum hand-over spread over one period instead of a stiff
contact's few milliseconds), and no gear-mesh vibration above the sample rate.

Drive friction is applied by this drive train (on the rotor): its viscous part continuously, its
Coulomb + stiction part (``sampled_friction``, default) held over each period at its value at t_k —
explicit in time, stable while T(τ_c + τ_s)/(εJ_eff) < 2 (0.58 with the hardware profile, engaged,
J_eff = 0.052 kg·m²) — because the smooth sign tanh(ω/ε) evaluated continuously makes the
error-controlled integrator resolve the ±ε band every time the wheel reverses.
"""

import math
from dataclasses import dataclass

import numpy as np
import pydrake.math as pm
from pydrake.symbolic import Expression, MakeVectorVariable
from pydrake.systems.primitives import SymbolicVectorSystem

from twmr_drake.errors import HardwareConfigError
from twmr_drake.model import dynamics, scalar
from twmr_drake.model.params import ResistanceModel, TwmrParams, validate_positive

__all__ = [
    "DRIVE_MEMORY_FIELDS",
    "MAX_ROTOR_SUBSTEPS",
    "MotorConfig",
    "GearboxConfig",
    "drive_friction",
    "torque_envelope",
    "motor_torque",
    "rigid_coupling_torque",
    "DrivetrainLogic",
    "drivetrain_torque",
    "make_drivetrain_output",
]


@dataclass
class MotorConfig:
    """Driver (DEC 70/10, torque mode), motor (EC-i 40) and gear ratio (module docstring)."""

    torque_constant: float = 0.0169  # k_t [N·m/A] (paper)
    gear_ratio: float = 132.0  # N (paper)
    efficiency: float = 0.8  # η (paper); a constant torque ratio
    limit_current: bool = True  # the driver's current limit on/off
    current_limit: float = 10.0  # I_max [A] (assumption: DEC 70/10 continuous)
    current_time_constant: float = 0.0  # τ_i [s] of the current loop; 0: none
    rotor_inertia: float = 24.2e-7  # J_r [kg·m²] (assumption, 24.2 g·cm²)
    reflect_rotor_inertia: bool = True  # include J = J_r N² at the wheel shaft
    #: The driver's voltage limit on/off: |R·i + k_e·ω_m| ≤ V (back EMF; module docstring).
    limit_voltage: bool = False
    #: V [V]: the largest mean voltage the driver puts across the winding (assumption, chosen so
    #: that the no-load wheel speed is the paper's 0.35 m/s; module docstring).
    voltage: float = 9.76
    #: R [Ω]: terminal resistance of the drive circuit, winding phase to phase + bridge + cables
    #: (assumption; module docstring).
    resistance: float = 0.1

    def validate(self) -> "MotorConfig":
        for name in ("torque_constant", "gear_ratio", "efficiency"):
            _check(name, getattr(self, name), positive=True)
        if self.efficiency > 1:
            raise ValueError(f"MotorConfig.efficiency must be in (0, 1], got {self.efficiency!r}")
        _check("current_limit", self.current_limit, positive=True)
        _check("current_time_constant", self.current_time_constant)
        _check("rotor_inertia", self.rotor_inertia)
        _check("voltage", self.voltage, positive=True)
        _check("resistance", self.resistance, positive=True)
        return self

    @property
    def back_emf_constant(self) -> float:
        """k_e [V·s/rad] = k_t in SI units (the same flux linkage; [V·s/rad] = [N·m/A])."""
        return self.torque_constant

    @property
    def no_load_speed(self) -> float:
        """ω₀ = V/k_e [rad/s] of the motor: the speed at which the driver's voltage meets the back
        EMF and no current, hence no torque, is left (577.5 rad/s = 5515 rpm with the profile)."""
        return self.voltage / self.back_emf_constant

    @property
    def no_load_wheel_rate(self) -> float:
        """ω₀/N [rad/s]: the no-load rate of the wheel relative to the body (4.375 rad/s)."""
        return self.no_load_speed / self.gear_ratio

    def no_load_wheel_speed(self, wheel_radius: float) -> float:
        """r·ω₀/N [m/s]: the wheel speed at the no-load speed with the body upright and still
        (0.350 m/s for r = 0.08 m with the profile)."""
        return wheel_radius * self.no_load_wheel_rate

    @property
    def stall_torque(self) -> float:
        """ηNk_t·V/R [N·m at the wheel]: the torque of the voltage alone at standstill (unbounded by
        the current limit: 174 N·m with the profile, far above ηNk_t·I_max)."""
        return self.wheel_torque_per_amp * self.voltage / self.resistance

    @property
    def back_emf_damping(self) -> float:
        """ηN²k_t k_e/R [N·m·s/rad at the wheel shaft]: how fast the voltage-limited torque falls
        with the relative wheel rate (39.8 N·m·s/rad with the profile)."""
        n = self.gear_ratio
        return (
            self.efficiency
            * n
            * n
            * self.torque_constant
            * self.back_emf_constant
            / (self.resistance)
        )

    @property
    def wheel_torque_per_amp(self) -> float:
        """ηNk_t [N·m/A] at the wheel."""
        return self.efficiency * self.gear_ratio * self.torque_constant

    @property
    def torque_limit(self) -> float | None:
        """ηNk_t I_max [N·m] at the wheel (17.85 N·m at 10 A); None if ``limit_current`` is off."""
        return self.wheel_torque_per_amp * self.current_limit if self.limit_current else None

    @property
    def reflected_inertia(self) -> float:
        """J = J_r N² [kg·m²] at the wheel shaft (0 unless ``reflect_rotor_inertia``)."""
        return self.rotor_inertia * self.gear_ratio**2 if self.reflect_rotor_inertia else 0.0


@dataclass
class GearboxConfig:
    """Gearbox backlash (the drive friction, stiction included, is the drive ResistanceModel)."""

    backlash: bool = False  # model the play (needs the rotor inertia)
    backlash_width: float = math.radians(1.0)  # 2β [rad] total play at the wheel shaft (assumption)
    #: δ(0)/β in [−1, 1]: where the rotor starts in the play (±1: on a face).
    initial_position: float = 0.0
    #: Hold the Coulomb + stiction torque over each period (see the module docstring).
    sampled_friction: bool = True

    def validate(self) -> "GearboxConfig":
        _check("backlash_width", self.backlash_width, owner="GearboxConfig")
        if not -1.0 <= self.initial_position <= 1.0:
            raise ValueError(
                f"GearboxConfig.initial_position must be in [-1, 1], got {self.initial_position!r}"
            )
        return self

    @property
    def half_width(self) -> float:
        """β [rad] (0 without backlash)."""
        return 0.5 * self.backlash_width if self.backlash else 0.0


def _check(name, value, *, owner="MotorConfig", positive=False):
    return validate_positive(owner, name, value, allow_zero=not positive)


# ------------------------------------------------------------------------- driver and motor
def _clip(x, lower, upper):
    """min(max(x, lower), upper) for lower ≤ upper: Python comparisons on floats, numpy's on float
    arrays, Drake's own min/max nodes otherwise (each argument then appears once in the expression
    tree, where ``scalar.clip``'s if-then-else repeats it)."""
    if isinstance(x, float) and isinstance(lower, float) and isinstance(upper, float):
        return lower if x < lower else (upper if x > upper else x)
    if scalar.is_array(x):  # float arrays (the batch evaluator): elementwise
        return np.minimum(np.maximum(x, lower), upper)
    return pm.min(pm.max(x, lower), upper)


def torque_envelope(motor: MotorConfig, rate):
    """(τ_lo, τ_hi) [N·m at the wheel]: the torques the driver can give at the relative wheel rate
    ``rate`` = ψ̇ = ẋ/r − θ̇ [rad/s] (the motor turns at ω_m = Nψ̇ relative to its housing, the body).

    Scalar-generic.  With ``limit_voltage``: the current i satisfies R·i + k_e·ω_m ∈ [−V, V] and
    |i| ≤ I_max (an H-bridge with complementary PWM: any mean terminal voltage in [−V, V]; the
    current limit bounds the current in every quadrant), so with g = ηNk_t

        τ_hi = g·clip((V − k_e ω_m)/R, −I_max, I_max),
        τ_lo = g·clip((−V − k_e ω_m)/R, −I_max, I_max).

    Without it: (−gI_max, gI_max), or (None, None) without the current limit either.
    """
    lim = motor.torque_limit
    if not motor.limit_voltage:
        return (None, None) if lim is None else (-lim, lim)
    stall = motor.stall_torque  # gV/R
    emf = motor.back_emf_damping * rate  # g·k_e·ω_m/R
    upper = stall - emf
    lower = -stall - emf
    if lim is not None:
        upper = _clip(upper, -lim, lim)
        lower = _clip(lower, -lim, lim)
    return lower, upper


def motor_torque(motor: MotorConfig, command, current, rate, current_mean: float):
    """The mean motor torque [N·m at the wheel] over a period at the relative wheel rate ``rate``.

    ``command`` u [N·m] the held command, ``current`` i_k [N·m] the current at the period's start
    (as a wheel torque), ``current_mean`` c = (τ_i/T)(1 − e^{−T/τ_i}) (0: no current loop lag).
    The driver's target is u clipped into :func:`torque_envelope` (u_t); the loop's mean is
    u_t + (i_k − u_t)·c, clipped into the envelope again when ``limit_voltage`` (the voltage limit
    acts at once: the winding's L/R is far below T and is not modelled).  Scalar-generic.
    """
    lower, upper = torque_envelope(motor, rate)
    if not motor.limit_voltage:  # the current limit alone: a constant clip
        u_sat = scalar.clip(command, lower, upper) if lower is not None else command
        return u_sat + (current - u_sat) * current_mean if current_mean else u_sat
    target = _clip(command, lower, upper)
    if not current_mean:
        return target
    return _clip(target + (current - target) * current_mean, lower, upper)


# ------------------------------------------------------------------------- friction and coupling
def drive_friction(resistance: ResistanceModel | None, rate):
    """τ_f(ω) [N·m]: the drive friction magnitude with the sign of ω (scalar-generic).

    b·ω + (τ_c + τ_s·exp(−(ω/ω_s)²))·sgn_ε(ω), :meth:`ResistanceModel.torque`.
    """
    if resistance is None or resistance.is_zero:
        return 0.0
    return resistance.torque(rate)


def rigid_coupling_torque(
    params: TwmrParams,
    inertia: float,
    velocity,
    angle,
    angular_velocity,
    drive,
    **forces,
):
    """The tooth torque τ [N·m] with the rotor (reflected inertia J [kg·m²]) locked to the wheel.

    τ = (drive − Jα)/(1 + Jβ'), α = ψ̈_w of the rotor-free plant (``params`` without J) at zero
    torque, β' = ∂ψ̈_w/∂τ; ``drive`` [N·m] = motor torque − friction (+ momentum-transfer torque) on
    the rotor.  ``forces``: ``push_force``, ``slope``, ``rolling_resistance`` as for
    :func:`~twmr_drake.model.dynamics.accelerations`.  Scalar-generic.
    """
    if not inertia:
        return drive
    r = params.wheel_radius
    xdd0, tdd0 = dynamics.accelerations(params, velocity, angle, angular_velocity, 0.0, **forces)
    g1, g2 = dynamics.input_gains(params, angle, forces.get("slope", 0.0))
    alpha = xdd0 / r - tdd0
    gain = g1 / r - g2
    return (drive - inertia * alpha) / (1.0 + inertia * gain)


# ----------------------------------------------------------------------------- the sampled logic
#: The most RK4 substeps per sample of the rotor's free flight (the shipped profile needs 2-11).
MAX_ROTOR_SUBSTEPS = 10_000


class DrivetrainLogic:
    """The per-sample part of the drive train (current loop, backlash modes, rotor free flight).

    Float only.  The plant carries the rotor (``params.reflected_rotor_inertia`` = J, the *engaged*
    model); the continuous C++ part (:func:`drivetrain_torque`) reads this logic's memory.  Memory
    layout (indices are class constants): [initialized, current i_k (as wheel torque) [N·m], face f
    (−1/0/+1), τ_x [N·m], δ [rad], ψ̇_m [rad/s], x, ẋ, θ, θ̇ at t_k, α_k [rad/s²], τ_c,k [N·m], c₀,
    g_v, g_θ, g_w, g_F] with α_k = ψ̈_w of the rotor-free plant at zero tooth torque, τ_c,k the
    Coulomb + stiction part of the drive friction (held over the period when
    ``gearbox.sampled_friction``), and the expansion α ≈ c₀ + g_v ẋ + g_θ θ + g_w θ̇ + g_F F the C++
    part evaluates over the period (first order about the sample when the period starts in the
    play, α_k held while engaged).

    As a :class:`sensors.SampledSystem` model: inputs "state" (4, the plant's), "disturbance" (1,
    push [N]) and "command" (1, the controller's held torque command [N·m]); no outputs besides
    memory.

    Parameters
    ----------
    params : TwmrParams
        The plant's parameters; ``reflected_rotor_inertia`` must equal ``motor.reflected_inertia``.
    motor : MotorConfig
    gearbox : GearboxConfig
    drive_resistance : ResistanceModel or None
        τ_r,m, applied here (on the rotor) — the plant must then have none.
    period : float
        T [s].
    slope : float
        φ [rad].
    rolling_resistance : ResistanceModel or None
        The plant's τ_r,w law (it enters α).
    plant_drive_resistance : ResistanceModel or None
        A τ_r,m law the plant applies itself (when the profile leaves the scenario's in the plant);
        it enters α like the plant's other forces.
    """

    I_CURRENT, I_FACE, I_TRANSFER, I_GAP, I_ROTOR_RATE, I_ALPHA, I_FRICTION = 1, 2, 3, 4, 5, 10, 11
    I_ALPHA_LINEAR = slice(12, 17)  # α ≈ c₀ + g_v ẋ + g_θ θ + g_w θ̇ + g_F F over the period
    memory_size = 17
    input_ports = (("state", 4), ("disturbance", 1), ("command", 1))
    output_size = 0

    def __init__(
        self,
        params: TwmrParams,
        motor: MotorConfig,
        gearbox: GearboxConfig,
        *,
        period: float,
        drive_resistance: ResistanceModel | None = None,
        slope: float = 0.0,
        rolling_resistance: ResistanceModel | None = None,
        plant_drive_resistance: ResistanceModel | None = None,
    ):
        self.motor = motor.validate()
        if plant_drive_resistance is not None and plant_drive_resistance.is_zero:
            plant_drive_resistance = None
        self.plant_drive_resistance = plant_drive_resistance
        self.gearbox = gearbox.validate()
        self.period = float(period)
        self.slope = float(slope)
        if drive_resistance is not None and drive_resistance.is_zero:
            drive_resistance = None
        if rolling_resistance is not None and rolling_resistance.is_zero:
            rolling_resistance = None
        self.drive_resistance = drive_resistance
        self.rolling_resistance = rolling_resistance
        self.inertia = motor.reflected_inertia
        if abs(params.reflected_rotor_inertia - self.inertia) > 1e-12 * max(1.0, self.inertia):
            raise ValueError(
                "the plant's reflected_rotor_inertia "
                f"({params.reflected_rotor_inertia!r} kg*m^2) must equal the motor's J_r*N^2 "
                f"({self.inertia!r} kg*m^2): build the plant with hardware.resolve_plant_config()"
            )
        self.params = params
        self.free_params = params.replace(reflected_rotor_inertia=0.0)  # the rotor-free wheel side
        self.beta = gearbox.half_width
        if self.beta > 0 and self.inertia <= 0:
            raise ValueError(
                "gearbox backlash needs the rotor inertia: set motor.rotor_inertia > 0 and "
                "motor.reflect_rotor_inertia = true"
            )
        self.torque_limit = motor.torque_limit
        self.limit_voltage = bool(motor.limit_voltage)
        self._stall_torque = motor.stall_torque  # ηNk_t·V/R
        self._emf_damping = motor.back_emf_damping  # ηN²k_t k_e/R
        tau = motor.current_time_constant
        T = self.period
        if tau > 0:
            self.current_decay = math.exp(-T / tau)  # i_{k+1} − u_k = (i_k − u_k)·decay
            # mean over the period = u_k + (i_k − u_k)·current_mean
            self.current_mean = (tau / T) * (1.0 - self.current_decay)
        else:
            self.current_decay = 0.0
            self.current_mean = 0.0
        fr = drive_resistance
        slope_f = 0.0
        if fr is not None:
            slope_f = fr.viscous + (
                fr.coulomb / fr.regularization if fr.regularization > 0 else 0.0
            )
        if fr is not None and fr.stiction:
            eps = fr.regularization if fr.regularization > 0 else 0.01
            slope_f += fr.stiction / eps
        self._frictionless = fr is None
        self.viscous = fr.viscous if fr is not None else 0.0
        self._dry = ResistanceModel(  # the Coulomb + stiction part
            0.0,
            fr.coulomb if fr is not None else 0.0,
            fr.regularization if fr is not None else 0.01,
            fr.stiction if fr is not None else 0.0,
            fr.stribeck_velocity if fr is not None else 0.05,
        )
        self._has_dry = self._dry.has_dry
        self.sampled_friction = bool(gearbox.sampled_friction)
        self._fast_friction = self._make_float_friction(self.viscous)
        self._fast_dry = self._make_float_friction(0.0)
        # α and β' of the rotor-free plant, replayed as straight-line float code (the same numbers
        # as the laws above, which call dynamics.accelerations / input_gains: compile_float).
        self._free_acceleration = scalar.compile_float(
            self._free_acceleration_law, 4, "free_acceleration"
        )
        self._input_gain = scalar.compile_float(self._input_gain_law, 1, "input_gain")
        # RK4 substeps for the rotor's free flight: h·(friction slope)/J ≤ 1 (RK4 is stable to
        # 2.78).
        self.substeps = (
            max(1, int(math.ceil(T * slope_f / self.inertia))) if self.inertia > 0 else 1
        )
        # With the voltage limit the motor torque falls with the rotor rate too (slope ηN²k_t k_e/R,
        # 39.8 N·m·s/rad: a 1 ms time constant with J): more substeps where it binds.  It does not
        # bind for |ψ̇| ≤ ψ̇_c, the corner rate where (V − k_e Nψ̇)/R = I_max (0 without the current
        # limit: then it binds everywhere).
        self.voltage_substeps = self.substeps
        self.corner_rate = 0.0
        if self.limit_voltage and self.inertia > 0:
            slope_v = slope_f + motor.back_emf_damping
            self.voltage_substeps = max(1, int(math.ceil(T * slope_v / self.inertia)))
            if self.torque_limit is not None:
                self.corner_rate = max(
                    0.0, (motor.stall_torque - self.torque_limit) / motor.back_emf_damping
                )
        worst = max(self.substeps, self.voltage_substeps)
        if worst > MAX_ROTOR_SUBSTEPS:  # the per-sample Python loop would take hours
            raise HardwareConfigError(
                f"drive train: the rotor's free flight needs {worst} RK4 substeps per sample, "
                f"more than {MAX_ROTOR_SUBSTEPS} (friction slope over rotor inertia "
                f"{self.inertia:g} kg*m^2 too steep): raise motor.rotor_inertia or "
                "drive_resistance.regularization"
            )

    def _make_float_friction(self, viscous: float):
        """A float-only closure equal to :func:`drive_friction` (``math``, no scalar dispatch)."""
        coulomb, eps = self._dry.coulomb, self._dry.regularization
        stiction, stribeck = self._dry.stiction, self._dry.stribeck_velocity
        tanh, exp = math.tanh, math.exp

        if eps > 0:

            def sgn(w):
                return tanh(w / eps)
        else:

            def sgn(w):
                return 1.0 if w > 0 else (-1.0 if w < 0 else 0.0)

        if stiction:

            def friction(w):
                z = w / stribeck
                return viscous * w + (coulomb + stiction * exp(-z * z)) * sgn(w)
        elif coulomb:

            def friction(w):
                return viscous * w + coulomb * sgn(w)
        else:

            def friction(w):
                return viscous * w

        return friction

    # ---------------------------------------------------------------- pieces
    def clip(self, u: float) -> float:
        """The driver's current limit, as a wheel torque [N·m]."""
        lim = self.torque_limit
        if lim is None:
            return u
        return -lim if u < -lim else (lim if u > lim else u)

    def envelope(self, rate: float) -> tuple[float, float]:
        """:func:`torque_envelope` at the rotor rate ``rate`` [rad/s] (float, voltage limit on; the
        same arithmetic as the law's)."""
        emf = self._emf_damping * rate
        upper = self._stall_torque - emf
        lower = -self._stall_torque - emf
        lim = self.torque_limit
        if lim is not None:
            upper = -lim if upper < -lim else (lim if upper > lim else upper)
            lower = -lim if lower < -lim else (lim if lower > lim else lower)
        return lower, upper

    def motor_torque(self, command: float, current: float, rate: float) -> float:
        """Mean motor torque [N·m] over a period at the rotor rate ``rate`` [rad/s] relative to the
        body (:func:`motor_torque`, float)."""
        if not self.limit_voltage:
            u_sat = self.clip(command)
            return u_sat + (current - u_sat) * self.current_mean if self.current_mean else u_sat
        lower, upper = self.envelope(rate)
        u = lower if command < lower else (upper if command > upper else command)
        c = self.current_mean
        if c:
            u = u + (current - u) * c
            u = lower if u < lower else (upper if u > upper else u)
        return u

    def target_current(self, command: float, rate: float) -> float:
        """The current (as wheel torque [N·m]) the driver settles at for ``command`` at ``rate``:
        the command clipped into :func:`torque_envelope`."""
        if not self.limit_voltage:
            return self.clip(command)
        lower, upper = self.envelope(rate)
        return lower if command < lower else (upper if command > upper else command)

    def current_after(self, command: float, current: float, rate: float) -> float:
        """i_{k+1} [N·m]: the current after a period from i_k = ``current``, relaxed towards the
        target at the end-of-period rotor rate ``rate`` (and held inside the envelope there)."""
        if not self.limit_voltage:
            u_sat = self.clip(command)
            return u_sat + (current - u_sat) * self.current_decay
        lower, upper = self.envelope(rate)
        u = lower if command < lower else (upper if command > upper else command)
        u = u + (current - u) * self.current_decay
        return lower if u < lower else (upper if u > upper else u)

    def rotor_torque(self, command: float, current: float):
        """The motor torque over the period for the rotor's free flight: a float without the
        voltage limit (constant over the period), else a function of the rotor rate."""
        if not self.limit_voltage:
            return self.motor_torque(command, current, 0.0)
        mean = self.motor_torque

        def torque(rate: float) -> float:
            return mean(command, current, rate)

        return torque

    def fly(
        self, angle: float, rate: float, command: float, current: float, duration: float
    ) -> tuple[float, float]:
        """The rotor's free flight under the motor torque of ``command`` from ``current``.

        First with the torque of the envelope's flat part (the current limit alone): exact when
        both the start and end rates lie within the corner rate (a scalar autonomous ODE is
        monotone, so the whole flight did); otherwise again with the rate-dependent torque.
        """
        flat = self.motor_torque(command, current, 0.0)
        psi, end = self.free_flight(angle, rate, flat, duration)
        if not self.limit_voltage:
            return psi, end
        c = self.corner_rate
        if abs(rate) <= c and abs(end) <= c:
            return psi, end
        return self.free_flight(angle, rate, self.rotor_torque(command, current), duration)

    def friction(self, rate: float) -> float:
        """τ_f [N·m] at a rotor rate relative to the body [rad/s] (float)."""
        return self._fast_friction(rate)

    def dry_friction(self, rate):
        """The Coulomb + stiction part of τ_f [N·m] (scalar-generic: float or symbolic)."""
        if not self._has_dry:
            return 0.0
        if isinstance(rate, float):
            return self._fast_dry(rate)
        return drive_friction(self._dry, rate)

    def engaged_friction(self, rate: float, held_dry: float) -> float:
        """τ_f [N·m] as the C++ part applies it while engaged: viscous part continuous, dry part
        held when ``sampled_friction``."""
        dry = held_dry if self.sampled_friction else self.dry_friction(rate)
        return self.viscous * rate + dry

    def free_acceleration(self, state, push: float) -> float:
        """α = ψ̈_w [rad/s²] of the rotor-free plant with no tooth torque (the side in the play)."""
        return self._free_acceleration(state[1], state[2], state[3], push)

    def _free_acceleration_law(self, velocity, angle, angular_velocity, push):
        xdd, tdd = dynamics.accelerations(
            self.free_params,
            velocity,
            angle,
            angular_velocity,
            0.0,
            push,
            self.slope,
            self.plant_drive_resistance,
            self.rolling_resistance,
        )
        return xdd / self.free_params.wheel_radius - tdd

    def _input_gain_law(self, angle):
        g1, g2 = dynamics.input_gains(self.free_params, angle, self.slope)
        return g1 / self.params.wheel_radius - g2

    def _expansion(self, state, push: float, a0: float) -> list:
        """[c₀, g_v, g_θ, g_w, g_F]: the first-order expansion of α = a0 at (state, push).

        Forward differences of :meth:`free_acceleration` (α is affine in F).  Over one period the
        expansion's error is second order in the change of state.  Used for a period that starts in
        the play, where α sets the wheel side's motion; while engaged α only places the separation
        inside a period and is held (g = 0), which saves four evaluations of the dynamics per
        sample.
        """
        v, th, w = state[1], state[2], state[3]
        f = self._free_acceleration  # free_acceleration of (ẋ, θ, θ̇, F)
        hv = 1e-6 * max(1.0, abs(v))
        hth = 1e-7
        hw = 1e-6 * max(1.0, abs(w))
        g_v = (f(v + hv, th, w, push) - a0) / hv
        g_th = (f(v, th + hth, w, push) - a0) / hth
        g_w = (f(v, th, w + hw, push) - a0) / hw
        g_f = f(v, th, w, push + 1.0) - a0
        c0 = a0 - g_v * v - g_th * th - g_w * w - g_f * push
        return [c0, g_v, g_th, g_w, g_f]

    def free_flight(
        self, angle: float, rate: float, torque: float, duration: float
    ) -> tuple[float, float]:
        """(ψ_m [rad], ψ̇_m [rad/s]) after ``duration`` [s] of Jψ̈_m = torque − τ_f(ψ̇_m).

        ``torque`` [N·m]: a constant, or a function of ψ̇_m (the voltage-limited motor torque,
        :meth:`rotor_torque`).  RK4 in :attr:`substeps` steps (:attr:`voltage_substeps` for a
        rate-dependent torque); exact (constant acceleration) for a constant torque without
        friction.
        """
        if duration <= 0:
            return angle, rate
        J = self.inertia
        varying = callable(torque)
        if varying:
            drive, f0 = torque, self._fast_friction  # self.friction without the method call

            def f(w):
                return f0(w) - drive(w)

            torque = 0.0
        elif self._frictionless:
            acc = torque / J
            return angle + rate * duration + 0.5 * acc * duration * duration, rate + acc * duration
        else:
            f = self._fast_friction
        n = self.voltage_substeps if varying else self.substeps
        h = duration / n
        for _ in range(n):
            k1 = (torque - f(rate)) / J
            w2 = rate + 0.5 * h * k1
            k2 = (torque - f(w2)) / J
            w3 = rate + 0.5 * h * k2
            k3 = (torque - f(w3)) / J
            w4 = rate + h * k3
            k4 = (torque - f(w4)) / J
            angle += h * (rate + 2.0 * w2 + 2.0 * w3 + w4) / 6.0
            rate += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        return angle, rate

    def initial_memory(self) -> list:
        """Memory before the first sample (all zero: 'not initialized')."""
        return [0.0] * self.memory_size

    # ---------------------------------------------------------------- the sample
    def free_acceleration_from(self, angle, relative_acceleration: float, torque: float) -> float:
        """α [rad/s²] from the plant's own ψ̈_w = ẍ/r − θ̈ under a known input torque [N·m].

        No extra evaluation of the dynamics.

        The plant carries J: ψ̈_w = (α + β'τ)/(1 + Jβ') with β' = ∂ψ̈_w/∂τ of the rotor-free plant
        (Sherman–Morrison on M + Jeeᵀ), so α = ψ̈_w(1 + Jβ') − β'τ.
        """
        gain = self._input_gain(angle)
        return relative_acceleration * (1.0 + self.inertia * gain) - gain * torque

    def update(self, state, push: float, command: float, memory, plant_acceleration=None) -> list:
        """Next memory at t_k, from the plant state at t_k, the command [N·m] held over
        [t_{k−1}, t_k), the push [N] and the memory.

        ``plant_acceleration`` = (ψ̈_w [rad/s²], τ [N·m]): the plant's relative acceleration at t_k
        under the torque it receives, when already known (the accelerometer needs it), to get α
        without evaluating the dynamics again.
        """
        r = self.params.wheel_radius
        x, v, th, w = state
        psi_w = x / r - th
        psid_w = v / r - w
        beta = self.beta
        if beta <= 0:
            alpha = 0.0
        elif plant_acceleration is not None:
            alpha = self.free_acceleration_from(th, plant_acceleration[0], plant_acceleration[1])
        else:
            alpha = self.free_acceleration(state, push)
        # dry_friction(ψ̇_w) held over the period (its float branch: ψ̇_w is a float)
        dry = self._fast_dry(psid_w) if self.sampled_friction and self._has_dry else 0.0
        frozen = [alpha, 0.0, 0.0, 0.0, 0.0]
        if memory[0] < 0.5:
            # First sample: current settled at the first command, rotor moving with the wheel.
            if beta > 0:
                pos = self.gearbox.initial_position
                face = 1.0 if pos >= 1.0 else (-1.0 if pos <= -1.0 else 0.0)
                gap = pos * beta
            else:
                face, gap = 1.0, 0.0
            linear = self._expansion(state, push, alpha) if face == 0.0 and beta > 0 else frozen
            i_first = self.target_current(command, psid_w)
            return [1.0, i_first, face, 0.0, gap, psid_w, x, v, th, w, alpha, dry] + linear
        i_prev = memory[1]
        if beta <= 0:
            i_now = self.current_after(command, i_prev, psid_w)
            return [1.0, i_now, 1.0, 0.0, 0.0, psid_w, x, v, th, w, 0.0, dry] + frozen
        T = self.period
        J = self.inertia
        face, transfer, gap, rotor_rate = memory[2], memory[3], memory[4], memory[5]
        xp, vp, thp, wp, alpha_prev = memory[6], memory[7], memory[8], memory[9], memory[10]
        psi_prev = xp / r - thp
        if face != 0.0:
            # Was the contact pushing over the last period?  The C++ gate used the same test, with
            # α held.
            psid_prev = vp / r - wp
            # the tooth-torque sign f·(d − Jα) the C++ gate saw at the start and end of the period
            dry_prev = memory[11]
            c0, g_v, g_th, g_w, g_f = memory[12:17]
            alpha_end = c0 + g_v * v + g_th * th + g_w * w + g_f * push
            # the mean motor torque the C++ law gave at the start and end of the period (it depends
            # on the rotor rate through the voltage limit)
            u_start = self.motor_torque(command, i_prev, psid_prev)
            u_end = self.motor_torque(command, i_prev, psid_w)
            s0 = face * (
                u_start - self.engaged_friction(psid_prev, dry_prev) + transfer - J * alpha_prev
            )
            s1 = face * (u_end - self.engaged_friction(psid_w, dry_prev) + transfer - J * alpha_end)
            if s0 > 0.0 and s1 > 0.0:  # stayed in contact: the rotor moves with the wheel side
                return [
                    1.0,
                    self.current_after(command, i_prev, psid_w),
                    face,
                    0.0,
                    face * beta,
                    psid_w,
                    x,
                    v,
                    th,
                    w,
                    alpha,
                    dry,
                ] + frozen
            lam = 0.0 if s0 <= 0.0 else s0 / (s0 - s1)  # fraction of the period still in contact
            psi_sep = psi_prev + lam * (psi_w - psi_prev)
            rate_sep = psid_prev + lam * (psid_w - psid_prev) + (1.0 - lam) * transfer * T / J
            psi_m, rotor_rate = self.fly(
                psi_sep + face * beta, rate_sep, command, i_prev, (1.0 - lam) * T
            )
        else:
            psi_m, rotor_rate = self.fly(psi_prev + gap, rotor_rate, command, i_prev, T)
        gap = psi_m - psi_w
        face = 1.0 if gap >= beta else (-1.0 if gap <= -beta else 0.0)
        transfer = 0.0
        if face != 0.0:  # impact: lock on the face, hand the rotor's excess momentum over
            p = J * (rotor_rate - psid_w)
            if face * p < 0.0:
                p = 0.0
            transfer = p / T
            gap = face * beta
            rotor_rate = psid_w
        linear = self._expansion(state, push, alpha) if face == 0.0 else frozen
        i_now = self.current_after(command, i_prev, rotor_rate)  # at the rotor's rate from now on
        return [1.0, i_now, face, transfer, gap, rotor_rate, x, v, th, w, alpha, dry] + linear

    def step(self, k, values) -> list:
        """values = [state (4), push, command, memory] → memory."""
        return self.update(values[0:4], values[4], values[5], values[6:])

    def step_nonfloat(self, values) -> list:
        """Non-float scalars: no outputs (the drive train's memory is all it produces)."""
        return []

    @property
    def held_memory_size(self) -> int:
        """How many held memory entries the continuous law reads (:data:`DRIVE_MEMORY_FIELDS`)."""
        return len(DRIVE_MEMORY_FIELDS)

    def torque(self, velocity, angle, angular_velocity, push, command, fields):
        """:func:`drivetrain_torque` of this logic (the law ``CompiledTwmrPlant`` evaluates)."""
        return drivetrain_torque(self, velocity, angle, angular_velocity, push, command, fields)


# ------------------------------------------------------------------------ the continuous C++ part
#: Memory entries the C++ part reads, in this order, after [x, ẋ, θ, θ̇, push, command].
DRIVE_MEMORY_FIELDS = (
    DrivetrainLogic.I_CURRENT,
    DrivetrainLogic.I_FACE,
    DrivetrainLogic.I_TRANSFER,
    DrivetrainLogic.I_FRICTION,
    *range(DrivetrainLogic.I_ALPHA_LINEAR.start, DrivetrainLogic.I_ALPHA_LINEAR.stop),
)


def drivetrain_torque(
    logic: DrivetrainLogic, velocity, angle, angular_velocity, push, command, fields
):
    """The torque the plant receives between samples (scalar-generic: float or symbolic Expression).

    ``fields`` are the held memory entries :data:`DRIVE_MEMORY_FIELDS` [i_k, f, τ_x, τ_c,k, c₀,
    g_v, g_θ, g_w, g_F]; ``command`` u [N·m] the controller's held command, ``push`` F [N].  With
    u_m the mean motor torque of the command (:func:`motor_torque`: u clipped into the driver's
    envelope at the present rate ẋ/r − θ̇, :func:`torque_envelope`, and the current loop's lag
    from i_k) and d = u_m − τ_f + τ_x the torque driving the rotor, τ_f = b·(ẋ/r − θ̇) + (τ_c,k
    held, or the dry friction of ẋ/r − θ̇ when not ``sampled_friction``):

    - without backlash: d (the plant carries the rotor: a rigid transmission);
    - with backlash, engaged on face f and pushing, f·(d − Jα(x)) > 0 (the sign of the tooth torque
      (d − Jα)/(1 + Jβ') of :func:`rigid_coupling_torque`): d;
    - otherwise (in the play, or separating): Jα(x), the torque that accelerates the plant's rotor
      exactly with the rotor-free wheel side, α(x) = ψ̈_w of the rotor-free plant with no tooth
      torque — so the wheel side moves as if the rotor were not there.
      ((M + Jeeᵀ)M⁻¹f = f + eJα.)  α is evaluated from its first-order expansion about the sample
      (computed with the plant's own :func:`dynamics.accelerations`): a linear expression, where
      the full trigonometric one would be costly to evaluate at every derivative.

    The result is continuous at a separation (d = Jα there): for f = +1 it is max(d, Jα), for
    f = −1 min(d, Jα).  :func:`make_drivetrain_output` and
    :func:`~twmr_drake.model.plant.CompiledTwmrPlant` evaluate it on symbolic variables, in C++.
    """
    current, face, transfer, held_dry, c0, g_v, g_th, g_w, g_f = fields
    rate = velocity / logic.params.wheel_radius - angular_velocity
    u_m = motor_torque(logic.motor, command, current, rate, logic.current_mean)
    drive = u_m
    if logic.viscous:
        drive = drive - logic.viscous * rate
    if logic._has_dry:
        drive = drive - (held_dry if logic.sampled_friction else logic.dry_friction(rate))
    if logic.beta > 0:
        drive = drive + transfer
        follow = logic.inertia * (
            c0 + g_v * velocity + g_th * angle + g_w * angular_velocity + g_f * push
        )
        return _on_face(face, drive, follow)
    return drive


def _on_face(face, drive, follow):
    """``drive`` while the gear pushes on its face, f·(d − Jα) > 0, else ``follow`` (Jα).

    The sign of a difference of two floats is exact, so that is ``max(d, Jα)`` on face +1,
    ``min(d, Jα)`` on face −1 and Jα in the play (f = 0): written so for a symbolic law, where
    Drake's min/max nodes evaluate d and Jα once each per derivative (an if-then-else on
    f·(d − Jα) evaluates d in its condition and again in its branch).  Scalar-generic (float,
    float arrays, Expression).
    """
    if isinstance(face, float) and isinstance(drive, float) and isinstance(follow, float):
        pushing = (face > 0.0 and drive > follow) or (face < 0.0 and drive < follow)
        return drive if pushing else follow
    if scalar.is_array(face) or scalar.is_array(drive) or scalar.is_array(follow):
        pushing = ((face > 0.0) & (drive > follow)) | ((face < 0.0) & (drive < follow))
        return np.where(pushing, drive, follow)
    return scalar.where(
        face > 0.0,
        pm.max(drive, follow),
        scalar.where(face < 0.0, pm.min(drive, follow), follow),
    )


def make_drivetrain_output(logic: DrivetrainLogic) -> SymbolicVectorSystem:
    """The torque the plant receives, as a C++ SymbolicVectorSystem evaluated at each derivative.

    Input (15): [x, ẋ, θ, θ̇, push F [N], command u [N·m], i_k, f, τ_x, τ_c,k, c₀, g_v, g_θ, g_w,
    g_F] (the last nine from the held memory, :data:`DRIVE_MEMORY_FIELDS`).  Output (1) [N·m]: the
    law of :func:`drivetrain_torque`.  Used with the Python
    :class:`~twmr_drake.model.plant.TwmrPlant`; the compiled plant carries the same law itself
    (``CompiledTwmrPlant(drivetrain=...)``).
    """
    u = MakeVectorVariable(6 + len(DRIVE_MEMORY_FIELDS), "drive_in")
    e = [Expression(v) for v in u]
    tau = drivetrain_torque(logic, e[1], e[2], e[3], e[4], e[5], e[6:]) + 0.0 * e[0]
    # A SymbolicVectorSystem in a continuous diagram needs a state: one constant dummy, ż = 0, which
    # costs the integrator nothing (Drake 1.51 aborts in DoCalcTimeDerivatives without one).
    z = MakeVectorVariable(1, "drive_dummy")
    return SymbolicVectorSystem(state=z, input=u, dynamics=[0.0 * z[0]], output=[tau])
