"""The controllers by name: name → config (:mod:`twmr_drake.control.configs`) → Drake system.

Every place that names a controller (``twmr-drake compare``, the sweeps, the batch evaluator, the
region-of-attraction maps and certificates, the command line) takes the names and their configs
from here, and every closed loop builds its controller with :func:`build_controller`:

======== =====================================================================================
lqr      the paper's LQR (Section V-A), its gains designed for the scenario's plant and slope
linear_k the experimentally tuned k = [−10, −0.5, −35, −1.5] (Figs. 8–9)
linear_2k their double (Fig. 10)
flc      the paper's T–S fuzzy controller, rule outputs matched to k (Section IV-B)
ftpc     the FTPC of ref. [4], reconstructed
smc      the coupled sliding-mode controller of refs. [12]–[13], reconstructed
flc_lqr  the fuzzy controller matched to the LQR gains instead (region-of-attraction certificates
         only; not among the compared controllers)
======== =====================================================================================

Synthesized controllers (:data:`SYNTHESIZED_CONTROLLER_NAMES`): fuzzy controllers of the paper's
structure whose rule outputs and ranges were found by ``twmr-drake synthesize``
(:mod:`twmr_drake.analysis.synthesis`); their parameters are package data,
``control/synthesized/<name>.yaml`` (a ``!Fuzzy`` config's fields, with a comment naming the
command that produced them):

============= ================================================================================
flc_synth_roa the winner of the default region-of-attraction search (explicit n_1..n_8, m_1..m_4)
============= ================================================================================

They are not in :data:`ALL_CONTROLLER_NAMES` (the certificates there assume vertex-matched
outputs); :data:`NAMED_CONTROLLER_NAMES` lists every name :func:`controller_config` accepts.
"""

from collections.abc import Callable
from importlib import resources

import numpy as np
from pydrake.systems.framework import LeafSystem

from twmr_drake.control.configs import Ftpc, Fuzzy, Linear, Smc
from twmr_drake.control.controllers import FuzzyController, LinearController
from twmr_drake.control.controllers.ftpc import FtpcController, LeanAngleMap, LinearBalancing
from twmr_drake.control.controllers.smc import SmcController
from twmr_drake.control.design import design_lqr
from twmr_drake.control.pdc import design_pdc
from twmr_drake.control.rulebase import FuzzyRuleBase
from twmr_drake.model.paper import DOUBLE_GAINS, EXPERIMENTAL_GAINS
from twmr_drake.model.params import TwmrParams
from twmr_drake.model.typed_yaml import load_typed

__all__ = [
    "CONTROLLER_NAMES",
    "ALL_CONTROLLER_NAMES",
    "SYNTHESIZED_CONTROLLER_NAMES",
    "NAMED_CONTROLLER_NAMES",
    "SELECTABLE_CONTROLLER_NAMES",
    "synthesized_config",
    "controller_config",
    "build_controller",
    "fuzzy_rule_base",
]

#: The controllers every comparison runs (compare, sweeps, batch, ROA maps), in this order.
CONTROLLER_NAMES = ("lqr", "linear_k", "linear_2k", "flc", "ftpc", "smc")
#: Every named controller: the compared ones, then the variants (``flc_lqr``).
ALL_CONTROLLER_NAMES = CONTROLLER_NAMES + ("flc_lqr",)
#: Fuzzy controllers found by ``twmr-drake synthesize``, shipped as package data.
SYNTHESIZED_CONTROLLER_NAMES = ("flc_synth_roa",)
#: The controllers a comparison accepts by name (compare, sweeps, roa-map); their defaults stay
#: :data:`CONTROLLER_NAMES`.
SELECTABLE_CONTROLLER_NAMES = CONTROLLER_NAMES + SYNTHESIZED_CONTROLLER_NAMES
#: Every name :func:`controller_config` accepts.
NAMED_CONTROLLER_NAMES = ALL_CONTROLLER_NAMES + SYNTHESIZED_CONTROLLER_NAMES


def synthesized_config(name: str) -> Fuzzy:
    """The ``!Fuzzy`` config of a synthesized controller, read from ``synthesized/<name>.yaml``."""
    if name not in SYNTHESIZED_CONTROLLER_NAMES:
        raise ValueError(
            f"unknown synthesized controller {name!r}; known: "
            f"{', '.join(SYNTHESIZED_CONTROLLER_NAMES)}"
        )
    text = resources.files(__package__).joinpath("synthesized", f"{name}.yaml").read_text()
    return load_typed(Fuzzy, what="synthesized controller", text=text)


_CONFIGS: dict[str, Callable[[TwmrParams | None], object]] = {
    "lqr": lambda params: Linear(gains=None),
    "linear_k": lambda params: Linear(gains=list(EXPERIMENTAL_GAINS)),
    "linear_2k": lambda params: Linear(gains=list(DOUBLE_GAINS)),
    "flc": lambda params: Fuzzy(),
    "ftpc": lambda params: Ftpc(),
    "smc": lambda params: Smc(),
    "flc_lqr": lambda params: Fuzzy(gains=design_lqr(params).K.tolist()),
} | {
    name: (lambda params, name=name: synthesized_config(name))
    for name in SYNTHESIZED_CONTROLLER_NAMES
}


