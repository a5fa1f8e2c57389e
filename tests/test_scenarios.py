"""Typed YAML scenarios: the shipped experiments, the round trip, tags, and the errors."""

import dataclasses
import math

import pytest

from twmr_drake.errors import ScenarioError
from twmr_drake.scenarios import (
    Ftpc,
    Fuzzy,
    Linear,
    ModifiedTrajectory,
    Push,
    Regulation,
    Scenario,
    Smc,
    Trajectory,
    builtin_scenario,
    builtin_scenario_names,
    dump_scenario,
    load_scenario,
    load_scenario_text,
    validate_scenario,
)

PAPER_FIGURES = [
    "eq13",
    "fig10",
    "fig11",
    "fig11_delta0",
    "fig12",
    "fig12_lqr_surface",
    "fig13",
    "fig15",
    "fig16",
    "fig17",
    "fig18",
    "fig7",
    "fig8",
    "fig9",
]

# The shipped scenarios: controller and reference types, as the paper describes the experiments.
EXPECTED_TYPES = {
    "fig7": (Linear, Regulation),
    "fig8": (Fuzzy, Regulation),
    "fig9": (Linear, Regulation),
    "fig10": (Linear, Regulation),
    "fig13": (Fuzzy, Regulation),
    "fig15": (Fuzzy, Trajectory),
    "fig16": (Fuzzy, ModifiedTrajectory),
    "fig17": (Fuzzy, ModifiedTrajectory),
    "fig18": (Fuzzy, Regulation),
    "fig11": (Ftpc, Regulation),
    "fig11_delta0": (Ftpc, Regulation),
    "fig12": (Smc, Regulation),
    "fig12_lqr_surface": (Smc, Regulation),
    "eq13": (Fuzzy, Regulation),
}


def test_builtin_names_are_the_paper_experiments():
    assert builtin_scenario_names() == sorted(PAPER_FIGURES)


@pytest.mark.parametrize("name", PAPER_FIGURES)
def test_every_shipped_scenario_loads_with_its_types(name):
    s = builtin_scenario(name)
    assert isinstance(s, Scenario) and s.name == name
    controller, reference = EXPECTED_TYPES[name]
    assert type(s.controller) is controller and type(s.reference) is reference
    assert s.controller_period == 0.01
    assert validate_scenario(s) is s


@pytest.mark.parametrize("name", PAPER_FIGURES)
def test_yaml_round_trip(name):
    s = builtin_scenario(name)
    text = dump_scenario(s)
    again = load_scenario_text(text)
    assert again == s
    assert dump_scenario(again) == text


def test_round_trip_of_a_scenario_with_every_optional_field():
    s = Scenario(
        name="full",
        duration=12.0,
        slope_deg=2.0,
        initial_state=[0.1, 0.0, 0.02, 0.0],
        controller=Fuzzy(output_parameters=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]),
        reference=ModifiedTrajectory(
            setpoint=0.5, stop_time=10.0, ramp_down_end=9.0, cruise_end=5.0
        ),
        pendulum_reference=0.03,
        feedforward_torque=0.07,
        push=Push(start=3.0, force=-4.0, duration=0.2),
        torque_limit=17.8,
        computation_delay=True,
        fall_angle_deg=60.0,
    )
    s.plant.params.pendulum_mass = 1.7
    s.plant.drive_resistance.viscous = 0.1
    again = load_scenario_text(dump_scenario(s))
    assert again == s
    assert again.plant.drive_resistance.viscous == 0.1 and again.push.force == -4.0


def test_shipped_values_of_fig7_and_fig13():
    fig7 = builtin_scenario("fig7")
    assert (
        fig7.initial_state == [0.0, 0.0, 0.3, 0.0] and fig7.controller.gains is None
    )  # LQR designed from q, r
    assert fig7.controller.q == [100.0, 0.1, 900.0, 1.0] and fig7.controller.r == 1.0
    fig13 = builtin_scenario("fig13")  # the paper's printed theta_r, tau_s and slope
    assert (
        fig13.slope_deg == 4.3
        and fig13.pendulum_reference == 0.09
        and fig13.feedforward_torque == 0.1855
    )
    assert fig13.slope == pytest.approx(math.radians(4.3))


def test_unknown_builtin_name():
    with pytest.raises(ScenarioError, match=r"unknown scenario 'fig99'.*fig7"):
        builtin_scenario("fig99")


