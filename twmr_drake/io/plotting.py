"""Figures in the paper's layout: x, ẋ, θ, θ̇ and u against time, with references and events.

Every title names the model profile (nominal / hardware); every axis carries its unit (the state's
names and units are :data:`~twmr_drake.model.plant.STATE_NAMES` and
:data:`~twmr_drake.model.plant.STATE_UNITS`); legends sit outside the axes (a figure legend in a
constrained layout), so they cover no data.
"""

import functools
import textwrap

import matplotlib.pyplot as plt  # the backend is the user's (the command line selects Agg)
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import AutoLocator, MaxNLocator

from twmr_drake import files
from twmr_drake.model.plant import STATE_NAMES, STATE_UNITS
from twmr_drake.sim.metrics import target_position

__all__ = [
    "TORQUE_LABEL",
    "TIME_LABEL",
    "state_label",
    "result_profile",
    "plot_result",
    "plot_equivalent_gains",
    "plot_overlay",
    "plot_sweep",
    "finish_figure",
]

#: The axis labels of the command and of time.
TORQUE_LABEL = "u [N·m]"
TIME_LABEL = "t [s]"
_TORQUE_UNIT = "N·m"


def state_label(i: int, suffix: str = "") -> str:
    """The axis label of state coordinate ``i``: its name (plus ``suffix``) and unit."""
    return f"{STATE_NAMES[i]}{suffix} [{STATE_UNITS[i]}]"


def result_profile(result) -> str:
    """The profile a result was simulated under, as far as the result tells: "hardware" when the
    hardware layer logged into it, else "nominal"."""
    return "hardware" if result.extras.get("hardware") else "nominal"


def _profile_text(profile) -> str:
    """ "nominal profile"; several profiles (a list) as "nominal and hardware profiles"."""
    if isinstance(profile, str):
        return f"{profile} profile"
    names = list(dict.fromkeys(profile))
    if len(names) == 1:
        return f"{names[0]} profile"
    return f"{', '.join(names[:-1])} and {names[-1]} profiles"


def _mark_events(ax, result):
    s = result.scenario
    if s.push is not None:
        ax.axvspan(
            s.push.start, s.push.start + s.push.duration, color="tab:orange", alpha=0.3, lw=0
        )
    if result.fell_at is not None:
        ax.axvline(result.fell_at, color="tab:red", ls="--", lw=1)


def _event_handles(result) -> list:
    handles = []
    if result.scenario.push is not None:
        handles.append(Line2D([], [], color="tab:orange", alpha=0.5, lw=6, label="push"))
    if result.fell_at is not None:
        handles.append(Line2D([], [], color="tab:red", ls="--", lw=1, label="fall"))
    return handles


def plot_result(result, path=None, *, title=None, profile=None):
    """Five stacked panels (x, ẋ, θ, θ̇, u) with the references, the push (shaded), a fall (red).

    The paper's layout (Figs. 7–17).  ``profile``: the model profile named in the title (default
    :func:`result_profile`).  With ``path``, the PNG is written and the figure closed (it is then
    the process's one :class:`_ResultFigure`, redrawn for the next run written); without, a new
    pyplot figure is returned.
    """
    if path is not None:
        return _written_figure().write(result, path, title=title, profile=profile)
    fig, axes = plt.subplots(5, 1, sharex=True, figsize=_RESULT_SIZE)
    _layout_result_axes(fig, axes)
    _draw_result(fig, axes, result, title=title, profile=profile)
    return finish_figure(fig, None, layout=False)


#: plot_result's figure size [in].
_RESULT_SIZE = (7.5, 9.5)


def _layout_result_axes(fig, axes) -> None:
    """plot_result's fixed layout, labels and grids (what does not depend on the run)."""
    # A fixed layout: the constrained engine costs as much as drawing the five panels, and these
    # panels' margins do not change (labels from STATE_NAMES, the legend in the bottom margin).
    fig.subplots_adjust(left=0.14, right=0.97, top=0.915, bottom=0.085, hspace=0.12)
    for i, ax in enumerate(axes[:4]):
        ax.set_ylabel(state_label(i))
        ax.grid(alpha=0.3)
    axes[4].set_ylabel(TORQUE_LABEL)
    axes[4].set_xlabel(TIME_LABEL)
    axes[4].grid(alpha=0.3)


def _draw_result(fig, axes, result, *, title=None, profile=None) -> None:
    """The run's lines, events, legend and title on axes laid out by :func:`_layout_result_axes`
    (and holding nothing of another run)."""
    profile = profile or result_profile(result)
    t = result.t
    for i, ax in enumerate(axes[:4]):
        ax.plot(t, result.state[:, i], lw=1.2, color="tab:blue")
        if i < 3:
            ax.plot(t, result.reference[:, i], "k--", lw=0.9)
        _mark_events(ax, result)
    axes[4].step(t, result.torque, where="post", lw=1.0, color="tab:green")
    _mark_events(axes[4], result)
    handles = [
        Line2D([], [], color="tab:blue", lw=1.2, label="simulated"),
        Line2D([], [], color="k", ls="--", lw=0.9, label="reference"),
        Line2D([], [], color="tab:green", lw=1.0, label="command u"),
        *_event_handles(result),
    ]
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncols=4, fontsize=8)
    status = result.status if result.fell_at is None else f"fell at {result.fell_at:.2f} s"
    s = result.scenario
    text = title or f"{s.name} ({_profile_text(profile)}): {s.description} ({status})"
    _set_title(fig, text, 9)


