"""The figures say what they show: titles name the profile, axes carry units, legends sit off the
data, overlays draw the reference; long commands' tqdm bars stay quiet off a terminal.

Checked on the artists (never by image comparison).
"""

import dataclasses
import io
import math
import sys

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest

from twmr_drake.analysis import calibration
from twmr_drake.analysis import sensitivity as sens
from twmr_drake.analysis.compare import task_scenario
from twmr_drake.analysis.experiments import equivalent_gain_study
from twmr_drake.analysis.roa.sampled import grid_map
from twmr_drake.analysis.sweeps import load_config, run_sweep
from twmr_drake.cli.app import main
from twmr_drake.io.plotting import plot_equivalent_gains, plot_overlay, plot_result, plot_sweep
from twmr_drake.io.roa_plots import plot_comparison, plot_map
from twmr_drake.io.sensitivity_plots import plot_sensitivity
from twmr_drake.model.plant import STATE_NAMES, STATE_UNITS
from twmr_drake.scenarios import builtin_scenario
from twmr_drake.sim.runner import simulate


@pytest.fixture(autouse=True, scope="module")
def _agg():
    matplotlib.use("Agg")  # the tests have no display; the package itself selects no backend


def _short(task: str, controller: str, duration: float):
    return simulate(dataclasses.replace(task_scenario(task, controller), duration=duration))


@pytest.fixture(scope="module")
def tilt():
    return _short("tilt", "lqr", 2.0)


@pytest.fixture(scope="module")
def setpoints():
    """Two controllers on reference (3)-(4) (shared x_r) and (15) (each run's own x_r)."""
    return {
        task: {c: _short(task, c, 4.0) for c in ("lqr", "smc")}
        for task in ("setpoint", "setpoint_modified")
    }


@pytest.fixture(scope="module")
def maps():
    return [grid_map(c, "theta_thetadot", n=5, duration=1.0) for c in ("lqr", "linear_2k")]


def _visible_axes(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def _legends(fig):
    return list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]


def _assert_legends_off_the_data(fig):
    """Every legend's box is disjoint from every visible axes' box (the data area)."""
    fig.canvas.draw()
    legends = _legends(fig)
    assert legends, "no legend"
    for legend in legends:
        box = legend.get_window_extent()
        for ax in _visible_axes(fig):
            assert not box.overlaps(ax.get_window_extent()), (legend, ax.get_title())


def _units(label: str) -> str:
    return label[label.index("[") + 1 : label.rindex("]")] if "[" in label else ""


def _legend_labels(fig):
    return [t.get_text() for legend in _legends(fig) for t in legend.get_texts()]


def test_plot_result_names_the_profile_labels_units_and_keeps_the_legend_off(tilt):
    fig = plot_result(tilt)
    assert "(nominal profile)" in fig.get_suptitle()
    assert "(hardware profile)" in plot_result(tilt, profile="hardware").get_suptitle()
    axes = fig.axes
    for i in range(4):
        assert axes[i].get_ylabel() == f"{STATE_NAMES[i]} [{STATE_UNITS[i]}]"
    assert _units(axes[4].get_ylabel()) == "N·m" and _units(axes[4].get_xlabel()) == "s"
    assert "reference" in _legend_labels(fig)
    _assert_legends_off_the_data(fig)
    plt.close("all")


def test_plot_result_writes_and_closes(tmp_path, tilt):
    path = tmp_path / "fig.png"
    plot_result(tilt, path)
    assert path.stat().st_size > 10_000 and not plt.get_fignums()


def _content(fig):
    """What a result figure shows: per axes its limits, labels and lines' data, patches' extents;
    the legend's labels and the title."""
    fig.canvas.draw()
    axes = [
        (
            ax.get_xlim(),
            ax.get_ylim(),
            ax.get_ylabel(),
            ax.get_xlabel(),
            [(ln.get_linestyle(), ln.get_color(), ln.get_xydata().tolist()) for ln in ax.lines],
            [p.get_extents().bounds for p in ax.patches],
        )
        for ax in fig.axes
    ]
    return axes, _legend_labels(fig), fig.get_suptitle()


def test_a_written_figure_shows_only_its_own_run(tmp_path, tilt):
    # The figure of written runs is redrawn run after run: nothing of the run before may remain
    # (a fall line, a push, data limits, legend entries).
    pushed = simulate(
        dataclasses.replace(
            builtin_scenario("fig8"),
            duration=3.0,
            push=dataclasses.replace(builtin_scenario("fig8").push, start=1.0),
            initial_state=[0.0, 0.0, 0.4, 0.0],
        )
    )
    assert pushed.fell_at is not None  # a push and a fall, then a run with neither
    for result in (pushed, tilt, pushed):
        written = plot_result(result, tmp_path / "run.png")
        assert _content(written) == _content(plot_result(result))
        plt.close("all")
    assert not plt.get_fignums()