# ------------------------------------------------------------------------------------------ tags
@pytest.mark.parametrize(
    "text, cls, check",
    [
        (
            "controller: !Linear {gains: [-20, -1, -70, -3]}",
            Linear,
            lambda c: c.gains == [-20.0, -1.0, -70.0, -3.0],
        ),
        (
            "controller: !Linear {q: [1, 2, 3, 4], r: 0.5}",
            Linear,
            lambda c: c.gains is None and c.r == 0.5,
        ),
        (
            "controller: !Fuzzy {ranges: [1, 1, 1, 1]}",
            Fuzzy,
            lambda c: c.ranges == [1.0] * 4 and c.gains == [-10.0, -0.5, -35.0, -1.5],
        ),
        ("controller: !Fuzzy {}", Fuzzy, lambda c: c.output_parameters is None),
        (
            "controller: !Fuzzy {output_parameters: [1, 2, 3, 4, 5, 6, 7, 8]}",
            Fuzzy,
            lambda c: c.output_parameters == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0],
        ),
    ],
)
def test_controller_chosen_by_tag(text, cls, check):
    s = load_scenario_text("name: t\n" + text + "\n")
    assert type(s.controller) is cls and check(s.controller)


@pytest.mark.parametrize(
    "text, cls, check",
    [
        ("reference: !Regulation {position: 0.25}", Regulation, lambda r: r.position == 0.25),
        (
            "reference: !Trajectory {setpoint: 1.0}",
            Trajectory,
            lambda r: r.setpoint == 1.0 and r.max_velocity == 0.1,
        ),
        (
            "reference: !ModifiedTrajectory {max_velocity: 0.2}",
            ModifiedTrajectory,
            lambda r: r.max_velocity == 0.2 and r.setpoint == 1.5,
        ),
    ],
)
def test_reference_chosen_by_tag(text, cls, check):
    s = load_scenario_text("name: t\nduration: 25\n" + text + "\n")
    assert type(s.reference) is cls and check(s.reference)


def test_defaults_when_controller_and_reference_are_absent():
    s = load_scenario_text("name: bare\n")
    assert type(s.controller) is Linear and s.controller.gains is None
    assert type(s.reference) is Regulation and s.reference.position == 0.0
    assert s.push is None and s.torque_limit is None and s.duration == 10.0


