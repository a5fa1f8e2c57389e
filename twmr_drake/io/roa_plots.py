"""Figures of sampled region-of-attraction maps, with certified ellipsoids overlaid, and the maps
of ``twmr-drake roa-map`` (:func:`write_roa_maps`).

* :func:`plot_map` — one slice: outcome per grid cell (settled green, not settled amber, fell red)
  and, when a certificate is given, the boundary of its ellipsoid {(x − x*)ᵀS(x − x*) ≤ ρ} cut by
  the slice plane (:func:`ellipse_slice`);
* :func:`plot_samples` — random samples projected on two coordinates, coloured by outcome;
* :func:`plot_comparison` — one panel per map (controllers × profiles) on shared axes, plus, when
  the maps share a grid, one panel overlaying each controller's settled-region boundary.

A certificate is a statement about the *continuous* loop (``assumptions.sampling``); the maps are
the 100 Hz sampled loop: where the certified ellipse pokes out of the green region, the sampled loop
does worse than the continuous one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from tqdm.auto import tqdm

from twmr_drake.analysis.batch import FELL, NOT_SETTLED, OUTCOMES, SETTLED, BatchPool
from twmr_drake.analysis.roa.sampled import (
    SLICES,
    RoaMap,
    SampleMap,
    controller_maps,
    grid_map,
    random_map,
    save_json,
)
from twmr_drake.io.plotting import finish_figure
from twmr_drake.model.plant import STATE_NAMES, STATE_UNITS

__all__ = [
    "OUTCOME_COLORS",
    "ellipse_slice",
    "ellipse_points",
    "plot_map",
    "plot_samples",
    "plot_comparison",
    "write_roa_maps",
]

#: Colours of the outcome codes (settled, not settled, fell).
OUTCOME_COLORS = ("#2ca02c", "#ffbf47", "#d62728")


# -------------------------------------------------------------------------------- the ellipse slice
def ellipse_slice(S, rho: float, center, axes: Sequence[int], base_state):
    """The cut of {(x − c)ᵀS(x − c) ≤ ρ} by the plane through ``base_state`` spanned by ``axes``.

    With d = x − c split into the plane part p (coordinates ``axes``) and the fixed part q
    (= base_state − c on the other coordinates), V = pᵀAp + 2pᵀBq + qᵀCq, so the cut is the ellipse
    (p − p₀)ᵀA(p − p₀) ≤ ℓ with p₀ = −A⁻¹Bq and ℓ = ρ − qᵀ(C − BᵀA⁻¹B)q.  Returns
    ``(center2, A, level)``, the ellipse's centre in the plane's coordinates (absolute, not relative
    to c), its 2 × 2 matrix and level; None if the plane misses the ellipsoid (ℓ ≤ 0).
    """
    S = np.asarray(S, dtype=float)
    c = np.asarray(center, dtype=float).reshape(-1)
    base = np.asarray(base_state, dtype=float).reshape(-1)
    n = S.shape[0]
    ax = list(axes)
    other = [k for k in range(n) if k not in ax]
    A = S[np.ix_(ax, ax)]
    q = (base - c)[other]
    if other:
        B = S[np.ix_(ax, other)]
        C = S[np.ix_(other, other)]
        p0 = -np.linalg.solve(A, B @ q)
        level = float(rho - q @ (C - B.T @ np.linalg.solve(A, B)) @ q)
    else:
        p0 = np.zeros(2)
        level = float(rho)
    if not level > 0:
        return None
    return c[ax] + p0, A, level


def ellipse_points(center2, A, level: float, num: int = 200) -> np.ndarray:
    """Boundary points (num, 2) of {(p − center2)ᵀA(p − center2) = level}."""
    w, U = np.linalg.eigh(np.asarray(A, dtype=float))
    t = np.linspace(0.0, 2.0 * math.pi, num)
    circle = np.stack([np.cos(t), np.sin(t)])
    return (np.asarray(center2)[:, None] + U @ (np.sqrt(level / w)[:, None] * circle)).T


def _certificate_parts(certificate):
    """(S, rho, equilibrium, label) of a Certificate, a dict of its JSON, or an (S, rho) pair."""
    if certificate is None:
        return None
    if isinstance(certificate, (tuple, list)) and len(certificate) == 2:
        S, rho = certificate
        S = np.asarray(S, float)
        return S, float(rho), np.zeros(S.shape[0]), "certified"
    if isinstance(certificate, Mapping):
        S, rho, eq = (
            np.asarray(certificate["S"], float),
            float(certificate["rho"]),
            certificate.get("equilibrium"),
        )
        name = certificate.get("controller", "")
        sampling = (certificate.get("assumptions") or {}).get("sampling", "")
    else:
        S, rho, eq = (
            np.asarray(certificate.S, float),
            float(certificate.rho),
            certificate.equilibrium,
        )
        name = certificate.controller
        sampling = (certificate.assumptions or {}).get("sampling", "")
    eq = np.zeros(S.shape[0]) if eq is None else np.asarray(eq, float)
    label = f"certified {name} (rho = {rho:.3g}{', ' + sampling + ' loop' if sampling else ''})"
    return S, rho, eq, label


# -------------------------------------------------------------------------------------------- plots
def _legend_handles(extra=()):

    return [
        Patch(color=OUTCOME_COLORS[k], label=OUTCOMES[k].replace("_", " "))
        for k in (SETTLED, NOT_SETTLED, FELL)
    ] + list(extra)


def _edges(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _draw_certificate(ax, roa_map: RoaMap, certificate) -> list:
    """The certified ellipse's cut by the map's plane on ``ax``; returns its legend handles."""
    parts = _certificate_parts(certificate)
    if parts is None:
        return []
    S, rho, eq, label = parts
    if S.shape[0] == 4:
        cut = ellipse_slice(S, rho, eq, roa_map.axes, roa_map.base_state)
    elif S.shape[0] == 2 and tuple(roa_map.axes) == (2, 3):
        cut = ellipse_slice(S, rho, eq, (0, 1), eq)
    else:
        cut = None
    if cut is None:
        return [Line2D([], [], color="k", lw=1.8, ls=":", label=label + ": misses this plane")]
    pts = ellipse_points(*cut)
    ax.plot(pts[:, 0], pts[:, 1], "k-", lw=1.8)
    return [Line2D([], [], color="k", lw=1.8, label=label)]


def plot_map(
    roa_map: RoaMap, ax=None, *, certificate=None, title: str | None = None, legend: bool = True
):
    """Draw one outcome map (and a certified ellipse slice) on ``ax`` (a new figure if None);
    returns ax.

    ``certificate`` (a Certificate, its JSON dict or (S, rho)): a certified ellipsoid in the full
    state [x, ẋ, θ, θ̇], whose cut by the map's plane (through ``roa_map.base_state``) is drawn in
    black; a 2-state certificate ([θ, θ̇]) is drawn on the θ–θ̇ slice only.  The legend sits to the
    right of the axes, off the map.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7.8, 5), layout="constrained")
    cmap = ListedColormap(OUTCOME_COLORS)
    norm = BoundaryNorm([-0.5, 0.5, 1.5, 2.5], cmap.N)
    ax.pcolormesh(
        _edges(roa_map.xs),
        _edges(roa_map.ys),
        roa_map.outcome,
        cmap=cmap,
        norm=norm,
        shading="flat",
    )
    xl, yl = roa_map.axis_labels
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    extra = _draw_certificate(ax, roa_map, certificate)
    ax.set_title(
        title
        or f"{roa_map.controller} ({roa_map.profile} profile), {roa_map.duration:g} s, "
        f"{roa_map.method}: {100 * roa_map.fractions()['settled']:.1f}% settled",
        fontsize=9,
    )
    if legend:
        ax.legend(handles=_legend_handles(extra), **_OUTSIDE_RIGHT)
    return ax


