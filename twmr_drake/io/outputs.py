"""The files of one run, written in one place and atomically.

``twmr-drake reproduce`` (:func:`twmr_drake.io.report.run_experiment`) and ``twmr-drake run``
(a user's own scenario) write the same files per run through :func:`write_run_files`:

- ``NAME.png``: the run in the paper's layout (:func:`twmr_drake.io.plotting.plot_result`);
- ``NAME.npz``: the arrays :data:`RUN_ARRAYS` of the result;
- ``NAME.yaml``: the effective scenario (a push given by its displacement with its solved force,
  the sensor-noise seed), which loads and runs again with ``twmr-drake run``;
- ``NAME.dot``: the Drake diagram's Graphviz source (and ``NAME.svg`` when Graphviz is installed);
- ``NAME.mcap`` (optional): the Foxglove log (:func:`twmr_drake.io.mcap.write_mcap`);
- ``NAME.html`` (optional): the Meshcat animation (:func:`twmr_drake.io.animation.
  write_animation_html`).

``twmr-drake run`` adds a report row: ``run.md`` (:func:`run_markdown`) and ``summary.json``
(:func:`run_summary`).  Every file appears under its name only once it is complete: it is written
to a temporary file in the same directory and renamed over the name (:mod:`twmr_drake.files`).
"""

import dataclasses
import shutil
import subprocess
from pathlib import Path

from twmr_drake import files
from twmr_drake.io.animation import write_animation_html
from twmr_drake.io.mcap import write_mcap
from twmr_drake.io.plotting import plot_equivalent_gains, plot_result
from twmr_drake.model.serialize import json_text, jsonable
from twmr_drake.scenarios import dump_scenario

__all__ = [
    "RUN_ARRAYS",
    "write_scenario_file",
    "write_diagram",
    "write_run_files",
    "write_study_files",
    "run_summary",
    "run_markdown",
    "write_run_report",
]

#: The arrays of a SimulationResult written to NAME.npz (``SimulationResult.arrays`` keys).
RUN_ARRAYS = ("t", "state", "reference", "torque")


def write_scenario_file(path, scenario) -> Path:
    """The effective scenario as YAML (:func:`twmr_drake.scenarios.dump_scenario`) at ``path``,
    atomically (:func:`twmr_drake.files.write_text`)."""
    return files.write_text(path, dump_scenario(scenario))


def write_diagram(diagram, path) -> Path:
    """The diagram's Graphviz source (``GetGraphvizString``) at ``path``, and an SVG beside it
    when Graphviz's ``dot`` is installed (each atomically); returns ``path``."""
    path = files.write_text(path, diagram.GetGraphvizString(max_depth=1))
    dot = shutil.which("dot")
    if dot is not None:
        svg = subprocess.run(
            [dot, "-Tsvg", str(path)], check=False, capture_output=True, timeout=60
        )
        if svg.returncode == 0:  # no SVG is no error: the source is written
            files.write_bytes(path.with_suffix(".svg"), svg.stdout)
    return path


def write_run_files(
    out,
    name: str,
    result,
    *,
    diagram=None,
    profile: str = "nominal",
    mcap: bool = True,
    html: bool = False,
) -> dict:
    """Write one run's files into the directory ``out`` (which must exist).

    Parameters
    ----------
    out : path
        The output directory.
    name : str
        The files' stem: NAME.png, NAME.npz, NAME.yaml, and NAME.dot (with ``diagram``),
        NAME.mcap (with ``mcap``), NAME.html (with ``html``).
    result : SimulationResult
        The run; its ``scenario`` is the effective one (a displacement push resolved to a force).
    diagram : pydrake Diagram, optional
        The run's closed-loop diagram, for NAME.dot.
    profile : str
        The model profile the run used (the MCAP log's metadata).
    mcap, html : bool
        Also write the MCAP log / the Meshcat animation.

    Returns
    -------
    dict
        ``{kind: path}`` of the files written, kinds "dot", "png", "npz", "yaml", "mcap", "html".
    """
    out = Path(out)
    written = {}
    if diagram is not None:
        written["dot"] = write_diagram(diagram, out / f"{name}.dot")
    plot_result(
        result, out / f"{name}.png", profile=profile
    )  # atomic: io/plotting saves with files.save_figure
    written["png"] = out / f"{name}.png"
    arrays = result.arrays()
    written["npz"] = files.save_npz(out / f"{name}.npz", **{k: arrays[k] for k in RUN_ARRAYS})
    written["yaml"] = write_scenario_file(out / f"{name}.yaml", result.scenario)
    if mcap:  # the log's metadata takes the seed from result.scenario
        written["mcap"] = write_mcap(out / f"{name}.mcap", result, profile=profile)
    if html:
        written["html"] = write_animation_html(result, out / f"{name}.html")
    return written


