"""The controller configurations of a scenario: typed dataclasses, chosen in YAML by tag.

``twmr_drake.scenarios`` re-exports them (``Scenario.controller`` is one of them), and
:mod:`twmr_drake.control.registry` names them and builds their Drake systems::

    controller: !Fuzzy {gains: [-10, -0.5, -35, -1.5]}

The tag is the class name (``!Linear``, ``!Fuzzy``, ``!Ftpc``, ``!Smc``); the defaults are the
paper's figures (:mod:`twmr_drake.model.paper`) and those of the reconstructed controllers.
"""

from dataclasses import dataclass, field

from twmr_drake.control.controllers.ftpc import LeanAngleMap, LinearBalancing
from twmr_drake.model.paper import EXPERIMENTAL_GAINS, PAPER_Q, PAPER_R, PAPER_RANGES

__all__ = ["Linear", "Fuzzy", "Ftpc", "Smc"]


@dataclass
class Linear:
    """Linear state feedback u = −kᵀe + τ_s (YAML tag ``!Linear``)."""

    gains: list[float] | None = None  # k [N·m/m, N·m·s/m, N·m/rad, N·m·s/rad]; None: LQR with q, r
    q: list[float] = field(default_factory=lambda: list(PAPER_Q))  # diag(Q) for the LQR
    r: float = PAPER_R  # R for the LQR


@dataclass
class Fuzzy:
    """The paper's T–S fuzzy controller (YAML tag ``!Fuzzy``), rule outputs by Section IV-B."""

    gains: list[float] = field(default_factory=lambda: list(EXPERIMENTAL_GAINS))  # k placing n_i
    ranges: list[float] = field(
        default_factory=lambda: list(PAPER_RANGES)
    )  # m_j [m, m/s, rad, rad/s]
    output_parameters: list[float] | None = None  # n_1..n_8 [N·m]; set to override the gains
    #: τ_1..τ_16 [N·m] of Table I, all 16 free (no skew symmetry); set to override the two above.
    rule_outputs: list[float] | None = None


@dataclass
class Ftpc:
    """The FTPC of ref. [4], reconstructed (YAML tag ``!Ftpc``; comparison-controllers.md §2).

    The defaults are those of :class:`~twmr_drake.control.controllers.ftpc.LeanAngleMap` and
    :class:`~twmr_drake.control.controllers.ftpc.LinearBalancing`.
    """

    position_range: float = LeanAngleMap.position_range  # E [m] of the outer map's position labels
    velocity_range: float = LeanAngleMap.velocity_range  # V [m/s] of the velocity labels
    max_lean: float = LeanAngleMap.max_lean  # Θ [rad], the largest lean reference
    zero_region: float = LeanAngleMap.zero_region  # δ [m], |e| ≤ δ treated as 0
    zero_region_shape: str = LeanAngleMap.zero_region_shape  # "deadband" (e ∓ δ outside) or "cut"
    inference: str = LeanAngleMap.inference  # "minmax" (Mamdani min/max, centroid) or "product"
    balancing: str = "linear"  # inner loop: "linear" or "pdc" (T–S PDC from LMIs)
    k_theta: float = LinearBalancing.k_theta  # k_θ [N·m/rad] of the linear inner loop
    k_omega: float = LinearBalancing.k_omega  # k_ω [N·m·s/rad]
    k_v: float = LinearBalancing.k_v  # k_v [N·m·s/m]


@dataclass
class Smc:
    """The coupled sliding-mode controller of refs. [12]–[13], reconstructed (YAML tag ``!Smc``)."""

    surface: str = "paper"  # "paper": (λ_θ, λ_x, α) below; "lqr": the normalized LQR gain k/k₄
    lambda_theta: float = 10.0  # λ_θ [1/s]
    lambda_x: float = 1.0  # λ_x [1/s]
    alpha: float = 1.0  # α [rad/m], 0 < α < −g₂/g₁
    reaching_gain: float = 5.0  # k_s [1/s]
    switching_gain: float = 1.0  # η [rad/s²]
    boundary_layer: float = 0.1  # Φ [rad/s]
