"""Files and figures of a synthesized-FLC validation (:mod:`twmr_drake.analysis.synthesis_eval`).

:func:`write_validation` writes, in one directory (every file atomically):

* ``validation.json`` — the :func:`~twmr_drake.analysis.synthesis_eval.validate` dict (and the
  certificate rows, when given);
* ``validation.md`` — its table and sentences (and the certificate table);
* ``push_recovery.png`` — per profile, the share of noise seeds that recover from a push of a
  given impulse (a seed recovers every impulse up to its bisected tolerance);
* ``tracking.png`` — the wheel position along reference (15), first seed, per profile;
* ``roa_slices_<profile>.png`` — with ``slices`` ({profile: the maps of
  :func:`~twmr_drake.analysis.synthesis_eval.roa_slices` under it}), each controller's settled
  region on the slice (:func:`twmr_drake.io.roa_plots.plot_comparison`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from twmr_drake.analysis.synthesis_eval import validation_markdown
from twmr_drake.errors import OutputError
from twmr_drake.io.mcap import atomic_output
from twmr_drake.io.plotting import finish_figure
from twmr_drake.io.roa_plots import plot_comparison
from twmr_drake.model.serialize import json_text

__all__ = [
    "push_recovery_curve",
    "plot_push_recovery",
    "plot_tracking",
    "certificate_markdown",
    "write_validation",
]


def push_recovery_curve(tolerances, impulses) -> np.ndarray:
    """The share of seeds that recover at each impulse [N·s]: mean over seeds of (I ≤ tolerance)."""
    tol = np.asarray([t for t in tolerances if t is not None], dtype=float)
    grid = np.asarray(impulses, dtype=float)
    if tol.size == 0:
        return np.zeros_like(grid)
    return np.mean(grid[:, None] <= tol[None, :] + 1e-12, axis=1)


def _panels(profiles):
    fig, axs = plt.subplots(1, len(profiles), figsize=(5.2 * len(profiles), 3.8), squeeze=False)
    return fig, axs[0]


def plot_push_recovery(result: dict):
    """Share of seeds recovered against the push impulse, one panel per profile; returns fig."""
    profiles = result["profiles"]
    fig, axs = _panels(profiles)
    rows = [r for r in result["rows"] if "push_tolerance_seeds" in r]
    top = max([max(r["push_tolerance_seeds"]) for r in rows] + [0.1]) * 1.25
    grid = np.linspace(0.0, top, 400)
    for ax, profile in zip(axs, profiles, strict=True):
        for r in rows:
            if r["profile"] != profile:
                continue
            curve = push_recovery_curve(r["push_tolerance_seeds"], grid)
            style = "-" if r["controller"] in result["synthesized"] else "--"
            ax.step(grid, curve, where="post", ls=style, label=r["controller"])
        ax.set_xlabel(f"push impulse [N*s] ({result['push']['duration']:g} s pulse)")
        ax.set_ylabel("share of seeds recovered")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(profile, fontsize=9)
        ax.legend(fontsize=7)
    return finish_figure(fig, None, "push recovery (settled after the push, both directions)")


def plot_tracking(result: dict):
    """Wheel position along reference (15) per controller (first seed), one panel per profile."""
    profiles = result["profiles"]
    fig, axs = _panels(profiles)
    curves = result["tracking_curves"]
    for ax, profile in zip(axs, profiles, strict=True):
        target = None
        for name, per in curves.items():
            c = per.get(profile)
            if c is None:
                continue
            style = "-" if name in result["synthesized"] else "--"
            ax.plot(c["t"], c["x"], ls=style, label=name)
            target = c.get("target", target)
        if target is not None:
            ax.axhline(target, color="k", lw=0.8, ls=":", label="x_d")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("x [m]")
        ax.set_title(profile, fontsize=9)
        ax.legend(fontsize=7)
    return finish_figure(fig, None, "tracking with reference (15)")


def certificate_markdown(rows) -> str:
    """The certificate rows of :func:`~twmr_drake.analysis.synthesis_eval.certificate_table` as a
    markdown table."""

    def f(v, fmt="{:.4g}"):
        return "—" if v is None else fmt.format(v)

    lines = [
        "| controller | torque limit [N*m] | rho | max abs theta [rad] | theta0 from rest [rad] "
        "| limited by | status / reason |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        why = r["reason"] if r["rho"] is None else r["status"]
        lines.append(
            f"| {r['controller']} | {f(r['torque_limit'])} | {f(r['rho'])} | "
            f"{f(r['theta_range'], '{:.3f}')} | {f(r['theta0_pure_tilt'], '{:.3f}')} | "
            f"{r['limited_by'] or '—'} | {why} |"
        )
    return "\n".join(lines) + "\n"


def _write_text(path: Path, text: str) -> None:
    with atomic_output(path) as fh:
        fh.write(text.encode("utf-8"))


def _write_figure(path: Path, fig) -> None:
    with atomic_output(path) as fh:
        fig.savefig(fh, format="png", dpi=110)
    plt.close(fig)


def write_validation(result: dict, out_dir, *, slices=None, certificates=None) -> list[str]:
    """Write the validation's files (module docstring) into ``out_dir`` (created); returns the
    paths.  OutputError if the directory cannot be written."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"out: cannot create {str(out)!r}: {err}") from None
    data = dict(result)
    md = validation_markdown(result)
    if certificates is not None:
        data["certificates"] = list(certificates)
        md += "\n## Certified regions (continuous loop, SOS)\n\n" + certificate_markdown(
            certificates
        )
    paths = []
    try:
        for name, text in (("validation.json", json_text(data, indent=1)), ("validation.md", md)):
            _write_text(out / name, text)
            paths.append(str(out / name))
        figures = []
        if any("push_tolerance_seeds" in r for r in result["rows"]):
            figures.append(("push_recovery.png", plot_push_recovery(result)))
        if result.get("tracking_curves"):
            figures.append(("tracking.png", plot_tracking(result)))
        for profile, by_controller in (slices or {}).items():
            maps = list(by_controller.values())
            what = "the paper's model, no limit" if profile == "nominal" else "the search's loop"
            title = f"settled regions, {maps[0].slice_name} slice ({profile}: {what}; batch)"
            figures.append((f"roa_slices_{profile}.png", plot_comparison(maps, None, title=title)))
        for name, fig in figures:
            _write_figure(out / name, fig)
            paths.append(str(out / name))
    except OSError as err:
        raise OutputError(f"out: cannot write to {str(out)!r}: {err}") from None
    return paths
