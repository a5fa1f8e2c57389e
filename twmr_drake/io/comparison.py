"""``twmr-drake compare``'s outputs: every controller of :mod:`twmr_drake.analysis.compare` in every
task, simulated on one profile, written as a Markdown table (compare.md), JSON (compare.json) and
one overlay figure per task (TASK.png)."""

from collections.abc import Callable
from pathlib import Path

from twmr_drake import files
from twmr_drake.analysis.compare import TASKS, comparison_metrics, task_scenario
from twmr_drake.control.registry import CONTROLLER_NAMES
from twmr_drake.io.plotting import plot_overlay
from twmr_drake.model.serialize import json_text
from twmr_drake.sim.runner import simulate

__all__ = ["compare"]


def _fmt(v, fmt="%.3f"):
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return fmt % v


def compare(
    out,
    *,
    profile: str = "nominal",
    controllers=CONTROLLER_NAMES,
    tasks=TASKS,
    progress: Callable[[str], None] = print,
) -> dict:
    """Run every controller in every task; write compare.md, compare.json and TASK.png into
    ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for task in tasks:
        results = {}
        for name in controllers:
            r = simulate(task_scenario(task, name), hardware=profile)
            results[name] = r
            row = {"task": task, "controller": name, "profile": profile, **comparison_metrics(r)}
            rows.append(row)
            progress(
                f"[{profile}] {task:17s} {name:9s} {r.status:9s} settling "
                f"{_fmt(row['settling_time'], '%.2f s')}"
            )
        plot_overlay(
            results,
            out / f"{task}.png",
            title=f"{task} ({profile}): {task_scenario(task, 'lqr').description}",
        )
    summary = {
        "profile": profile,
        "controllers": list(controllers),
        "tasks": list(tasks),
        "rows": rows,
    }
    files.write_text(out / "compare.json", json_text(summary, indent=2))
    lines = [
        f"# Controller comparison ({profile} profile)",
        "",
        "| task | controller | outcome | settling [s] | max abs x [m] | max abs u [N·m] | ss error "
        "[m] | IAE e1 [m·s] | IAE e3 [rad·s] | ∫u² [N²m²s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        outcome = (
            "settled"
            if r["settled"]
            else (f"fell at {r['fell_at']:.2f} s" if r["status"] == "fell" else "not settled")
        )
        lines.append(
            f"| {r['task']} | {r['controller']} | {outcome} | {_fmt(r['settling_time'], '%.2f')} | "
            f"{_fmt(r['max_abs_x'])} | {_fmt(r['max_abs_u'])} | "
            f"{_fmt(r['steady_state_error'], '%+.3f')} | "
            f"{_fmt(r['iae_e1'])} | {_fmt(r['iae_e3'])} | {_fmt(r['control_effort'])} |"
        )
    files.write_text(out / "compare.md", "\n".join(lines) + "\n")
    progress(f"wrote {out}/compare.md, compare.json and one figure per task")
    return summary