# --------------------------------------------------------------------------------------- errors
BAD = {
    "unknown key": ("bogus_key: 1", r"bogus_key"),
    "unknown nested key": ("controller: !Linear {gainz: [1, 2, 3, 4]}", r"gainz"),
    "zero controller_period": (
        "controller_period: 0.0",
        r"controller_period must be in \[0.0001, 0.2\] s",
    ),
    "negative controller_period": (
        "controller_period: -0.01",
        r"controller_period must be in \[0.0001, 0.2\] s",
    ),
    "nan controller_period": (
        "controller_period: .nan",
        r"controller_period must be in \[0.0001, 0.2\] s",
    ),
    "period longer than run": (
        "duration: 0.05\ncontroller_period: 0.1",
        r"controller_period .* longer than the duration",
    ),
    "non-positive duration": ("duration: 0", r"duration must be in \(0, 600\] s"),
    "unknown controller tag": ("controller: !Bogus {gains: [1, 2, 3, 4]}", r"Bogus"),
    "unknown reference tag": ("reference: !Ramp {position: 0}", r"Ramp"),
    "wrong type (string for float)": ("duration: ten", r"ten"),
    "wrong type (scalar for list)": ("initial_state: 3", r"initial_state: must be a list"),
    "wrong length of initial_state": (
        "initial_state: [0, 0, 0]",
        r"initial_state must be 4 finite numbers",
    ),
    "push past the end": (
        "duration: 5\npush: {start: 4.95, force: 10, duration: 0.1}",
        r"push from 4.95 s for 0.1 s ends after the run's duration 5.0 s",
    ),
    "push before the start": ("push: {start: -1.0}", r"push.start must be >= 0"),
    "push of zero duration": (
        "push: {start: 1.0, duration: 0.0}",
        r"push.duration must be positive",
    ),
    "reference period differs": (
        "reference: !Trajectory {period: 0.02}",
        r"reference.period 0.02 differs from controller_period 0.01",
    ),
    "modified reference period differs": (
        "controller_period: 0.005\nreference: !ModifiedTrajectory {}",
        r"reference.period 0.01 differs from controller_period 0.005",
    ),
    "reference times out of order": (
        "reference: !Trajectory {cruise_end: 0.5}",
        r"reference: .*ramp_up_end",
    ),
    "theta beyond fall angle": (
        "initial_state: [0, 0, 1.5, 0]",
        r"initial_state theta = 1.5 rad is already beyond fall_angle_deg = 80",
    ),
    "theta beyond a smaller fall angle": (
        "initial_state: [0, 0, -0.3, 0]\nfall_angle_deg: 10",
        r"already beyond fall_angle_deg = 10",
    ),
    "bad fall angle": ("fall_angle_deg: 200", r"fall_angle_deg must be in \(0, 180\]"),
    "slope without equilibrium": ("slope_deg: 70", r"slope .* has no equilibrium"),
    "negative mass": (
        "plant: {params: {wheel_mass: -1.0}}",
        r"TwmrParams.wheel_mass must be positive",
    ),
    "zero wheel radius": (
        "plant: {params: {wheel_radius: 0.0}}",
        r"TwmrParams.wheel_radius must be positive",
    ),
    "negative friction": (
        "plant: {drive_resistance: {viscous: -0.1}}",
        r"ResistanceModel.viscous must be non-negative",
    ),
    "non-positive torque_limit": ("torque_limit: 0", r"torque_limit must be positive or null"),
    "linear gains of wrong size": (
        "controller: !Linear {gains: [1, 2, 3]}",
        r"controller.gains must be 4 finite numbers",
    ),
    "negative LQR weight": (
        "controller: !Linear {q: [1, -2, 3, 4]}",
        r"controller.q must be 4 non-negative",
    ),
    "zero LQR R": ("controller: !Linear {r: 0}", r"controller.r must be positive"),
    "zero fuzzy range": (
        "controller: !Fuzzy {ranges: [0.5, 0, 0.5, 0.2]}",
        r"controller.ranges must be 4 positive",
    ),
    "fuzzy output parameters of wrong size": (
        "controller: !Fuzzy {output_parameters: [1, 2]}",
        r"controller.output_parameters must be 8 finite numbers",
    ),
    "infinite pendulum_reference": (
        "pendulum_reference: .inf",
        r"pendulum_reference must be finite or null",
    ),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_scenario_text_raises_naming_it(case):
    body, match = BAD[case]
    with pytest.raises(ScenarioError, match=match) as info:
        load_scenario_text("name: broken\n" + body + "\n")
    msg = str(info.value)
    assert "scenario" in msg
    if "cannot load" not in msg:  # a validation error names the scenario
        assert "'broken'" in msg


@pytest.mark.parametrize(
    "body",
    [
        "controller: {gains: [-20, -1, -70, "
        "-3]}",  # which controller? Linear and Fuzzy both have gains
        "controller: {ranges: [0.5, 0.35, 0.52, 0.2]}",
        "reference: {position: 0.1}",
        "reference: {setpoint: 1.0}",
    ],
    ids=["controller-gains", "controller-ranges", "reference-position", "reference-setpoint"],
)
def test_missing_tag_raises(body):
    """The module promises that a missing tag fails (a tagless mapping must not pick a type
    silently)."""
    with pytest.raises(ScenarioError, match=r"(?i)tag"):
        load_scenario_text("name: untagged\nduration: 25\n" + body + "\n")


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


def test_validate_scenario_rejects_a_contradictory_dataclass():
    s = dataclasses.replace(
        builtin_scenario("fig8"), duration=15.05
    )  # the push at 15 s lasts 0.1 s
    with pytest.raises(
        ScenarioError, match=r"push from 15.0 s for 0.1 s ends after the run's duration 15.05 s"
    ):
        validate_scenario(s, where="edited")
    with pytest.raises(ScenarioError, match=r"^edited 'fig8': "):
        validate_scenario(s, where="edited")


# ------------------------------------------------------------------------------------- files
def test_load_scenario_from_file(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(
        "name: mine\nduration: 3\ncontroller: !Fuzzy {}\nreference: !Regulation {position: 0.1}\n"
    )
    s = load_scenario(path)
    assert (
        s.name == "mine"
        and s.duration == 3.0
        and type(s.controller) is Fuzzy
        and s.reference.position == 0.1
    )
    assert load_scenario(str(path)) == s


def test_load_dumped_scenario_file(tmp_path):
    s = builtin_scenario("fig17")
    path = tmp_path / "fig17.yaml"
    path.write_text(dump_scenario(s))
    assert load_scenario(path) == s


def test_load_named_child_of_a_file(tmp_path):
    path = tmp_path / "several.yaml"
    path.write_text("a:\n  name: first\n  duration: 2\nb:\n  name: second\n  duration: 4\n")
    assert load_scenario(path, name="b").duration == 4.0
    assert load_scenario(path, name="a").name == "first"


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.yaml"
    with pytest.raises(ScenarioError, match=r"scenario file not found: .*nowhere\.yaml"):
        load_scenario(path)


def test_directory_is_not_a_scenario_file(tmp_path):
    with pytest.raises(ScenarioError, match="scenario file not found"):
        load_scenario(tmp_path)


@pytest.mark.parametrize(
    "body, match",
    [
        ("name: f\nbogus: 1\n", r"bogus"),
        ("name: f\ncontroller_period: -1\n", r"controller_period must be in \[0.0001, 0.2\] s"),
        ("name: f\nslope_deg: 60\n", r"no equilibrium"),
    ],
)
def test_bad_file_names_the_file(tmp_path, body, match):
    path = tmp_path / "bad_scenario.yaml"
    path.write_text(body)
    with pytest.raises(ScenarioError, match=match) as info:
        load_scenario(path)
    assert str(path) in str(info.value)