#: An axes legend to the right of its axes, off the data.
_OUTSIDE_RIGHT = dict(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7)


def plot_samples(sample_map: SampleMap, axes=(2, 3), ax=None, *, title: str | None = None):
    """Random samples projected on two state coordinates, coloured by outcome; returns ax."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7.8, 5), layout="constrained")
    i, j = axes
    for code in (NOT_SETTLED, SETTLED, FELL):
        sel = sample_map.outcome == code
        ax.scatter(
            sample_map.states[sel, i],
            sample_map.states[sel, j],
            s=4,
            color=OUTCOME_COLORS[code],
            label=f"{OUTCOMES[code].replace('_', ' ')} ({int(sel.sum())})",
        )
    ax.set_xlabel(f"{STATE_NAMES[i]}0 [{STATE_UNITS[i]}]")
    ax.set_ylabel(f"{STATE_NAMES[j]}0 [{STATE_UNITS[j]}]")
    ax.set_title(
        title
        or f"{sample_map.controller} ({sample_map.profile} profile): {len(sample_map.outcome)} "
        "random initial states (projection)",
        fontsize=9,
    )
    ax.legend(**_OUTSIDE_RIGHT)
    return ax


def plot_comparison(
    maps: Sequence[RoaMap], path=None, *, certificates: Mapping | None = None, title: str = ""
):
    """One panel per map (e.g. one per controller and profile, same slice), and an overlay of the
    settled-region boundaries when the maps share a grid; ``certificates`` ({controller:
    certificate}) are overlaid on their controller's panel.  Returns the figure, also written to
    ``path`` (PNG) when given.  The title names the maps' profiles after ``title``.
    """
    maps = list(maps)
    profiles = list(dict.fromkeys(m.profile for m in maps))
    named = f"{', '.join(profiles)} profile{'s' if len(profiles) > 1 else ''}"
    title = f"{title} ({named})" if title else f"sampled region of attraction ({named})"
    same_grid = len(maps) > 1 and all(
        m.axes == maps[0].axes
        and np.array_equal(m.xs, maps[0].xs)
        and np.array_equal(m.ys, maps[0].ys)
        for m in maps
    )
    panels = len(maps) + (1 if same_grid else 0)
    cols = min(3, panels)
    rows = math.ceil(panels / cols)
    fig, axs = plt.subplots(
        rows, cols, figsize=(4.6 * cols, 3.9 * rows + 0.8), squeeze=False, layout="constrained"
    )
    flat = axs.ravel()
    legend = _legend_handles()
    for k, m in enumerate(maps):
        plot_map(
            m,
            flat[k],
            legend=False,
            title=f"{m.controller} / {m.profile}: {100 * m.fractions()['settled']:.0f}% settled, "
            f"{100 * m.fractions()['fell']:.0f}% fell",
        )
        legend += _draw_certificate(flat[k], m, (certificates or {}).get(m.controller))
    if same_grid:
        ax = flat[len(maps)]
        colors = [
            "#1f77b4",
            "#9467bd",
            "#8c564b",
            "#e377c2",
            "#17becf",
            "#7f7f7f",
            "#bcbd22",
            "#000080",
        ]

        handles = []
        for k, m in enumerate(maps):
            settled = (m.outcome == SETTLED).astype(float)
            upright = (m.outcome != FELL).astype(float)
            col = colors[k % len(colors)]
            if 0 < settled.sum() < settled.size:
                ax.contour(m.xs, m.ys, settled, levels=[0.5], colors=[col], linewidths=1.6)
            if 0 < upright.sum() < upright.size:
                ax.contour(
                    m.xs, m.ys, upright, levels=[0.5], colors=[col], linewidths=1.0, linestyles="--"
                )
            handles.append(Line2D([], [], color=col, label=f"{m.controller}/{m.profile}"))
        handles.append(Line2D([], [], color="k", lw=1.6, label="settled boundary"))
        handles.append(Line2D([], [], color="k", lw=1.0, ls="--", label="fell boundary"))
        legend += handles
        ax.set_xlim(maps[0].xs[0], maps[0].xs[-1])
        ax.set_ylim(maps[0].ys[0], maps[0].ys[-1])
        xl, yl = maps[0].axis_labels
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title("boundaries compared", fontsize=9)
    for ax in flat[panels:]:
        ax.set_visible(False)
    seen = set()  # one entry per label (a certificate on several panels)
    legend = [h for h in legend if not (h.get_label() in seen or seen.add(h.get_label()))]
    fig.legend(handles=legend, loc="outside lower center", ncols=min(4, len(legend)), fontsize=7)

    return finish_figure(fig, path, title)


def _save(fig_or_ax, path) -> None:
    finish_figure(fig_or_ax.figure if hasattr(fig_or_ax, "figure") else fig_or_ax, path)


# --------------------------------------------------------------------------------------------- maps
def write_roa_maps(
    out,
    controllers: Sequence[str],
    *,
    profiles: Sequence[str] = ("nominal",),
    grid: int | None = None,
    samples: int = 0,
    seed: int = 0,
    certificates: Mapping | None = None,
    workers: int = 1,
    progress: Callable[[str], None] | None = tqdm.write,
    bar: bool = True,
    **run,
) -> dict:
    """Simulate the slices of :data:`~twmr_drake.analysis.roa.sampled.SLICES` for each controller
    and profile; write the figures and roa_map.json into ``out``; return the summary.

    Parameters
    ----------
    out : path-like
        Output directory (created if missing): ``roa_map_<controller>_<profile>_<slice>.png``, a
        comparison figure per slice when several maps share it (``roa_map_comparison_<slice>.png``),
        ``roa_samples_<controller>_nominal.png`` with ``samples`` and ``roa_map.json`` (the grids).
    controllers : sequence of str
        Controller names (:data:`twmr_drake.control.registry.CONTROLLER_NAMES`).
    grid : int, optional
        Points per axis; default 41 for the nominal profile, 9 for a hardware profile.
    duration, torque_limit, computation_delay
        The run of every map, as for :func:`~twmr_drake.analysis.roa.sampled.grid_map` (default
        10 s, none, False).
    samples : int
        Also this many random initial states per controller (nominal profile), seeded by ``seed``.
    certificates : {controller: certificate JSON dict}, optional
        Overlaid on that controller's maps.
    workers : int
        Processes for the batch evaluator (1: in this process).
    progress : callable(str), optional
        Called with one line per map (None: silent; the default writes beside the bar).
    bar : bool
        A ``tqdm.auto`` bar over the initial states (a widget in a notebook; in a terminal only
        when stderr is one); a hardware map advances it per Drake run.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(controllers)
    profiles = list(profiles)
    certs = dict(certificates or {})
    say = progress or (lambda line: None)
    points = {p: grid if grid is not None else (41 if p == "nominal" else 9) for p in profiles}
    total = len(SLICES) * len(names) * sum(n * n for n in points.values()) + len(names) * samples
    states = tqdm(
        total=total,
        desc="roa-map",
        unit="state",
        disable=None if bar else True,  # None: off when stderr is not a terminal
    )

    def advance(done: int, _total: int) -> None:  # one Drake run done (hardware profiles)
        states.update()

    def caught_up(mark: int, count: int) -> None:  # the states a batch evaluated at once
        states.update(max(0, mark + count - states.n))

    pool = BatchPool(workers) if workers > 1 else None
    run = {"duration": 10.0, "torque_limit": None, "computation_delay": False, **run}
    options = dict(run, pool=pool)
    summary = {
        "controllers": names,
        "profiles": profiles,
        "grid": grid,
        **run,
        "maps": {},
        "files": [],
    }
    all_maps = {}
    try:
        for slice_name in SLICES:
            panel = []
            for prof in profiles:
                n = points[prof]
                mark = states.n
                states.set_postfix_str(f"{slice_name}, {prof}")
                maps = (
                    controller_maps(
                        names, slice_name, n=n, profile=prof, progress=advance, **options
                    )
                    if len(names) > 1
                    else {
                        names[0]: grid_map(
                            names[0], slice_name, n=n, profile=prof, progress=advance, **options
                        )
                    }
                )
                caught_up(mark, len(maps) * n * n)
                for c, m in maps.items():
                    key = f"{c}/{prof}/{slice_name}"
                    all_maps[key] = m
                    png = out / f"roa_map_{c}_{Path(prof).stem}_{slice_name}.png"
                    _save(plot_map(m, certificate=certs.get(c)), png)
                    summary["files"].append(str(png))
                    summary["maps"][key] = {
                        "fractions": m.fractions(),
                        "wall_time": m.wall_time,
                        "method": m.method,
                    }
                    say(
                        f"{key:32s} settled {100 * m.fractions()['settled']:5.1f}%  fell "
                        f"{100 * m.fractions()['fell']:5.1f}%  ({m.method}, {m.wall_time:.1f} s)"
                        f" -> {png}"
                    )
                    panel.append(m)
            if len(panel) > 1:
                png = out / f"roa_map_comparison_{slice_name}.png"
                plot_comparison(
                    panel, png, certificates=certs, title=f"sampled ROA, {slice_name} slice"
                )
                summary["files"].append(str(png))
                say(f"comparison -> {png}")
        if samples:
            for c in names:
                mark = states.n
                sm = random_map(c, samples, seed=seed, progress=advance, **options)
                caught_up(mark, samples)
                png = out / f"roa_samples_{c}_nominal.png"
                _save(plot_samples(sm), png)
                summary["files"].append(str(png))
                summary["maps"][f"{c}/nominal/samples"] = {
                    "fractions": sm.fractions(),
                    "wall_time": sm.wall_time,
                }
                say(f"{c}/nominal/samples: {sm.fractions()} -> {png}")
    finally:
        states.close()
        if pool is not None:
            pool.close()
    path = out / "roa_map.json"
    save_json(all_maps, path)
    summary["files"].append(str(path))
    return summary
