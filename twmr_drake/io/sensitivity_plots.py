"""The outputs of ``twmr-drake sensitivity`` (:mod:`twmr_drake.analysis.sensitivity`): the figure
and the three files, each written atomically (a temporary file renamed over the name).

* :func:`plot_sensitivity` — a heat map of parameter × experiment: the colour is the Morris μ* of
  the experiment's margin (when the study screened; else the span of the margin along the
  one-at-a-time sweep), each cell annotated with the OAT flip points (“Y→N 0.031”: the verdict
  changes there as the parameter increases), the profile's verdicts on top;
* :func:`write_sensitivity` — DIR/sensitivity.json, DIR/sensitivity.md and DIR/sensitivity.png.

The figure is drawn on a bare :class:`matplotlib.figure.Figure` (no pyplot, so importing this
module selects no backend; the command selects Agg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from twmr_drake.analysis.sensitivity import markdown
from twmr_drake.files import atomic_output
from twmr_drake.model.serialize import json_text

__all__ = ["FILES", "plot_sensitivity", "write_sensitivity"]

#: The files :func:`write_sensitivity` writes, in order.
FILES = ("sensitivity.json", "sensitivity.md", "sensitivity.png")


def _yn(v: bool) -> str:
    return "Y" if v else "N"


def _cell_text(sweep: dict) -> str:
    flips = sweep["flips"]
    if not flips:
        return ""
    text = [f"{_yn(f['from'])}→{_yn(f['to'])} {f['value']:.3g}" for f in flips[:2]]
    if len(flips) > 2:
        text.append(f"+{len(flips) - 2}")
    return "\n".join(text)


def plot_sensitivity(result: dict) -> Figure:
    """The heat map of a study (module docstring); returns the figure."""
    names = result["experiments"]
    params = [p["name"] for p in result["parameters"]]
    morris = result["morris"]
    values = np.zeros((len(params), len(names)))
    for i, k in enumerate(params):
        for j, n in enumerate(names):
            if morris:
                values[i, j] = morris["experiments"][n][k]["mu_star"] or 0.0
            else:
                m = result["oat"][k]["experiments"][n]["margins"]
                values[i, j] = max(m) - min(m)
    label = (
        "Morris μ* of the margin (per whole range)"
        if morris
        else "span of the margin along the one-at-a-time sweep"
    )
    fig = Figure(figsize=(1.15 * len(names) + 4.2, 0.55 * len(params) + 2.4))
    ax = fig.add_subplot(1, 1, 1)
    vmax = max(float(values.max()), 1e-9)
    image = ax.imshow(values, cmap="viridis", vmin=0.0, vmax=vmax, aspect="auto")
    for i, k in enumerate(params):
        for j, n in enumerate(names):
            text = _cell_text(result["oat"][k]["experiments"][n])
            if text:
                dark = values[i, j] < 0.6 * vmax
                ax.text(
                    j,
                    i,
                    text,
                    ha="center",
                    va="center",
                    fontsize=6.5,
                    color="white" if dark else "black",
                )
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(
        [
            f"{n}\n{_yn(result['base'][n]['agrees'])} {result['base'][n]['margin']:+.2f}"
            for n in names
        ],
        fontsize=8,
    )
    ax.set_yticks(range(len(params)))
    ax.set_yticklabels(params, fontsize=8)
    ax.set_xlabel("experiment (verdict and margin under the profile)", fontsize=8)
    ax.set_ylabel("parameter of the profile (varied over its range)", fontsize=8)
    cbar = fig.colorbar(image, ax=ax, fraction=0.04, pad=0.02)
    cbar.set_label(label, fontsize=8)
    cbar.ax.tick_params(labelsize=7)
    ax.set_title(
        f"What decides each hardware verdict ({result['profile']} profile)\n"
        f"text: one-at-a-time flip points ({result['points']}-point sweeps); "
        f"noise seed {result['noise_seed']}"
        + (f"; Morris r = {morris['trajectories']}, seed {result['seed']}" if morris else ""),
        fontsize=8,
    )
    fig.tight_layout()
    return fig


def write_sensitivity(result: dict, out) -> list[Path]:
    """DIR/sensitivity.json (the whole study), DIR/sensitivity.md (:func:`~twmr_drake.analysis.
    sensitivity.markdown`) and DIR/sensitivity.png (:func:`plot_sensitivity`), each atomically;
    ``out`` must exist.  Returns the paths."""
    out = Path(out)
    paths = [out / f for f in FILES]
    with atomic_output(paths[0]) as stream:
        stream.write((json_text(result, indent=1) + "\n").encode())
    with atomic_output(paths[1]) as stream:
        stream.write(markdown(result).encode())
    fig = plot_sensitivity(result)
    with atomic_output(paths[2]) as stream:
        fig.savefig(stream, format="png", dpi=110)
    return paths
