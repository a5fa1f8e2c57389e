"""Figures in the paper's layout: x, ẋ, θ, θ̇ and u against time, with references and events."""

import textwrap

import matplotlib.pyplot as plt  # the backend is the user's (the command line selects Agg)

from twmr_drake import files

__all__ = ["plot_result", "plot_equivalent_gains", "plot_overlay", "finish_figure"]

_LABELS = ("x [m]", "ẋ [m/s]", "θ [rad]", "θ̇ [rad/s]")


def _mark_events(ax, result):
    s = result.scenario
    if s.push is not None:
        ax.axvspan(
            s.push.start, s.push.start + s.push.duration, color="tab:orange", alpha=0.3, lw=0
        )
    if result.fell_at is not None:
        ax.axvline(result.fell_at, color="tab:red", ls="--", lw=1)


def plot_result(result, path=None, *, title=None):
    """Five stacked panels (x, ẋ, θ, θ̇, u) with the references, the push (shaded), a fall (red).

    The paper's layout (Figs. 7–17).  With ``path``, the PNG is written and the figure closed.
    """
    fig, axes = plt.subplots(5, 1, sharex=True, figsize=(7.5, 9.0))
    t = result.t
    for i, ax in enumerate(axes[:4]):
        ax.plot(t, result.state[:, i], lw=1.2, label="simulated")
        if i < 3:
            ax.plot(t, result.reference[:, i], "k--", lw=0.9, label="reference")
        ax.set_ylabel(_LABELS[i])
        _mark_events(ax, result)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[4].step(t, result.torque, where="post", lw=1.0, color="tab:green")
    axes[4].set_ylabel("u [N·m]")
    axes[4].set_xlabel("t [s]")
    axes[4].grid(alpha=0.3)
    _mark_events(axes[4], result)
    status = result.status if result.fell_at is None else f"fell at {result.fell_at:.2f} s"
    return finish_figure(
        fig, path, title or f"{result.scenario.name}: {result.scenario.description} ({status})", 9
    )


def plot_equivalent_gains(arrays, path=None, *, title="Fig. 18: equivalent gains of the FLC"):
    """The four equivalent-gain curves k_i(e_i) against the fixed gains k_i."""
    units = ("e₁ [m]", "e₂ [m/s]", "e₃ [rad]", "e₄ [rad/s]")
    fig, axes = plt.subplots(2, 2, figsize=(8, 6))
    for j, ax in enumerate(axes.ravel()):
        ax.plot(arrays["errors"][j], arrays["gains"][j], label=f"FLC k{j + 1}(e{j + 1})")
        ax.axhline(arrays["fixed_gains"][j], color="k", ls="--", lw=0.9, label=f"fixed k{j + 1}")
        ax.set_xlabel(units[j])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return finish_figure(fig, path, title)


def plot_overlay(results: dict, path=None, *, title=""):
    """x and θ of several runs (name → result) on shared axes, for controller comparisons."""
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7.5, 7.0))
    for name, r in results.items():
        axes[0].plot(r.t, r.state[:, 0], lw=1.1, label=name)
        axes[1].plot(r.t, r.state[:, 2], lw=1.1)
        axes[2].step(r.t, r.torque, where="post", lw=0.9)
    for ax, lab in zip(axes, ("x [m]", "θ [rad]", "u [N·m]")):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3)
    axes[2].set_xlabel("t [s]")
    return finish_figure(fig, path, title)


def finish_figure(fig, path=None, title: str = "", fontsize: int = 10):
    """Title, layout and, with ``path``, the PNG (110 dpi) written and the figure closed.

    A long title (a scenario's description) is wrapped to the figure's width instead of being cut.
    Returns ``fig``.
    """
    if title:
        width = max(40, int(fig.get_figwidth() * 110 / fontsize))  # characters that fit
        fig.suptitle("\n".join(textwrap.wrap(title, width)), fontsize=fontsize)
    fig.tight_layout()
    if path is not None:
        files.save_figure(fig, path, dpi=110)
        plt.close(fig)
    return fig
