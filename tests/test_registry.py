"""The controller registry, the paper's constants and the process-pool helper: one home per fact."""

import math

import numpy as np
import pytest

from twmr_drake.analysis.batch import DEFAULT_BOX_HALF_WIDTHS
from twmr_drake.analysis.pool import process_map, process_pool
from twmr_drake.analysis.roa.certificates import CONTROLLERS, UNAVAILABLE
from twmr_drake.analysis.roa.sampled import SLICE_HALF_WIDTHS
from twmr_drake.analysis.sweeps import SweepConfig
from twmr_drake.control import configs
from twmr_drake.control.controllers.ftpc import FtpcController
from twmr_drake.control.controllers.smc import SmcController
from twmr_drake.control.design import design_lqr
from twmr_drake.control.registry import (
    ALL_CONTROLLER_NAMES,
    CONTROLLER_NAMES,
    NAMED_CONTROLLER_NAMES,
    SELECTABLE_CONTROLLER_NAMES,
    build_controller,
    controller_config,
    fuzzy_rule_base,
)
from twmr_drake.model import paper
from twmr_drake.scenarios import (
    Ftpc,
    Fuzzy,
    Linear,
    Scenario,
    Smc,
    builtin_scenario,
    dump_scenario,
    load_scenario_text,
)
from twmr_drake.sim.diagram import make_controller


@pytest.mark.parametrize("name", NAMED_CONTROLLER_NAMES)
def test_every_name_builds_its_controller(name):
    config = controller_config(name)
    assert config == controller_config(name) and config is not controller_config(name)
    system = build_controller(
        config, period=paper.CONTROLLER_PERIOD, feedforward_torque=0.1, torque_limit=5.0
    )
    assert system.GetOutputPort("torque").size() == 1
    assert system.GetInputPort("state").size() == 4
    # the config survives the scenario's YAML (tag included) and builds the same way there
    s = load_scenario_text(dump_scenario(Scenario(name=name, controller=config)))
    assert s.controller == config and type(s.controller) is type(config)
    assert type(make_controller(s, 0.0)) is type(system)


def test_names_and_configs():
    assert ALL_CONTROLLER_NAMES[: len(CONTROLLER_NAMES)] == CONTROLLER_NAMES
    assert controller_config("lqr") == Linear(gains=None)
    assert controller_config("linear_k").gains == list(paper.EXPERIMENTAL_GAINS)
    assert controller_config("linear_2k").gains == [-20.0, -1.0, -70.0, -3.0]
    np.testing.assert_allclose(controller_config("flc_lqr").gains, paper.PAPER_LQR_GAINS, atol=5e-5)
    np.testing.assert_allclose(design_lqr().K, paper.PAPER_LQR_GAINS, atol=5e-5)
    assert isinstance(build_controller(Ftpc(), period=0.01, feedforward_torque=0), FtpcController)
    assert isinstance(build_controller(Smc(), period=0.01, feedforward_torque=0), SmcController)
    with pytest.raises(ValueError, match="unknown controller 'pid'.*flc_lqr"):
        controller_config("pid")
    with pytest.raises(TypeError, match="unknown controller config dict"):
        build_controller({}, period=0.01, feedforward_torque=0.0)


def test_every_list_of_controllers_is_the_registrys():
    assert tuple(DEFAULT_BOX_HALF_WIDTHS) == CONTROLLER_NAMES
    assert tuple(SLICE_HALF_WIDTHS) == SELECTABLE_CONTROLLER_NAMES
    assert tuple(SweepConfig().controllers) == CONTROLLER_NAMES
    assert set(CONTROLLERS) | set(UNAVAILABLE) == set(ALL_CONTROLLER_NAMES)
    assert not set(CONTROLLERS) & set(UNAVAILABLE)


def test_scenario_configs_are_the_control_configs():
    assert (Linear, Fuzzy, Ftpc, Smc) == (configs.Linear, configs.Fuzzy, configs.Ftpc, configs.Smc)
    assert Linear().q == list(paper.PAPER_Q) and Linear().r == paper.PAPER_R
    assert Fuzzy().gains == list(paper.EXPERIMENTAL_GAINS)
    assert Fuzzy().ranges == list(paper.PAPER_RANGES)
    assert Scenario().controller_period == paper.CONTROLLER_PERIOD


def test_shipped_scenarios_use_the_papers_numbers():
    assert builtin_scenario("fig8").controller == Fuzzy()
    assert builtin_scenario("fig9").controller.gains == list(paper.EXPERIMENTAL_GAINS)
    assert builtin_scenario("fig10").controller.gains == list(paper.DOUBLE_GAINS)
    assert builtin_scenario("fig13").slope_deg == paper.FIG13_SLOPE_DEG
    assert paper.PAPER_RANGES[2] == math.pi / 6


def test_fuzzy_rule_base_of_a_config():
    rb = fuzzy_rule_base(Fuzzy())
    np.testing.assert_allclose(rb.equivalent_gains(np.zeros(1), 0), 2 * paper.EXPERIMENTAL_GAINS[0])
    n = list(1.5 * rb.output_parameters)
    np.testing.assert_allclose(fuzzy_rule_base(Fuzzy(output_parameters=n)).output_parameters, n)


def _square(v):
    return v * v


@pytest.mark.parametrize("workers", [1, 2])
def test_process_map_keeps_task_order(workers):
    tasks = list(range(7, 0, -1))
    assert list(process_map(_square, tasks, workers)) == [v * v for v in tasks]
    with process_pool(workers) as pool:
        assert (pool is None) == (workers == 1)
        assert list(process_map(_square, tasks, pool=pool)) == [v * v for v in tasks]