def write_study_files(out, name: str, arrays: dict, scenario, *, profile: str = "nominal") -> dict:
    """The files of a computation that is not a run (fig18's equivalent gains): NAME.png
    (:func:`twmr_drake.io.plotting.plot_equivalent_gains`), NAME.npz (``arrays``) and NAME.yaml;
    returns ``{kind: path}``."""
    out = Path(out)
    plot_equivalent_gains(arrays, out / f"{name}.png", profile=profile)
    return {
        "png": out / f"{name}.png",
        "npz": files.save_npz(out / f"{name}.npz", **arrays),
        "yaml": write_scenario_file(out / f"{name}.yaml", scenario),
    }


def run_summary(name: str, profile: str, result, written: dict, *, source: str = "") -> dict:
    """The summary of one run (summary.json of ``twmr-drake run``): the outcome, the standard
    metrics (``result.metrics``, :func:`twmr_drake.sim.metrics.standard_metrics`), the push as
    run (a displacement push with its solved force), the files (names relative to their
    directory) and the timing."""
    s = result.scenario
    return jsonable(
        {
            "name": name,
            "scenario": s.name,
            "source": source,
            "profile": profile,
            "seed": s.seed,
            "duration": s.duration,
            "status": result.status,
            "fell_at": result.fell_at,
            "metrics": dict(result.metrics),
            "push": None if s.push is None else dataclasses.asdict(s.push),
            "files": {kind: Path(p).name for kind, p in written.items()},
            "wall_time_s": result.wall_time,
            "real_time_factor": result.real_time_factor,
        }
    )


def _cell(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _push_cell(push: dict | None) -> str:
    if push is None:
        return "—"
    text = f"{_cell(push['force'])} N from {_cell(push['start'])} s for {_cell(push['duration'])} s"
    resolved = push.get("resolved")
    if resolved:
        text += (
            f" (solved for {_cell(resolved['displacement'])} m: {_cell(resolved['achieved'])} m "
            f"in {resolved['trials']} trials)"
        )
    return text


def run_markdown(summary: dict) -> str:
    """run.md: one table row for the run of :func:`run_summary` (name, profile, seed, status,
    fell_at [s], every standard metric, the push)."""
    metrics = summary["metrics"]
    header = ["run", "profile", "seed", "status", "fell_at [s]", *metrics, "push"]
    row = [
        summary["name"],
        summary["profile"],
        _cell(summary["seed"]),
        summary["status"],
        _cell(summary["fell_at"]),
        *(_cell(v) for v in metrics.values()),
        _push_cell(summary["push"]),
    ]
    source = f" from `{summary['source']}`" if summary["source"] else ""
    lines = [
        f"# twmr_drake run: {summary['name']}",
        "",
        f"Scenario `{summary['scenario']}`{source}, simulated for {_cell(summary['duration'])} s "
        f"under the {summary['profile']} profile (generated by `twmr-drake run`; the metrics are "
        "those of every run, twmr_drake/sim/metrics.py `standard_metrics`, SI units).",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        "| " + " | ".join(row) + " |",
        "",
    ]
    return "\n".join(lines)


def write_run_report(out, summary: dict) -> dict:
    """run.md and summary.json of one run in ``out``, atomically; returns ``{kind: path}``."""
    out = Path(out)
    return {
        "md": files.write_text(out / "run.md", run_markdown(summary)),
        "json": files.write_text(out / "summary.json", json_text(summary, indent=2) + "\n"),
    }
