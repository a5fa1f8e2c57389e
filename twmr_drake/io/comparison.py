"""``twmr-drake compare``'s outputs: every controller of :mod:`twmr_drake.analysis.compare` in every
task, simulated on one profile, written as a Markdown table with one sentence per run on why it
ended as it did (compare.md), JSON (compare.json) and one overlay figure per task (TASK.png)."""

from collections.abc import Callable
from pathlib import Path

from tqdm.auto import tqdm

from twmr_drake import files
from twmr_drake.analysis.compare import TASKS, comparison_metrics, explain_outcome, task_scenario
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
    progress: Callable[[str], None] | None = tqdm.write,
    bar: bool = True,
) -> dict:
    """Run every controller in every task; write compare.md, compare.json and TASK.png into
    ``out``.

    ``progress``: called with one line per run (None: silent; the default writes beside the bar);
    ``bar``: a ``tqdm.auto`` bar over the runs (a widget in a notebook; in a terminal only when
    stderr is one).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda line: None)
    rows = []
    with tqdm(
        total=len(tasks) * len(controllers),
        desc=f"compare ({profile})",
        unit="run",
        disable=None if bar else True,  # None: off when stderr is not a terminal
    ) as runs:
        for task in tasks:
            results = {}
            for name in controllers:
                runs.set_postfix_str(f"{task} / {name}")
                r = simulate(task_scenario(task, name), hardware=profile)
                results[name] = r
                why = explain_outcome(r, profile)
                row = {
                    "task": task,
                    "controller": name,
                    "profile": profile,
                    **comparison_metrics(r),
                    "outcome": why["outcome"],
                    "explanation": why["sentence"],
                    "causes": why["causes"],
                    "evidence": why["evidence"],
                }
                rows.append(row)
                runs.update()
                say(
                    f"[{profile}] {task:17s} {name:9s} {r.status:9s} settling "
                    f"{_fmt(row['settling_time'], '%.2f s')}"
                )
            plot_overlay(
                results,
                out / f"{task}.png",
                title=f"{task}: {task_scenario(task, controllers[0]).description}",
                profile=profile,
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
    lines += [
        "",
        "## Why each run ended as it did",
        "",
        "One sentence per run, computed from its logged arrays: the settling bands, and for a fall "
        "the drive's limits (torque, wheel speed) and the FLC's membership ranges while the robot "
        "was still balancing.",
    ]
    for task in tasks:
        lines += ["", f"### {task}: {task_scenario(task, controllers[0]).description}", ""]
        lines += [f"- **{r['controller']}** {r['explanation']}" for r in rows if r["task"] == task]
    files.write_text(out / "compare.md", "\n".join(lines) + "\n")
    say(f"wrote {out}/compare.md, compare.json and one figure per task")
    return summary
