"""Driver and motor electrical model: the voltage (back-EMF) limit of the torque the drive gives.

The expected values are computed here from the motor equation R·i + k_e·ω_m = v, |v| ≤ V,
|i| ≤ I_max (docs/hardware-model.md, "Motor and driver"), written piecewise and in maxon's units
(speed constant in rpm/V), not with the package's envelope functions.
"""

import copy
import math

import numpy as np
import pytest
from pydrake.symbolic import Expression, Variable

from twmr_drake import TwmrParams
from twmr_drake.hardware.drivetrain import (
    DrivetrainLogic,
    GearboxConfig,
    MotorConfig,
    _on_face,
    drivetrain_torque,
    make_drivetrain_output,
)
from twmr_drake.hardware.system import load_profile
from twmr_drake.model.params import ResistanceModel
from twmr_drake.scenarios import builtin_scenario
from twmr_drake.sim.runner import simulate

T = 0.01
R_WHEEL = 0.08  # the paper's wheel radius [m]
PROFILE = load_profile("hardware")


def rpm_to_rad_s(n):
    return n * 2.0 * math.pi / 60.0


from drivetrain_helpers import drive_output, logic_for  # noqa: E402


def state_at_motor_speed(motor, omega_m):
    """Upright, still body; the wheel turning so that the motor runs at ω_m [rad/s]."""
    return [0.0, R_WHEEL * omega_m / motor.gear_ratio, 0.0, 0.0]


def delivered(logic, omega_m, command):
    """Wheel torque [N·m] the C++ law gives, current settled (no lag), no friction or backlash."""
    state = state_at_motor_speed(logic.motor, omega_m)
    memory = logic.update(state, 0.0, command, logic.initial_memory())
    return drive_output(logic, state, command, memory)


def datasheet_envelope(motor, n_rpm):
    """(lowest, highest) wheel torque [N·m] at motor speed n [rpm], from the motor equation.

    Highest: the driver applies +V; the current (V − n/k_n)/R (k_n the speed constant [rpm/V]) is
    capped at ±I_max.  Lowest: −V, current (−V − n/k_n)/R, capped the same way.
    """
    k_n = 60.0 / (2.0 * math.pi * motor.torque_constant)  # rpm/V
    emf = n_rpm / k_n  # back EMF [V]
    per_amp = motor.efficiency * motor.gear_ratio * motor.torque_constant
    i_max = motor.current_limit

    def cap(i):
        return max(-i_max, min(i_max, i))

    return (
        per_amp * cap((-motor.voltage - emf) / motor.resistance),
        per_amp * cap((motor.voltage - emf) / motor.resistance),
    )


def ideal_motor(**changes):
    """The profile's motor, current loop without lag (the envelope alone)."""
    motor = copy.deepcopy(PROFILE.motor)
    motor.current_time_constant = 0.0
    for key, value in changes.items():
        setattr(motor, key, value)
    return motor


# ------------------------------------------------------------------------------------ the figures
def test_profile_no_load_wheel_speed_is_the_papers_maximum_wheel_speed():
    """r·ω₀/N with ω₀ = V/k_e: the paper's ≈ 0.35 m/s (Section IV-A), ≈ 5,500 rpm at the motor."""
    m = PROFILE.motor
    assert m.limit_voltage and m.limit_current
    assert m.torque_constant == 0.0169 and m.gear_ratio == 132.0  # the paper's figures
    assert m.back_emf_constant == m.torque_constant  # SI: V·s/rad = N·m/A
    k_n = 60.0 / (2.0 * math.pi * m.torque_constant)  # maxon's speed constant: 565 rpm/V
    assert k_n == pytest.approx(565.1, abs=0.1)
    n0 = m.voltage * k_n  # no-load speed [rpm]
    wheel = n0 / m.gear_ratio / 60.0 * 2.0 * math.pi * R_WHEEL  # [m/s]
    assert m.no_load_speed == pytest.approx(rpm_to_rad_s(n0), rel=1e-12)
    assert m.no_load_wheel_speed(TwmrParams().wheel_radius) == pytest.approx(wheel, rel=1e-12)
    assert wheel == pytest.approx(0.35, abs=0.002)
    assert n0 == pytest.approx(5515, abs=5)
    # the drive circuit's corner speed (voltage starts to bind at I_max): 90 % of no load
    corner = (m.voltage - m.resistance * m.current_limit) * k_n
    assert corner / n0 == pytest.approx(1 - 0.1 * 10 / 9.76)
    # the nominal profile has no drive train at all
    assert not load_profile("nominal").actuation


