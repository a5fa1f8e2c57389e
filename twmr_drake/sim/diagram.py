"""The closed-loop diagram factory: plant, reference, controller, push and the log, wired by name.

``make_closed_loop(scenario)`` builds::

    reference ──reference──▶ controller ──torque──▶ [actuator] ──▶ plant ──state──▶ [measurement] ─┐
        ▲ position (15)          ▲ state                              ▲ disturbance                │
        └────────────────────────┴────────────── measured state ──────┼────────────────────────────┘
                                                            push ─────┘

The measurement and actuator stages are pass-throughs in the nominal model; the hardware models
(sensors, estimator, motor and gearbox) plug in there.  Every system is added with
``AddNamedSystem`` and every connection uses named ports, so ``diagram.GetGraphvizString()`` reads
like the figure above.
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import (
    ConstantVectorSource,
    MatrixGain,
    Multiplexer,
    TrajectorySource,
    VectorLogSink,
)
from pydrake.trajectories import PiecewisePolynomial

from twmr_drake.control.loop_rules import SampledLoopRules
from twmr_drake.control.references import (
    ModifiedReferenceTrajectory,
    ReferenceTrajectory,
    TrajectoryParams,
)
from twmr_drake.control.registry import build_controller
from twmr_drake.errors import HardwareConfigError
from twmr_drake.hardware.system import (
    HardwareConfig,
    add_hardware,
    load_profile,
    make_drivetrain_logic,
    resolve_plant_config,
)
from twmr_drake.model.dynamics import equilibrium
from twmr_drake.model.plant import CompiledTwmrPlant, TwmrPlant
from twmr_drake.scenarios import (
    ModifiedTrajectory,
    Regulation,
    Scenario,
    ScenarioError,
    Trajectory,
    check_seed,
    validate_scenario,
)
from twmr_drake.sim.push import solve_push

__all__ = [
    "ClosedLoop",
    "loop_rules",
    "make_closed_loop",
    "make_controller",
    "operating_point",
    "push_trajectory",
]


@dataclass
class ClosedLoop:
    """A built closed loop with handles to its parts and its logs."""

    diagram: Diagram
    scenario: Scenario
    plant: LeafSystem
    controller: LeafSystem
    reference: LeafSystem
    pendulum_reference: float  # θ_r [rad] used by the reference
    rules: SampledLoopRules  # period, τ_s, saturation, delay, push and fall of the loop
    # The one logger of the loop, at the controller period (a logger per signal would cost its
    # dependency tracking at every derivative evaluation and its event at every sample), and the
    # rows of each signal in it: "state" the true plant state [x, ẋ, θ, θ̇],
    # "reference" [x_r, v_r, θ_r, 0] as the controller sampled it, "torque" the held torque
    # (logged one sample late, see simulate), "measured" the measured state the controller
    # reads, "push" the push force [N] (with a push), and under a hardware profile
    # "hardware_sample" and "hardware_applied_torque" (HardwarePorts.log_ports).
    log: VectorLogSink
    log_rows: dict  # signal name → slice of the log's rows
    hardware: object = None  # the HardwareConfig in effect
    seed: int = 0  # sensor-noise seed
    extras: dict = field(default_factory=dict)  # hardware-model systems and logs, by name
    # The push solver's run of this loop from t = 0, paused before the push (sim.push.PausedRun):
    # sim.runner.simulate continues it once instead of simulating [0, pause] again.
    paused: object = None

    @property
    def feedforward_torque(self) -> float:
        """τ_s [N·m] the controller adds."""
        return self.rules.feedforward_torque

    def plant_context(self, root_context):
        """The plant's subcontext of a root context."""
        return self.plant.GetMyMutableContextFromRoot(root_context)

    def series(self, root_context, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(sample times (N,), samples (N, rows)) of the logged signal ``name`` (``log_rows``) in
        a simulated root context (copies)."""
        log = self.log.FindLog(root_context)
        return log.sample_times().copy(), log.data()[self.log_rows[name], :].T.copy()

    def current(self, root_context, name: str) -> np.ndarray:
        """The value the log would record of the signal ``name`` at the context's time."""
        value = self.log.get_input_port().Eval(self.log.GetMyContextFromRoot(root_context))
        return np.asarray(value[self.log_rows[name]], dtype=float).copy()

    def hardware_logs(self, root_context) -> dict:
        """The hardware model's logs (``HardwarePorts.read_logs``: name → (times, data)) from
        this loop's log; empty under the nominal profile."""
        ports = self.extras.get("hardware_ports")
        if ports is None or not ports.log_rows:
            return {}
        return ports.read_logs(
            root_context, lambda root, sink: self.series(root, f"hardware_{sink}")
        )


def operating_point(scenario: Scenario) -> tuple[float, float]:
    """(θ_r [rad], τ_s [N·m]): the scenario's values, else the slope's equilibrium (11)–(12)."""
    theta_e, tau_s = equilibrium(scenario.plant.params, scenario.slope)
    theta_r = theta_e if scenario.pendulum_reference is None else float(scenario.pendulum_reference)
    tau = tau_s if scenario.feedforward_torque is None else float(scenario.feedforward_torque)
    return theta_r, tau


def loop_rules(scenario: Scenario, controller: LeafSystem | None = None) -> SampledLoopRules:
    """The sampled-loop rules of a scenario: the controller's hold, delay, saturation and τ_s (the
    τ_s it adds: the SMC adds none; without a controller, τ_s of :func:`operating_point`) with the
    scenario's push and fall angle."""
    tau_s = operating_point(scenario)[1] if controller is None else controller.feedforward_torque
    return SampledLoopRules.from_scenario(scenario, tau_s)


def make_controller(
    scenario: Scenario, feedforward_torque: float, *, model_params=None
) -> LeafSystem:
    """The sampled controller a scenario names
    (:func:`twmr_drake.control.registry.build_controller`), with the scenario's loop rules
    (:class:`~twmr_drake.control.loop_rules.SampledLoopRules`) and τ_s = ``feedforward_torque``.

    The designs (LQR gains when none are given, the FTPC's PDC inner loop) use the scenario's plant
    parameters; ``model_params`` (default: the same) is the model the SMC's equivalent control is
    built on: :func:`make_closed_loop` passes the plant actually simulated.  A config the controller
    refuses raises ScenarioError naming the scenario.
    """
    try:
        return build_controller(
            scenario.controller,
            **SampledLoopRules.from_scenario(scenario, feedforward_torque).controller_kwargs(),
            params=scenario.plant.params,
            slope=scenario.slope,
            model_params=model_params,
        )
    except ValueError as err:
        raise ScenarioError(f"scenario '{scenario.name}': {err}") from None


def push_trajectory(scenario: Scenario) -> PiecewisePolynomial:
    """The push force [N] against time as a zero-order-hold piecewise polynomial (zero if none),
    from :meth:`SampledLoopRules.push_breaks` over the run and ten periods more."""
    rules = loop_rules(scenario)
    breaks, values = rules.push_breaks(scenario.duration + 10 * rules.period)
    return PiecewisePolynomial.ZeroOrderHold(breaks, np.array([values]))


def _trajectory_params(ref) -> TrajectoryParams:
    return TrajectoryParams(**{f: getattr(ref, f) for f in TrajectoryParams.__dataclass_fields__})


def make_closed_loop(
    scenario: Scenario, *, hardware=None, seed: int | None = None, compiled_plant: bool = True
) -> ClosedLoop:
    """Build the named closed-loop diagram of a scenario (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        A push given by its ``displacement`` is first resolved to the force that gives it under this
        profile and seed (:func:`twmr_drake.sim.push.resolve_push`); ``ClosedLoop.scenario`` is
        then the resolved scenario (a plain force push, with the record in ``push.resolved``).
    hardware : HardwareConfig or str, optional
        A hardware profile (a config, or a profile name such as "hardware"); None or "nominal": the
        paper's model with ideal sensing and actuation (no system is added).
    seed : int, optional
        Sensor-noise seed; None uses ``scenario.seed``.
    compiled_plant : bool
        True (default): the plant is :func:`~twmr_drake.model.plant.CompiledTwmrPlant`, the same
        equations evaluated in C++ (no Python callback per derivative); False: the Python
        :class:`~twmr_drake.model.plant.TwmrPlant` LeafSystem.  Both give the same trajectories
        (tested).
    """

    scenario = validate_scenario(scenario)
    if scenario.push is not None and scenario.push.displacement is not None:
        # A push given by its effect: its force is solved first, under this profile and seed, on
        # this very diagram (built with a placeholder force); the loop it returns is that diagram
        # with the solved push, and its run from t = 0 paused before the push.
        solution = solve_push(
            scenario,
            lambda s: make_closed_loop(
                s, hardware=hardware, seed=seed, compiled_plant=compiled_plant
            ),
            push_trajectory,
            profile=hardware,
            seed=scenario.seed if seed is None else check_seed(seed),
        )
        if solution.paused is not None:
            loop = solution.loop
            return dataclasses.replace(
                loop,
                scenario=solution.scenario,
                rules=loop_rules(solution.scenario, loop.controller),
                paused=solution.paused,
            )
        scenario = solution.scenario
    if hardware is None:
        hardware = load_profile("nominal")
    elif isinstance(hardware, str):
        hardware = load_profile(hardware)
    elif not isinstance(hardware, HardwareConfig):
        raise HardwareConfigError(
            "hardware must be a HardwareConfig, a profile name or None, got "
            f"{type(hardware).__name__}"
        )
    seed = scenario.seed if seed is None else check_seed(seed)
    theta_r, tau_s = operating_point(scenario)
    builder = DiagramBuilder()
    # The profile may move drive friction into the drive train and add the reflected rotor inertia.
    pc = resolve_plant_config(hardware, scenario.plant)
    plant_kwargs = dict(
        slope=scenario.slope,
        drive_resistance=None if pc.drive_resistance.is_zero else pc.drive_resistance,
        rolling_resistance=None if pc.rolling_resistance.is_zero else pc.rolling_resistance,
        initial_state=scenario.initial_state,
    )
    if compiled_plant:
        # The compiled plant carries the profile's drive train (one C++ system; add_hardware uses
        # it).
        drivetrain = make_drivetrain_logic(
            hardware,
            pc.params,
            period=scenario.controller_period,
            slope=scenario.slope,
            plant_drive_resistance=plant_kwargs["drive_resistance"],
            plant_rolling_resistance=plant_kwargs["rolling_resistance"],
        )
        plant = builder.AddNamedSystem(
            "plant", CompiledTwmrPlant(pc.params, drivetrain=drivetrain, **plant_kwargs)
        )
    else:
        plant = builder.AddNamedSystem("plant", TwmrPlant(pc.params, **plant_kwargs))
    controller = builder.AddNamedSystem(
        "controller", make_controller(scenario, tau_s, model_params=pc.params)
    )
    rules = loop_rules(scenario, controller)
    # The push goes in first: the hardware model reads it (accelerometer, drive train).
    push = builder.AddNamedSystem("push", TrajectorySource(push_trajectory(scenario)))
    builder.Connect(push.get_output_port(), plant.GetInputPort("disturbance"))

    # Measurement and actuation stages: pass-throughs in the nominal profile; sensors + estimator
    # and motor + gearbox under a hardware profile.
    hw = add_hardware(
        builder, plant, hardware, period=scenario.controller_period, seed=seed, log=False
    )
    measured: OutputPort = hw.measured_state

    ref = scenario.reference
    if isinstance(ref, Regulation):
        reference = builder.AddNamedSystem(
            "reference", ConstantVectorSource(np.array([ref.position, 0.0, theta_r, 0.0]))
        )
        reference_port = reference.get_output_port()
    elif isinstance(ref, ModifiedTrajectory):
        reference = builder.AddNamedSystem(
            "reference",
            ModifiedReferenceTrajectory(_trajectory_params(ref), pendulum_reference=theta_r),
        )
        reference_port = reference.GetOutputPort("reference")
        pick_x = builder.AddNamedSystem(
            "measured_position", MatrixGain(np.array([[1.0, 0.0, 0.0, 0.0]]))
        )
        builder.Connect(measured, pick_x.get_input_port())
        builder.Connect(pick_x.get_output_port(), reference.GetInputPort("position"))
    elif isinstance(ref, Trajectory):
        reference = builder.AddNamedSystem(
            "reference", ReferenceTrajectory(_trajectory_params(ref), pendulum_reference=theta_r)
        )
        reference_port = reference.GetOutputPort("reference")
    else:
        raise TypeError(f"unknown reference config {type(ref).__name__}")

    builder.Connect(measured, controller.GetInputPort("state"))
    builder.Connect(reference_port, controller.GetInputPort("reference"))
    builder.Connect(controller.GetOutputPort("torque"), hw.torque_input)

    signals = {
        "state": plant.GetOutputPort("state"),
        "reference": reference_port,
        "torque": controller.GetOutputPort("torque"),
        "measured": measured,
    }
    if scenario.push is not None:
        signals["push"] = push.get_output_port()
    signals.update({f"hardware_{name}": port for name, port in hw.log_ports.items()})
    sizes = [port.size() for port in signals.values()]
    logged = builder.AddNamedSystem("logged", Multiplexer(sizes))
    for i, port in enumerate(signals.values()):
        builder.Connect(port, logged.get_input_port(i))
    log = builder.AddNamedSystem(
        "log", VectorLogSink(logged.get_output_port().size(), scenario.controller_period)
    )
    builder.Connect(logged.get_output_port(), log.get_input_port())
    starts = np.cumsum([0, *sizes])
    log_rows = {name: slice(int(a), int(b)) for name, a, b in zip(signals, starts, starts[1:])}
    diagram = builder.Build()
    diagram.set_name(f"twmr_{scenario.name}")
    return ClosedLoop(
        diagram=diagram,
        scenario=scenario,
        plant=plant,
        controller=controller,
        reference=reference,
        pendulum_reference=theta_r,
        rules=rules,
        log=log,
        log_rows=log_rows,
        hardware=hardware,
        seed=seed,
        extras={"hardware_ports": hw, "hardware_systems": dict(hw.systems)},
    )