def test_equivalent_gains_label_both_axes_with_units():
    arrays, _ = equivalent_gain_study(builtin_scenario("fig18"))
    fig = plot_equivalent_gains(arrays, profile="hardware")
    assert "(hardware profile)" in fig.get_suptitle()
    for j, ax in enumerate(fig.axes):
        assert _units(ax.get_xlabel()) == STATE_UNITS[j]
        # The gain's unit is the torque's per the error's: k_j e_j is a torque.
        per = STATE_UNITS[j] if "/" not in STATE_UNITS[j] else f"({STATE_UNITS[j]})"
        assert ax.get_ylabel().startswith(f"k{j + 1}(") and _units(ax.get_ylabel()) == (
            f"N·m/{per}"
        )
    assert "every profile" in plot_equivalent_gains(arrays).get_suptitle()
    _assert_legends_off_the_data(fig)
    plt.close("all")


@pytest.mark.parametrize("task", ["setpoint", "setpoint_modified"])
def test_overlay_draws_the_reference_names_the_profile_and_labels_units(setpoints, task):
    results = setpoints[task]
    fig = plot_overlay(results, title=task)
    assert fig.get_suptitle().startswith(task) and "(nominal profile)" in fig.get_suptitle()
    ax_x, ax_theta, ax_u = fig.axes
    assert ax_x.get_ylabel() == f"{STATE_NAMES[0]} [{STATE_UNITS[0]}]"
    assert ax_theta.get_ylabel() == f"{STATE_NAMES[2]} [{STATE_UNITS[2]}]"
    assert _units(ax_u.get_ylabel()) == "N·m" and _units(ax_u.get_xlabel()) == "s"

    def drawn(ax, r, column):
        return any(
            len(line.get_ydata()) >= len(r.t)
            and np.allclose(line.get_ydata()[: len(r.t)], r.reference[:, column])
            and line.get_linestyle() == "--"
            for line in ax.get_lines()
        )

    for r in results.values():  # each run's reference x_r and θ_r is on the axes, dashed
        assert drawn(ax_x, r, 0) and drawn(ax_theta, r, 2)
        assert not np.allclose(r.reference[:, 0], 0.0)  # a moving reference, not a flat line
    assert any(np.allclose(line.get_ydata(), 1.5) for line in ax_x.get_lines())  # x_d
    labels = _legend_labels(fig)
    assert any(lab.startswith(f"reference {STATE_NAMES[0]}_r") for lab in labels)
    assert any(lab.startswith(f"reference {STATE_NAMES[2]}_r") for lab in labels)
    assert any("1.5" in lab for lab in labels) and set(results) <= set(labels)
    _assert_legends_off_the_data(fig)
    plt.close("all")


def test_slope_overlay_draws_the_equilibrium_lean_once_though_a_run_fell():
    results = {c: _short("slope", c, 2.0) for c in ("lqr", "flc")}
    assert results["flc"].status == "fell" and len(results["flc"].t) < len(results["lqr"].t)
    fig = plot_overlay(results, title="slope")
    p = results["lqr"].scenario.plant.params
    phi = math.radians(results["lqr"].scenario.slope_deg)
    theta_e = math.asin(  # (11)
        p.wheel_radius
        * math.sin(phi)
        * (p.pendulum_mass + p.wheel_mass)
        / (p.pendulum_mass * p.com_distance)
    )
    dashed = [line for line in fig.axes[1].get_lines() if line.get_linestyle() == "--"]
    assert len(dashed) == 1 and np.allclose(dashed[0].get_ydata(), theta_e)
    assert len(dashed[0].get_ydata()) == len(results["lqr"].t)
    assert f"reference {STATE_NAMES[2]}_r" in _legend_labels(fig)
    plt.close("all")


def test_roa_map_legend_is_off_the_map_and_the_title_names_the_profile(maps):
    ax = plot_map(maps[0], certificate=(np.eye(4), 0.1))
    fig = ax.figure
    assert "(nominal profile)" in ax.get_title()
    assert [_units(ax.get_xlabel()), _units(ax.get_ylabel())] == [STATE_UNITS[2], STATE_UNITS[3]]
    assert any(lab.startswith("certified") for lab in _legend_labels(fig))
    _assert_legends_off_the_data(fig)
    plt.close("all")


