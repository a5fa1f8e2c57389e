"""Run a scenario's closed loop and return its time series, status and metrics.

:func:`simulate` builds the diagram (:func:`twmr_drake.sim.diagram.make_closed_loop`) unless given
one, integrates it with Drake's error-controlled RK3 (steps never longer than a controller period),
stops when the loop's fall rule fires (:meth:`~twmr_drake.control.loop_rules.SampledLoopRules.
fallen`: |θ| past the scenario's fall angle, checked at the end of every integrator step), and
returns the logged series sampled at the
controller's instants t_k, with the torque log shifted back by one sample (a logger at the
controller's period records the command held *before* the update at t_k).
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from twmr_drake.errors import SimulationError
from twmr_drake.scenarios import Scenario
from twmr_drake.sim.diagram import ClosedLoop, make_closed_loop
from twmr_drake.sim.integrator import DEFAULT_ACCURACY, integrator_accuracy, make_simulator
from twmr_drake.sim.metrics import standard_metrics

__all__ = ["SimulationResult", "simulate", "make_simulator", "DEFAULT_ACCURACY"]


@dataclass
class SimulationResult:
    """What a run produced.  Series are sampled at the controller's instants t_k."""

    scenario: Scenario
    t: np.ndarray  # (N,) [s]
    state: np.ndarray  # (N, 4) true [x, ẋ, θ, θ̇]
    reference: np.ndarray  # (N, 4) [x_r, v_r, θ_r, 0] used at t_k
    torque: np.ndarray  # (N,) command u_k applied on [t_k, t_{k+1}) [N·m]
    measured: np.ndarray  # (N, 4) the measured state the controller read at t_k
    push: np.ndarray  # (N,) push force [N]
    status: str  # "completed" or "fell"
    fell_at: float | None  # time |θ| passed the fall angle [s]
    wall_time: float  # [s]
    metrics: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.t[-1] - self.t[0]) / self.wall_time if self.wall_time > 0 else math.inf

    def arrays(self) -> dict:
        """The arrays written to NAME.npz."""
        return {
            "t": self.t,
            "state": self.state,
            "reference": self.reference,
            "torque": self.torque,
            "measured": self.measured,
            "push": self.push,
        }


def simulate(
    scenario: Scenario,
    *,
    closed_loop: ClosedLoop | None = None,
    hardware=None,
    seed: int | None = None,
    accuracy: float | None = None,
    compute_metrics: bool = True,
) -> SimulationResult:
    """Simulate a scenario; stops cleanly when |θ| passes the fall angle.

    Parameters
    ----------
    scenario : Scenario
    closed_loop : ClosedLoop, optional
        A diagram already built by :func:`~twmr_drake.sim.diagram.make_closed_loop` for this
        scenario.
    hardware : HardwareConfig or str, optional
        A hardware profile for :func:`~twmr_drake.sim.diagram.make_closed_loop` (None: nominal).
    seed : int, optional
        Sensor-noise seed (None: ``scenario.seed``).
    accuracy : float, optional
        Target accuracy of the error-controlled RK3 integrator; None: the hardware profile's
        ``integrator_accuracy`` if it sets one, else :data:`DEFAULT_ACCURACY`.
    compute_metrics : bool
        Fill ``result.metrics`` with :func:`twmr_drake.sim.metrics.standard_metrics`.
    """
    loop = closed_loop or make_closed_loop(scenario, hardware=hardware, seed=seed)
    scenario = loop.scenario
    period = loop.rules.period
    paused, loop.paused = loop.paused, None
    resumed = paused is not None and paused.accuracy == integrator_accuracy(loop.hardware, accuracy)
    if resumed:
        # The push solver's run from t = 0, paused at a sample instant before the push: going on
        # takes the steps a run that never stopped takes (sim/push.py).
        sim, fell = paused.simulator, paused.fell
        root = sim.get_mutable_context()
    else:
        sim, fell = make_simulator(loop, accuracy)
        root = sim.get_mutable_context()
        loop.plant_context(root).SetContinuousState(np.asarray(scenario.initial_state, dtype=float))
    # The wall time of the run counts the paused run's part.
    start = time.perf_counter() - (paused.wall_time if resumed else 0.0)
    try:
        if not resumed:
            sim.Initialize()
        # One period past the end, so that the command held on the last interval is logged too.
        sim.AdvanceTo(scenario.duration + period * 1.0000001)
    except RuntimeError as err:  # Drake's integrator (or the budget in make_simulator) gave up
        t_stop = sim.get_context().get_time()
        reason = fell.get("budget") or str(err).strip().split(". ")[0].replace("\n", " ")
        raise SimulationError(
            f"scenario '{scenario.name}': the simulation stopped at t = {t_stop:.6g} s: {reason}"
        ) from None
    wall = time.perf_counter() - start

    t, state = loop.series(root, "state")
    _, reference = loop.series(root, "reference")
    _, torque_held = loop.series(root, "torque")
    _, measured = loop.series(root, "measured")
    pushed = "push" in loop.log_rows
    push = loop.series(root, "push")[1][:, 0] if pushed else np.zeros(len(t))
    # The logger at t_k sees the torque held before the update at t_k (u_{k−1}): shift back by one;
    # the last logged sample's own command is the one held at the end of the run.
    torque = np.empty(len(t))
    torque[:-1] = torque_held[1:, 0]
    torque[-1] = loop.current(root, "torque")[0]
    fell_at = fell.get("t")
    stop = fell_at if fell_at is not None else scenario.duration
    keep = t <= stop + 1e-9
    t, state, reference, measured, push, torque = (
        a[keep] for a in (t, state, reference, measured, push, torque)
    )
    if fell_at is not None and t[-1] < fell_at - 1e-9:
        # The fall was caught between two samples: end the series with the state at the fall.
        t = np.append(t, fell_at)
        state = np.vstack([state, loop.current(root, "state")])
        reference = np.vstack([reference, loop.current(root, "reference")])
        measured = np.vstack([measured, loop.current(root, "measured")])
        push = np.append(push, loop.current(root, "push")[0] if pushed else 0.0)
        torque = np.append(torque, loop.current(root, "torque")[0])
    extras = {}
    ports = loop.extras.get("hardware_ports")
    if ports is not None and ports.log_rows:
        hw = {}
        for key, (lt, data) in loop.hardware_logs(root).items():
            data = data[lt <= t[-1] + 1e-9]
            if len(data) == len(t) - 1:
                # The run ended between samples (a fall): hold the last reading.
                data = np.vstack([data, data[-1:]])
            hw[key] = data
        extras["hardware"] = hw
        extras["hardware_log_names"] = dict(ports.log_names)
        raw = hw.get("sensor_raw")
        if raw is not None and len(raw) == len(t):
            extras["sensors"] = {
                "encoder_counts": raw[:, 0],
                "accel_codes": raw[:, 1:3],
                "gyro_code": raw[:, 3],
            }
    result = SimulationResult(
        scenario=scenario,
        t=t,
        state=state,
        reference=reference,
        torque=torque,
        measured=measured,
        push=push,
        status="fell" if fell_at is not None else "completed",
        fell_at=fell_at,
        wall_time=wall,
        extras=extras,
    )
    if compute_metrics:
        result.metrics = standard_metrics(result)
    return result