class _ResultFigure:
    """plot_result's figure for runs written to files, built once per process and redrawn.

    Building the five axes, their ticks and the text layouts costs about as much as drawing them;
    a process that writes run after run (``reproduce``'s workers) keeps one figure (a plain
    ``Figure``, outside pyplot: nothing stays open) whose axes keep their layout, labels and grids,
    and replaces the lines, events, legend and title of each run.
    """

    def __init__(self):
        self.fig = Figure(figsize=_RESULT_SIZE)
        self.axes = self.fig.subplots(5, 1, sharex=True)
        _layout_result_axes(self.fig, self.axes)

    def write(self, result, path, *, title=None, profile=None):
        for ax in self.axes:
            for artist in [*ax.lines, *ax.patches]:
                artist.remove()
        for legend in list(self.fig.legends):
            legend.remove()
        _draw_result(self.fig, self.axes, result, title=title, profile=profile)
        for ax in self.axes:  # the data limits of this run's artists only
            ax.relim()
            ax.autoscale_view()
        png = {"pil_kwargs": {"compress_level": 3}} if str(path).endswith(".png") else {}
        # (zlib level 3 instead of PIL's 6: the same pixels in 40 % less time, 10 % more bytes)
        files.save_figure(self.fig, path, dpi=_DPI, **png)
        return self.fig


@functools.cache
def _written_figure() -> _ResultFigure:
    return _ResultFigure()


def _gain_unit(j: int) -> str:
    """The unit of the gain on state j: the torque's per the state's."""
    unit = STATE_UNITS[j]
    return f"{_TORQUE_UNIT}/({unit})" if "/" in unit else f"{_TORQUE_UNIT}/{unit}"


def plot_equivalent_gains(arrays, path=None, *, title=None, profile=None):
    """The four equivalent-gain curves k_j(e_j) against the fixed gains k_j (Fig. 18).

    ``profile``: named in the title; None says that the curves are the rule base's alone (no
    simulation, so the same under every profile).
    """
    fig, axes = plt.subplots(2, 2, figsize=(8, 6.5), layout="constrained")
    for j, ax in enumerate(axes.ravel()):
        ax.plot(arrays["errors"][j], arrays["gains"][j], color="tab:blue")
        ax.axhline(arrays["fixed_gains"][j], color="k", ls="--", lw=0.9)
        ax.set_xlabel(f"e{j + 1} = {STATE_NAMES[j]} error [{STATE_UNITS[j]}]")
        ax.set_ylabel(f"k{j + 1}(e{j + 1}) [{_gain_unit(j)}]")
        ax.grid(alpha=0.3)
    handles = [
        Line2D([], [], color="tab:blue", label="FLC equivalent gain k_j(e_j)"),
        Line2D([], [], color="k", ls="--", lw=0.9, label="fixed gain k_j"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=8)
    where = _profile_text(profile) if profile else "rule base alone, the same in every profile"
    return finish_figure(fig, path, title or f"Fig. 18: equivalent gains of the FLC ({where})")


def _reference_lines(ax, results: dict, column: int, colors: dict, label: str) -> list:
    """The reference column ``column`` of the runs on ``ax``: one black dashed line when the runs
    share it (a run that fell early shares the start of it), else one dashed line per run in its
    colour; returns the legend handles."""
    longest = max(results.values(), key=lambda r: len(r.t))
    ref = np.asarray(longest.reference[:, column])
    shared = all(
        len(r.t) <= len(ref) and np.allclose(r.reference[:, column], ref[: len(r.t)])
        for r in results.values()
    )
    if shared:
        ax.plot(longest.t, ref, "k--", lw=1.0)
        return [Line2D([], [], color="k", ls="--", lw=1.0, label=label)]
    for name, r in results.items():
        ax.plot(r.t, r.reference[:, column], ls="--", lw=0.8, color=colors[name])
    return [Line2D([], [], color="grey", ls="--", lw=0.8, label=f"{label} (each run's own)")]


def plot_overlay(results: dict, path=None, *, title="", profile=None):
    """x, θ and u of several runs (name → result) on shared axes, for controller comparisons.

    Each run's reference x_r and θ_r is drawn dashed (one black line when the runs share it), the
    target x_d dotted.  ``profile``: named in the title (default: the runs' :func:`result_profile`,
    each named once); ``title``: the rest of it.
    """
    first = next(iter(results.values()))
    profile = profile or [result_profile(r) for r in results.values()]
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8.0, 7.5), layout="constrained")
    colors = {name: f"C{k % 10}" for k, name in enumerate(results)}
    for name, r in results.items():
        axes[0].plot(r.t, r.state[:, 0], lw=1.1, color=colors[name])
        axes[1].plot(r.t, r.state[:, 2], lw=1.1, color=colors[name])
        axes[2].step(r.t, r.torque, where="post", lw=0.9, color=colors[name])
    x_d = target_position(first.scenario)
    axes[0].axhline(x_d, color="grey", ls=":", lw=1.0)
    handles = [Line2D([], [], color=colors[n], lw=1.1, label=n) for n in results]
    handles += _reference_lines(axes[0], results, 0, colors, f"reference {STATE_NAMES[0]}_r")
    target = f"target {STATE_NAMES[0]}_d = {x_d:g} {STATE_UNITS[0]}"
    handles.append(Line2D([], [], color="grey", ls=":", lw=1.0, label=target))
    handles += _reference_lines(axes[1], results, 2, colors, f"reference {STATE_NAMES[2]}_r")
    for ax, label in zip(axes, (state_label(0), state_label(2), TORQUE_LABEL)):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[2].set_xlabel(TIME_LABEL)
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=8)
    text = f"{title} ({_profile_text(profile)})" if title else _profile_text(profile)
    return finish_figure(fig, path, text)