def test_roa_comparison_has_one_legend_off_every_panel(maps):
    fig = plot_comparison(maps, title="sampled ROA")
    assert "nominal profile" in fig.get_suptitle()
    for ax in _visible_axes(fig):
        assert "[" in ax.get_xlabel() and "[" in ax.get_ylabel()
    assert len(fig.legends) == 1 and not any(ax.get_legend() for ax in fig.axes)
    _assert_legends_off_the_data(fig)
    plt.close("all")


def test_sweep_figure_names_the_profile_and_shows_the_rates():
    config = load_config()
    config.samples, config.controllers, config.duration = 6, ["lqr", "flc"], 2.0
    summary = run_sweep(config, workers=1, progress=False)
    fig = plot_sweep(summary)
    assert "(nominal profile)" in fig.get_suptitle()
    assert "(hardware profile)" in plot_sweep(summary, profile="hardware").get_suptitle()
    (ax,) = fig.axes
    assert _units(ax.get_ylabel()) == "%" and ax.get_xlabel() == "controller"
    heights = [bar.get_height() for bar in ax.patches]
    for k, c in enumerate(config.controllers):  # settled bars first, then upright bars
        r = summary["results"][c]
        assert heights[k] == pytest.approx(100 * r["settled"] / r["n"])
        assert heights[len(config.controllers) + k] == pytest.approx(
            100 * (r["n"] - r["fell"]) / r["n"]
        )
    _assert_legends_off_the_data(fig)
    plt.close("all")


def _linear_margin(task):
    """A sensitivity evaluator without simulation: the margin is linear in the stiction."""
    _, _, values, spec, _ = task
    margin = values["drive_resistance.stiction"] / 0.15 - 0.4
    return {
        "experiments": {
            n: {"agrees": margin >= 0, "margin": margin, "status": "completed"} for n, _ in spec
        }
    }


def test_sensitivity_figure_names_the_profile_and_labels_its_axes():
    box = sens.select_parameters(["drive_resistance.stiction"])
    study = sens.study(
        box,
        experiments=("fig9",),
        points=3,
        trajectories=0,
        evaluator=_linear_margin,
        workers=1,
        progress=False,
    )
    fig = plot_sensitivity(study)
    ax = fig.axes[0]
    assert "(hardware profile)" in ax.get_title()
    assert ax.get_xlabel() and ax.get_ylabel() and fig.axes[1].get_ylabel()  # the colour bar
    assert [t.get_text() for t in ax.get_yticklabels()] == ["drive_resistance.stiction"]


# ------------------------------------------------------------------------------ progress bars
class _Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize(
    "argv, bar",
    [
        (["compare", "--controllers", "lqr", "--tasks", "tilt"], "compare (nominal)"),
        (["roa-map", "--controller", "lqr", "--grid", "3", "--duration", "0.5"], "roa-map"),
    ],
)
def test_a_bar_only_on_a_terminal(tmp_path, capsys, monkeypatch, argv, bar):
    assert main(argv + ["--out", str(tmp_path / "quiet")]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # capsys's stderr is no terminal: the bar prints nothing
    assert captured.out  # the per-run lines still go to stdout
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(argv + ["--out", str(tmp_path / "loud")]) == 0
    assert bar in terminal.getvalue()


def test_calibration_bars_follow_the_progress_argument(capsys, monkeypatch):
    for progress in (print, None):
        with calibration._bar(3, "search", progress) as bar:
            bar.update(3)
    assert capsys.readouterr().err == ""
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    with calibration._bar(2, "search", print) as bar:
        bar.update(2)
    with calibration._bar(2, "quiet", None) as bar:  # no progress: never a bar
        bar.update(2)
    text = terminal.getvalue()
    assert "calibrate: search" in text and "2/2" in text and "quiet" not in text


def test_the_legend_check_catches_a_legend_on_the_data():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="data")
    ax.legend(loc="upper right")
    with pytest.raises(AssertionError):
        _assert_legends_off_the_data(fig)
    plt.close(fig)


def test_titles_name_the_hardware_profile_of_hardware_runs(tilt):
    scenario = dataclasses.replace(task_scenario("tilt", "lqr"), duration=0.5)
    hardware = simulate(scenario, hardware="hardware")
    assert "(hardware profile)" in plot_result(hardware).get_suptitle()
    both = plot_overlay({"nominal": tilt, "hardware": hardware}, title="tilt")
    assert both.get_suptitle() == "tilt (nominal and hardware profiles)"
    plt.close("all")