def test_motor_config_validates_the_electrical_figures():
    for bad in (dict(voltage=0.0), dict(voltage=-12.0), dict(resistance=0.0)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            MotorConfig(**bad).validate()


# ----------------------------------------------------------------------------- the envelope
@pytest.mark.parametrize("resistance", [0.1, 2.0])
def test_torque_speed_envelope_follows_the_motor_equation(resistance):
    """Full command each way at motor speeds −8000…8000 rpm: the C++ law gives the datasheet
    envelope (R = 2 Ω: the voltage binds the braking current too, (V + k_e|ω|)/R < I_max)."""
    motor = ideal_motor(resistance=resistance)
    logic = logic_for(motor)
    for n in np.linspace(-8000.0, 8000.0, 33):
        lowest, highest = datasheet_envelope(motor, n)
        omega = rpm_to_rad_s(n)
        assert delivered(logic, omega, 100.0) == pytest.approx(highest, abs=1e-9)
        assert delivered(logic, omega, -100.0) == pytest.approx(lowest, abs=1e-9)
        inside = 0.5 * (lowest + highest)  # a command the driver can follow is delivered as is
        assert delivered(logic, omega, inside) == pytest.approx(inside, abs=1e-9)


def test_available_drive_torque_falls_linearly_to_zero_at_the_no_load_speed():
    """T(ω) = ηNk_t·min(I_max, (V − k_e ω)/R) on 0 ≤ ω ≤ ω₀."""
    motor = ideal_motor()
    logic = logic_for(motor)
    eta_n_kt = 0.8 * 132 * 0.0169
    w0 = motor.voltage / 0.0169
    corner = (motor.voltage - motor.resistance * 10.0) / 0.0169
    for omega in (0.0, 0.5 * corner, corner, 0.5 * (corner + w0), 0.99 * w0, w0):
        expected = eta_n_kt * min(10.0, (motor.voltage - 0.0169 * omega) / motor.resistance)
        assert delivered(logic, omega, 100.0) == pytest.approx(expected, abs=1e-9)
    assert delivered(logic, 0.0, 100.0) == pytest.approx(17.8464)  # the current limit
    assert delivered(logic, 0.5 * (corner + w0), 100.0) == pytest.approx(0.5 * 17.8464)
    assert delivered(logic, w0, 100.0) == pytest.approx(0.0, abs=1e-9)
    assert delivered(logic, -w0, -100.0) == pytest.approx(0.0, abs=1e-9)  # the same backwards


def test_no_drive_torque_in_the_direction_of_motion_beyond_the_no_load_speed():
    """Above ω₀ even the full forward command gives no forward torque: the back EMF exceeds V and
    the motor brakes (as a generator), up to the current limit; symmetric backwards."""
    motor = ideal_motor()
    logic = logic_for(motor)
    w0 = motor.no_load_speed
    eta_n_kt = 0.8 * 132 * 0.0169
    for factor in (1.001, 1.05, 1.1, 1.5):
        omega = factor * w0
        regen = max(-10.0, (motor.voltage - 0.0169 * omega) / motor.resistance)
        for command in (100.0, 5.0, 0.0):
            forward = delivered(logic, omega, command)
            assert forward <= 0.0
            assert forward == pytest.approx(eta_n_kt * regen, abs=1e-9)
            assert delivered(logic, -omega, -command) == pytest.approx(-forward, abs=1e-9)
    assert delivered(logic, 1.5 * w0, 0.0) == pytest.approx(-17.8464)  # capped at I_max


def test_braking_when_the_wheel_is_back_driven():
    """The command opposes the motion (gravity or a push back-drives the motor): the driver
    reverses the voltage, the back EMF adds to it, so the braking current reaches I_max at every
    speed (V/R = 97.6 A ≫ 10 A); with R = 2 Ω it is limited to (V + k_e|ω|)/R."""
    eta_n_kt = 0.8 * 132 * 0.0169
    stiff = logic_for(ideal_motor())
    w0 = stiff.motor.no_load_speed
    for omega in (0.1 * w0, 0.9 * w0, 1.2 * w0):
        assert delivered(stiff, omega, -100.0) == pytest.approx(-17.8464)
        assert delivered(stiff, -omega, 100.0) == pytest.approx(17.8464)
        if omega < w0:  # below the no-load speed a gentle brake is given as commanded
            assert delivered(stiff, omega, -3.0) == pytest.approx(-3.0)
    weak = logic_for(ideal_motor(resistance=2.0))
    for omega in (0.0, 0.2 * w0, 0.5 * w0, 1.0 * w0):
        limit = min(10.0, (9.76 + 0.0169 * omega) / 2.0)
        assert delivered(weak, omega, -100.0) == pytest.approx(-eta_n_kt * limit)


def test_without_the_voltage_limit_only_the_current_limit_remains():
    logic = logic_for(ideal_motor(limit_voltage=False))
    for omega in (0.0, 577.0, 2000.0):
        assert delivered(logic, omega, 100.0) == pytest.approx(17.8464)
        assert delivered(logic, -omega, -100.0) == pytest.approx(-17.8464)
    free = logic_for(ideal_motor(limit_voltage=False, limit_current=False))
    assert delivered(free, 2000.0, 100.0) == pytest.approx(100.0)


# -------------------------------------------------------------------- current loop and free flight
def test_current_loop_lag_stays_inside_the_envelope():
    """The loop relaxes from i_k towards the envelope-clipped target; the voltage limit acts at
    once, so the mean is clipped again (a current carried over from a slower period cannot
    exceed what the voltage allows at the present speed)."""
    tau = 0.0005
    motor = ideal_motor(current_time_constant=tau)
    logic = logic_for(motor)
    c = (tau / T) * (1 - math.exp(-T / tau))
    w0 = motor.no_load_speed
    omega = 0.95 * w0
    state = state_at_motor_speed(motor, omega)
    highest = 0.8 * 132 * 0.0169 * (9.76 - 0.0169 * omega) / 0.1  # 8.72 N·m
    # i_k at the full current, command at full: the mean cannot exceed the voltage's torque
    memory = logic.update([0.0] * 4, 0.0, 17.8464, logic.initial_memory())  # settled at rest
    assert memory[DrivetrainLogic.I_CURRENT] == pytest.approx(17.8464)
    assert drive_output(logic, state, 100.0, memory) == pytest.approx(highest, abs=1e-9)
    # reversing: the mean of the exponential from +17.85 towards −17.85 (inside the envelope)
    expected = -17.8464 + (17.8464 + 17.8464) * c
    assert drive_output(logic, state, -100.0, memory) == pytest.approx(expected, abs=1e-9)
    # the current tracked by the sampled logic after the period, at this speed
    nxt = logic.update(state, 0.0, -100.0, memory)
    expected_i = -17.8464 + (17.8464 + 17.8464) * math.exp(-T / tau)
    assert nxt[DrivetrainLogic.I_CURRENT] == pytest.approx(expected_i, abs=1e-9)
    nxt = logic.update(state, 0.0, 100.0, memory)
    assert nxt[DrivetrainLogic.I_CURRENT] == pytest.approx(highest, abs=1e-9)


def test_rotor_in_the_play_runs_up_to_the_no_load_speed_and_no_further():
    """Free flight (no tooth torque) under the full command: Jψ̈ = T(ψ̇) saturates at ω₀/N,
    with the electrical time constant of the rotor J/(ηN²k_t k_e/R) ≈ 1 ms."""
    motor = ideal_motor()
    logic = logic_for(motor, GearboxConfig(backlash=True))
    J = 24.2e-7 * 132**2
    w_end = 9.76 / 0.0169 / 132  # 4.375 rad/s at the wheel shaft
    torque = logic.rotor_torque(100.0, 17.8464)
    assert callable(torque)
    rates = [0.0]
    for _ in range(20):  # 20 free-flight pieces of 5 ms
        rates.append(logic.free_flight(0.0, rates[-1], torque, 0.005)[1])
    assert max(rates) <= w_end * (1 + 1e-9)
    assert rates[-1] == pytest.approx(w_end, rel=1e-6)
    # at first the current limit alone: ψ̇ = (ηNk_t I_max/J)·t until the corner speed
    assert rates[1] == pytest.approx(17.8464 / J * 0.005, rel=1e-9)
    # with friction the rotor settles where the voltage's torque meets the friction
    fr = ResistanceModel(viscous=0.05)
    lossy = logic_for(motor, GearboxConfig(backlash=True), drive_resistance=fr)
    rate = 0.0
    for _ in range(20):
        rate = lossy.free_flight(0.0, rate, lossy.rotor_torque(100.0, 17.8464), 0.005)[1]
    damping = 0.8 * 132**2 * 0.0169**2 / 0.1
    assert rate == pytest.approx(w_end * damping / (damping + 0.05), rel=1e-6)


# ---------------------------------------------------------------------- symbolic = float, in C++
def test_symbolic_law_equals_the_float_law_on_random_states(rng):
    """The law the compiled plant evaluates (Expression, in C++) and its float evaluation agree
    everywhere in the envelope's pieces, with backlash, friction, stiction and the current lag."""
    motor = copy.deepcopy(PROFILE.motor)
    logic = logic_for(
        motor,
        copy.deepcopy(PROFILE.gearbox),
        drive_resistance=copy.deepcopy(PROFILE.drive_resistance),
    )
    system = make_drivetrain_output(logic)
    ctx = system.CreateDefaultContext()
    names = ["x", "v", "th", "w", "push", "u", "i", "f", "tx", "dry", "c0", "gv", "gth", "gw", "gf"]
    var = [Variable(n) for n in names]
    e = [Expression(v) for v in var]
    law = drivetrain_torque(logic, e[1], e[2], e[3], e[4], e[5], e[6:])
    w_max = 1.6 * motor.no_load_wheel_rate
    for k in range(300):
        rate = rng.uniform(-w_max, w_max)
        th, w = rng.normal(0.0, 0.2), rng.normal(0.0, 1.0)
        v = R_WHEEL * (rate + w)
        values = [
            float(rng.normal()),
            float(v),
            float(th),
            float(w),
            float(rng.normal(0.0, 5.0)),
            float(rng.uniform(-30.0, 30.0)),
            float(rng.uniform(-17.8464, 17.8464)),
            float(rng.choice([-1.0, 0.0, 1.0])),
            float(rng.normal(0.0, 0.5) if k % 2 else 0.0),
            float(rng.normal(0.0, 0.05)),
            *[float(z) for z in rng.normal(0.0, 1.0, size=5)],
        ]
        plain = drivetrain_torque(logic, *values[1:6], values[6:])
        assert isinstance(plain, float)
        env = dict(zip(var, values))
        assert law.Evaluate(env) == pytest.approx(plain, rel=1e-12, abs=1e-12)
        system.get_input_port().FixValue(ctx, values)
        assert system.get_output_port().Eval(ctx)[0] == pytest.approx(plain, rel=1e-12, abs=1e-12)
        # the sampled logic's own mirror of the motor torque
        u_m = logic.motor_torque(values[5], values[6], values[1] / R_WHEEL - values[3])
        bare = drivetrain_torque(
            logic_for(motor), *values[1:6], [values[6], 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        )
        assert u_m == pytest.approx(bare, rel=1e-12, abs=1e-12)


# ------------------------------------------------------------------------------- closed loop
def test_closed_loop_wheel_rate_saturates_at_the_no_load_speed():
    """The FLC asked to cruise at 0.5 m/s (fig15's reference, v_m = 0.5): the motor's speed
    relative to the body saturates at the no-load speed (the robot then cannot keep the body up
    and falls), where the current limit alone let the wheel run several times faster."""
    scenario = copy.deepcopy(builtin_scenario("fig15"))
    scenario.reference.max_velocity = 0.5
    scenario.duration = 4.0
    off = copy.deepcopy(PROFILE)
    off.motor.limit_voltage = False
    w0 = PROFILE.motor.no_load_wheel_rate  # 4.375 rad/s at the wheel shaft
    rates = {}
    for tag, hardware in (("on", PROFILE), ("off", off)):
        r = simulate(scenario, hardware=hardware, compute_metrics=False)
        rates[tag] = np.abs(r.state[:, 1] / R_WHEEL - r.state[:, 3])
    assert np.max(rates["on"]) <= w0
    assert np.max(rates["on"]) > 0.99 * w0  # at the no-load speed, less the friction's droop
    assert np.max(rates["off"]) > 2.0 * w0


def test_rotor_flight_uses_the_flat_envelope_only_inside_the_corner_band():
    logic = logic_for(ideal_motor(), GearboxConfig(backlash=True))
    corner = (9.76 - 0.1 * 10.0) / 0.0169 / 132  # 3.93 rad/s at the wheel shaft
    assert logic.corner_rate == pytest.approx(corner)
    J = 24.2e-7 * 132**2
    # 5 ms at the current limit: 2.1 rad/s, inside the band, the constant-acceleration flight
    psi, rate = logic.fly(0.0, 0.0, 100.0, 17.8464, 0.005)
    acc = 17.8464 / J
    assert rate == pytest.approx(acc * 0.005, rel=1e-12) and rate < corner
    assert psi == pytest.approx(0.5 * acc * 0.005**2, rel=1e-12)
    # 20 ms would reach 8.5 rad/s at the current limit alone: the voltage stops it at ω₀/N
    psi, rate = logic.fly(0.0, 0.0, 100.0, 17.8464, 0.02)
    assert corner < rate <= 9.76 / 0.0169 / 132
    full = logic.free_flight(0.0, 0.0, logic.rotor_torque(100.0, 17.8464), 0.02)
    assert (psi, rate) == full


def test_sampled_gate_sees_the_voltage_limit_end_the_contact():
    """Engaged on the + face with the full forward command while the wheel side speeds up from
    0.9 ω₀ to 1.2 ω₀ (motor speed): the C++ law's tooth torque changes sign within the period
    (the motor brakes above ω₀), and the sampled logic detects the separation; without the voltage
    limit the contact holds."""
    w0 = 9.76 / 0.0169 / 132
    start = [0.0, R_WHEEL * 0.9 * w0, 0.0, 0.0]
    end = [R_WHEEL * 1.05 * w0 * T, R_WHEEL * 1.2 * w0, 0.0, 0.0]
    gearbox = GearboxConfig(backlash=True, initial_position=1.0)
    for limit, engaged in ((True, False), (False, True)):
        logic = logic_for(ideal_motor(limit_voltage=limit), gearbox)
        memory = logic.update(start, 0.0, 100.0, logic.initial_memory())
        assert memory[DrivetrainLogic.I_FACE] == 1.0
        assert drive_output(logic, start, 100.0, memory) > 0.0  # pushing at the start
        assert (drive_output(logic, end, 100.0, memory) > 0.0) == engaged  # and at the end?
        nxt = logic.update(end, 0.0, 100.0, memory)
        stays = nxt[DrivetrainLogic.I_FACE] == 1.0 and nxt[DrivetrainLogic.I_TRANSFER] == 0.0
        assert stays == engaged


FACE_CASES = [
    (f, d, j)
    for f in (1.0, -1.0, 0.0)
    for d, j in ((0.3, 0.1), (0.1, 0.3), (0.2, 0.2), (-0.05, 0.02), (0.0, -0.0), (1e-300, 0.0))
]


@pytest.mark.parametrize("face, drive, follow", FACE_CASES)
def test_the_face_law_is_the_sign_rule_for_floats_arrays_and_expressions(face, drive, follow):
    # the law as (drivetrain_torque) states it: d while f·(d − Jα) > 0, else Jα
    expected = drive if face * (drive - follow) > 0.0 else follow
    assert _on_face(face, drive, follow) == expected
    arrays = _on_face(np.array([face]), np.array([drive]), np.array([follow]))
    assert arrays[0] == expected
    f, d, j = Variable("f"), Variable("d"), Variable("j")
    law = _on_face(Expression(f), Expression(d), Expression(j))
    assert law.Evaluate({f: face, d: drive, j: follow}) == expected