def plot_sweep(summary: dict, path=None, *, profile: str | None = None):
    """A robustness sweep's success rates (settled, and upright) per controller with their 95 %
    Wilson intervals (the summary of :func:`twmr_drake.analysis.sweeps.run_sweep`).

    ``profile``: named in the title (default: the sweep's model, "nominal" or "hardware").
    """
    results = summary["results"]
    names = list(results)
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(names) + 2.5), 4.5), layout="constrained")
    x = np.arange(len(names))
    for offset, key, ci, label, color in (
        (-0.18, "success_rate", "ci95", "settled", "tab:green"),
        (0.18, "upright_rate", "upright_ci95", "upright (did not fall)", "tab:blue"),
    ):
        rate = np.array([100 * results[c][key] for c in names])
        lo = np.array([100 * results[c][ci][0] for c in names])
        hi = np.array([100 * results[c][ci][1] for c in names])
        ax.bar(x + offset, rate, width=0.34, color=color, alpha=0.8, label=label)
        yerr = np.maximum(0.0, [rate - lo, hi - rate])  # 0, not −1e−15, at a rate of 0 or 100 %
        ax.errorbar(x + offset, rate, yerr=yerr, fmt="none", ecolor="k", lw=1)
    ax.set_xticks(x, names)
    ax.set_xlabel("controller")
    ax.set_ylabel("share of the samples [%]")
    ax.set_ylim(0, 105)
    ax.grid(alpha=0.3, axis="y")
    handles = ax.get_legend_handles_labels()[0]
    handles.append(Line2D([], [], color="k", lw=1, marker="|", label="95 % Wilson interval"))
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8)
    model = profile or summary.get("model", "nominal")
    title = (
        f"Robustness sweep ({_profile_text(model)}): {summary['samples']} samples per controller, "
        f"seed {summary['seed']}; varied: {', '.join(summary['varied']) or 'initial states only'}"
    )
    return finish_figure(fig, path, title)


def _fix_y_tick_count(fig) -> None:
    """Give each axes' automatic y ticks a fixed count of intervals.

    The constrained layout sizes the margin for the tick labels it sees, and the automatic locator
    picks more or fewer ticks as the layout changes an axes' height: a longer label ("−0.050" for
    "−0.05") after the last pass would stick out of the figure.  A fixed count keeps the ticks
    independent of the height.
    """
    for ax in fig.axes:
        locator = ax.yaxis.get_major_locator()
        if type(locator) is AutoLocator and not hasattr(ax, "_colorbar"):
            ax.yaxis.set_major_locator(MaxNLocator(nbins=_Y_TICK_INTERVALS, steps=_TICK_STEPS))


#: The y ticks of a constrained figure: at most this many intervals, of 1, 2, 2.5 or 5 × 10^k
#: (the steps of matplotlib's own AutoLocator).
_Y_TICK_INTERVALS = 5
_TICK_STEPS = (1, 2, 2.5, 5, 10)


def finish_figure(fig, path=None, title: str = "", fontsize: int = 10, *, layout: bool = True):
    """Title, layout and, with ``path``, the PNG (110 dpi) written and the figure closed.

    A long title (a scenario's description) is wrapped to the figure's width instead of being cut.
    A figure made with ``layout="constrained"`` keeps its layout (it makes room for a legend
    outside the axes); any other is laid out tight, unless ``layout`` is False (the caller fixed
    the axes' positions).  Returns ``fig``.
    """
    if title:
        _set_title(fig, title, fontsize)
    if layout and fig.get_layout_engine() is None:
        fig.tight_layout()
    elif layout:
        _fix_y_tick_count(fig)
    if path is not None:
        files.save_figure(fig, path, dpi=_DPI)
        plt.close(fig)
    return fig


#: The resolution of the written figures [dots per inch].
_DPI = 110


def _set_title(fig, title: str, fontsize: int) -> None:
    """The figure's title, wrapped to its width instead of being cut."""
    width = max(40, int(fig.get_figwidth() * _DPI / fontsize))  # characters that fit
    fig.suptitle("\n".join(textwrap.wrap(title, width)), fontsize=fontsize)
