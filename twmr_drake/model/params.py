"""Physical parameters of the two-wheeled mobile robot (Section III of the paper)."""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from twmr_drake.model import scalar

__all__ = ["TwmrParams", "ResistanceModel", "validate_positive", "validate_finite"]

#: TwmrParams fields that may be zero (optional effects whose default 0 reproduces the paper).
_OPTIONAL_ZERO_FIELDS = frozenset({"reflected_rotor_inertia"})


def _number(owner: str, name: str, value) -> float:
    # float(True) is 1.0: a flag where a number belongs is a mistake, not a number.
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{owner}.{name} must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} must be a number, got {value!r}") from None


def validate_finite(owner: str, name: str, value) -> float:
    """Return ``value`` as float, or raise ValueError naming ``owner.name`` if not a finite number.

    The package's one number check (parameters, sensor and drive-train figures, controller
    settings).
    """
    v = _number(owner, name, value)
    if not math.isfinite(v):
        raise ValueError(f"{owner}.{name} must be finite, got {value!r}")
    return v


def validate_positive(owner: str, name: str, value, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float, or raise ValueError naming ``owner.name`` if it is not a finite
    number > 0 (≥ 0 with ``allow_zero``)."""
    v = _number(owner, name, value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{owner}.{name} must be {kind} and finite, got {value!r}")
    return v


@dataclass
class TwmrParams:
    """Rigid-body parameters of the input-coupled 2WMR, equations (1)–(2).

    Defaults are the paper's values (Section III-A).  All fields are in SI units and must be
    positive and finite (``reflected_rotor_inertia`` may be 0); a bad value raises ``ValueError``
    naming the field.
    """

    wheel_mass: float = 1.551  # m_w [kg], both wheels together
    pendulum_mass: float = 1.6  # m_p [kg], body (pendulum) including motor
    wheel_inertia: float = 0.005  # I_w [kg·m²], wheels about the axle
    pendulum_inertia: float = 0.027  # I_p [kg·m²], body about its COM
    wheel_radius: float = 0.08  # r [m]
    com_distance: float = 0.13  # l [m], axle to body COM
    gravity: float = 9.81  # g [m/s²]
    #: J_refl [kg·m²]: motor rotor inertia × gear ratio², reflected to the wheel shaft and spinning
    #: with the wheel–body relative rate ẋ/r − θ̇.  Not in the paper's model (0, the default,
    #: reproduces it); its kinetic energy ½J_refl(ẋ/r − θ̇)² adds J/r² to a, −J/r to b and J to c.
    #: See :mod:`twmr_drake.hardware.drivetrain` for the figure and what it does to the LQR design.
    reflected_rotor_inertia: float = 0.0

    def __post_init__(self):
        self.validate()

    def __setattr__(self, name, value):
        # The derived constants a, c and m_p + m_w are cached (the sampled hardware models evaluate
        # (1)–(2) several times per sample); any assignment forgets them.
        object.__setattr__(self, name, value)
        self.__dict__.pop("_derived", None)

    def _constant(self, key: str, compute) -> float:
        cache = self.__dict__.get("_derived")
        if cache is None:
            cache = self.__dict__["_derived"] = {}
        value = cache.get(key)
        if value is None:
            value = cache[key] = compute()
        return value

    def validate(self) -> "TwmrParams":
        """Check every field; returns self.  YAML loading sets fields one by one: call it again."""
        for f in dataclasses.fields(self):
            allow_zero = f.name in _OPTIONAL_ZERO_FIELDS
            setattr(
                self,
                f.name,
                validate_positive(
                    "TwmrParams", f.name, getattr(self, f.name), allow_zero=allow_zero
                ),
            )
        return self

    # Derived quantities of (1)–(2).
    @property
    def a(self) -> float:
        """a = m_w + m_p + I_w / r² [kg], the wheel-coordinate mass (+ J_refl/r² when set)."""
        return self._constant("a", self._a)

    def _a(self) -> float:
        a = self.wheel_mass + self.pendulum_mass + self.wheel_inertia / self.wheel_radius**2
        if self.reflected_rotor_inertia:
            a += self.reflected_rotor_inertia / self.wheel_radius**2
        return a

    @property
    def c(self) -> float:
        """c = I_p + m_p l² [kg·m²], the body inertia about the axle (+ J_refl when set)."""
        return self._constant("c", self._c)

    def _c(self) -> float:
        c = self.pendulum_inertia + self.pendulum_mass * self.com_distance**2
        if self.reflected_rotor_inertia:
            c += self.reflected_rotor_inertia
        return c

    def b(self, theta, slope=0.0):
        """b(θ) = m_p l cos(θ + φ) [kg·m], the inertial coupling of (1)–(2) (− J_refl/r when set).

        Scalar-generic in θ [rad]; φ [rad] is the slope.
        """
        return self.b_of_cos(scalar.cos(theta + slope))

    def b_of_cos(self, cos_theta_slope):
        """b of (1)–(2) [kg·m] from cos(θ + φ) (:meth:`b`), for a caller that has the cosine."""
        b = self.pendulum_mass * self.com_distance * cos_theta_slope
        if self.reflected_rotor_inertia:
            b = b - self.reflected_rotor_inertia / self.wheel_radius
        return b

    @property
    def total_mass(self) -> float:
        """m_p + m_w [kg]."""
        return self._constant("total_mass", lambda: self.wheel_mass + self.pendulum_mass)

    def max_slope(self) -> float:
        """The steepest slope φ [rad] with an equilibrium: r sinφ (m_p+m_w)/(m_p l) ≤ 1, by (11)."""
        ratio = self.pendulum_mass * self.com_distance / (self.wheel_radius * self.total_mass)
        return math.asin(min(1.0, ratio))

    def replace(self, **changes) -> "TwmrParams":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


@dataclass
class ResistanceModel:
    """A resisting torque [N·m] opposing a rate ω [rad/s]: viscous + Coulomb + Stribeck stiction,

        τ(ω) = b·ω + (τ_c + τ_s·exp(−(ω/ω_s)²))·sgn_ε(ω)

    (b = ``viscous``, τ_c = ``coulomb``, τ_s = ``stiction``, ω_s = ``stribeck_velocity``).  Used for
    the drive-system resistance τ_r,m (ω = ẋ/r − θ̇, the wheel's rate relative to the body, where
    the motor and gearbox act) and for the rolling resistance τ_r,w (ω = ẋ/r, the wheel's rate
    relative to the ground).  The stiction term is the breakaway torque *above* the Coulomb level:
    at rest the dry friction can hold up to τ_c + τ_s, and it decays to τ_c once the rate is a few
    ω_s.  The sign function is smooth, ``tanh(ω/regularization)``, when ``regularization > 0`` (the
    default, 0.01 rad/s: near zero the law is a viscous slope (τ_c + τ_s)/ω_ε, which an
    error-controlled integrator steps over without chattering), and the switched ``sign(ω)`` when
    it is 0 (the exact law; integration then chatters near ω = 0).  The model returns the magnitude
    with the sign of ω; equations (1)–(2) apply it with the signs that make it dissipative (see
    :func:`twmr_drake.model.dynamics.accelerations`).  Every field defaults to zero torque, so a
    YAML file that sets only some of them loads as before.  Scalar-generic (float, AutoDiffXd,
    symbolic Expression, float arrays).
    """

    viscous: float = 0.0  # b [N·m·s/rad]
    coulomb: float = 0.0  # τ_c [N·m]
    regularization: float = 0.01  # ω_ε [rad/s]; 0 = switched sign
    stiction: float = 0.0  # τ_s [N·m], breakaway above the Coulomb level; 0: none
    stribeck_velocity: float = 0.05  # ω_s [rad/s] of the stiction's decay exp(−(ω/ω_s)²)

    def __post_init__(self):
        self.validate()

    def validate(self) -> "ResistanceModel":
        """Check every field; returns self."""
        for name in ("viscous", "coulomb", "regularization", "stiction"):
            setattr(
                self,
                name,
                validate_positive("ResistanceModel", name, getattr(self, name), allow_zero=True),
            )
        self.stribeck_velocity = validate_positive(
            "ResistanceModel", "stribeck_velocity", self.stribeck_velocity
        )
        return self

    @property
    def is_zero(self) -> bool:
        """True when the model exerts no torque at all."""
        return self.viscous == 0.0 and self.coulomb == 0.0 and self.stiction == 0.0

    @property
    def has_dry(self) -> bool:
        """True when the law has a dry (Coulomb or stiction) part."""
        return self.coulomb != 0.0 or self.stiction != 0.0

    def sign(self, rate):
        """sgn_ε(ω): tanh(ω/ε), or the switched sign when ε = 0 (scalar-generic)."""
        if self.regularization > 0.0:
            return scalar.tanh(rate / self.regularization)
        return scalar.where(rate > 0, 1.0, scalar.where(rate < 0, -1.0, 0.0))

    def dry_level(self, rate):
        """τ_c + τ_s·exp(−(ω/ω_s)²) [N·m], the dry friction's magnitude at ω (scalar-generic)."""
        if self.stiction == 0.0:
            return self.coulomb
        z = rate / self.stribeck_velocity
        return self.coulomb + self.stiction * scalar.exp(-z * z)

    def torque(self, rate):
        """The resisting torque [N·m], with the sign of ``rate`` [rad/s] (scalar-generic)."""
        out = self.viscous * rate
        if self.stiction != 0.0:
            out = out + self.dry_level(rate) * self.sign(rate)
        elif self.coulomb != 0.0:
            out = out + self.coulomb * self.sign(rate)
        return out