def controller_config(name: str, *, params: TwmrParams | None = None):
    """A new config of the controller ``name`` (ValueError naming the known ones if unknown).

    ``params`` is the model a design-time config is computed on (``flc_lqr``'s LQR gains); None
    means the paper's.  ``lqr`` leaves its gains to :func:`build_controller` (designed for the
    scenario's plant and slope).
    """
    if name not in _CONFIGS:
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(NAMED_CONTROLLER_NAMES)}")
    return _CONFIGS[name](params)


def fuzzy_rule_base(config: Fuzzy) -> FuzzyRuleBase:
    """The rule base of a ``!Fuzzy`` config: its 16 rule outputs if set, else its output
    parameters if set, else matched to its gains."""
    ranges = np.asarray(config.ranges, dtype=float)
    if config.rule_outputs is not None:
        return FuzzyRuleBase.from_rule_outputs(np.asarray(config.rule_outputs, float), ranges)
    if config.output_parameters is not None:
        return FuzzyRuleBase(np.asarray(config.output_parameters, dtype=float), ranges)
    return FuzzyRuleBase.from_gains(config.gains, config.ranges)


def _fields(config, names: str) -> dict:
    """The config's fields ``names`` (space-separated), as keywords of what they configure."""
    return {name: getattr(config, name) for name in names.split()}


def _linear(c: Linear, common: dict, params, slope, model_params) -> LeafSystem:
    gains = c.gains
    if gains is None:
        gains = design_lqr(params, slope, q=c.q, r=c.r).K
    return LinearController(gains, **common)


def _fuzzy(c: Fuzzy, common: dict, params, slope, model_params) -> LeafSystem:
    return FuzzyController(fuzzy_rule_base(c), **common)


def _ftpc(c: Ftpc, common: dict, params, slope, model_params) -> LeafSystem:
    lean = _fields(c, "position_range velocity_range max_lean zero_region zero_region_shape")
    lean = LeanAngleMap(**lean, inference=c.inference)
    if c.balancing == "pdc":
        balancing = design_pdc(params)
    else:
        balancing = LinearBalancing(**_fields(c, "k_theta k_omega k_v"))
    return FtpcController(lean, balancing, **common)


def _smc(c: Smc, common: dict, params, slope, model_params) -> LeafSystem:
    # The SMC's model already contains the slope's gravity: no τ_s feedforward on top.
    common = dict(common, feedforward_torque=0.0)
    model = dict(params=model_params or params, slope=slope)
    knobs = _fields(c, "reaching_gain switching_gain boundary_layer")
    if c.surface == "lqr":
        return SmcController.from_lqr_gains(
            design_lqr(model["params"], slope).K, **knobs, **model, **common
        )
    surface = _fields(c, "lambda_theta lambda_x alpha")
    return SmcController(**surface, **knobs, **model, **common)


_BUILDERS = {Linear: _linear, Fuzzy: _fuzzy, Ftpc: _ftpc, Smc: _smc}


def build_controller(
    config,
    *,
    period: float,
    feedforward_torque: float,
    torque_limit: float | None = None,
    computation_delay: bool = False,
    params: TwmrParams | None = None,
    slope: float = 0.0,
    model_params: TwmrParams | None = None,
) -> LeafSystem:
    """The sampled Drake controller of a config (:mod:`twmr_drake.control.configs`: Linear, Fuzzy,
    Ftpc or Smc; TypeError for anything else, ValueError for a config the controller refuses, e.g.
    an SMC surface without a sliding mode).

    ``period``: T [s]; ``feedforward_torque``: τ_s [N·m] added to the law (the SMC's model contains
    the slope: it adds none); ``torque_limit``: |u| ≤ limit [N·m]; ``computation_delay``: apply
    each command one sample late.  ``params`` is the nominal model the designs use (LQR gains, the
    PDC inner loop; None: the paper's), ``slope`` φ [rad] that of the LQR design and the SMC's
    model.  ``model_params`` (default ``params``) is the model the SMC's equivalent control is built
    on: the plant actually simulated, so that under a hardware profile it knows the reflected rotor
    inertia (the linear gains and the FLC keep the paper's nominal design, as the authors did).
    """
    builder = next((b for t, b in _BUILDERS.items() if isinstance(config, t)), None)
    if builder is None:
        raise TypeError(f"unknown controller config {type(config).__name__}")
    common = dict(
        period=period,
        feedforward_torque=feedforward_torque,
        torque_limit=torque_limit,
        computation_delay=computation_delay,
    )
    return builder(config, common, params, slope, model_params)
