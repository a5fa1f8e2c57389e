"""report.md's sections on robust verdicts, ablations and the headline claim (markdown lines).

The numbers come from ``summary.json``'s entries as :func:`twmr_drake.io.report.reproduce` builds
them (``verdict`` from :func:`twmr_drake.analysis.verdicts.robust_verdict`, ``ablations`` from
:func:`twmr_drake.analysis.explain.ablation_summary`, ``headline`` from
:mod:`twmr_drake.analysis.headline`); the rules are stated from the constants of those modules, not
copied.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

from twmr_drake.analysis.calibration import FIT_SET, NOT_OBSERVATIONS, VALIDATION_SET
from twmr_drake.analysis.explain import ABLATIONS, NOT_ROBOT_EXPERIMENTS, counts_as_disagreement
from twmr_drake.analysis.headline import CONTROLLERS, TASKS
from twmr_drake.analysis.verdicts import (
    AGREE_AT,
    DISAGREE_AT,
    ONE_RUN_REASON,
    TIGHTER,
    UNRESOLVED,
)
from twmr_drake.hardware.system import PROFILE_DIR

__all__ = [
    "md_cell",
    "md_row",
    "md_table",
    "calibration_facts",
    "calibration_section",
    "diagram_section",
    "agrees_cell",
    "verdict_rule",
    "verdict_section",
    "ablation_section",
    "headline_section",
]


def md_cell(text) -> str:
    """A markdown table cell: its pipes escaped (``\\|``, so that ``max|x|`` stays one cell) and
    line breaks turned into spaces."""
    return " ".join(str(text).split("\n")).replace("|", "\\|")


def md_row(cells) -> str:
    """One markdown table row of ``cells`` (each through :func:`md_cell`)."""
    return "| " + " | ".join(md_cell(c) for c in cells) + " |"


def md_table(header, rows) -> list[str]:
    """A markdown table: the header row, the delimiter row and one row per item of ``rows``."""
    return [md_row(header), "|" + "---|" * len(header)] + [md_row(r) for r in rows]


#: The shipped calibration of the hardware profile (written by ``twmr-drake calibrate``).
CALIBRATION_JSON = Path(PROFILE_DIR, "calibration.json")


@functools.cache
def calibration_facts() -> dict:
    """What report.md says of the hardware profile's calibration, read from the shipped
    calibration.json: ``parameters`` (the fitted box's names) and ``observations`` (the
    experiments the search was fitted to)."""
    data = json.loads(CALIBRATION_JSON.read_text())
    return {
        "parameters": [p["name"] for p in data["box"]],
        "observations": list(data["experiments"]),
    }


def _calibration_sets(names) -> list[tuple[str, list[str], str]]:
    """(title, experiments, note) of the fit set, the validation set and the rest, in ``names``."""
    rest = [n for n in names if n not in FIT_SET and n not in VALIDATION_SET]
    return [
        ("Fit set", [n for n in FIT_SET if n in names], "fitted: not independent evidence"),
        ("Validation set", [n for n in VALIDATION_SET if n in names], "held out"),
        ("In neither set", rest, "neither fitted nor held out"),
    ]


def _neither_reason(name: str) -> str:
    if name in NOT_ROBOT_EXPERIMENTS:
        return NOT_ROBOT_EXPERIMENTS[name] + "; not counted"
    return NOT_OBSERVATIONS.get(name, "not fitted; reported beside the validation")


def calibration_section(entries: list[dict], profile: str = "hardware") -> list[str]:
    """'The hardware verdicts by the calibration's split': the verdicts under ``profile`` as seed
    fractions, one table each for the fit set, the validation set and the experiments in neither
    (the split of analysis/calibration.py), with what was fitted against what."""
    mine = {e["name"]: e for e in entries if e["profile"] == profile}
    if not mine:
        return []
    facts = calibration_facts()
    lines = [
        f"## The {profile} verdicts by the calibration's split",
        "",
        f"The {profile} profile's free figures were calibrated (twmr_drake/hardware/profiles/"
        f"calibration.md): **{len(facts['parameters'])} parameters** "
        f"({', '.join(facts['parameters'])}) **fitted against {len(facts['observations'])} "
        f"observations** ({', '.join(facts['observations'])}). An agreement in the fit set is "
        "what the fit was chosen for, so it is not independent evidence for the profile; the "
        "validation set was held out from the search. Verdicts over seeds as in 'Verdicts over "
        "seeds' below.",
        "",
    ]
    for title, names, note in _calibration_sets(list(mine)):
        if not names:
            continue
        counted = [n for n in names if n not in NOT_ROBOT_EXPERIMENTS and n != "fig18"]
        agree = sum(_verdict(mine[n])["agrees"] for n in counted)
        left = [n for n in names if n not in counted]
        count = f"{agree} of {len(counted)} agree" if counted else "none counted"
        if left:
            count += f" ({', '.join(left)} not counted)"
        lines += [f"**{title}** ({note}): {count}.", ""]
        header = ["experiment", f"{profile} verdict", "default seed failed"]
        if title == "In neither set":
            header.append("why in neither")
        rows = []
        for n in names:
            e = mine[n]
            row = [n, agrees_cell(e), "; ".join(e.get("failed_checks") or []) or "—"]
            if title == "In neither set":
                row.append(_neither_reason(n))
            rows.append(row)
        lines += md_table(header, rows) + [""]
    return lines


def diagram_section(entries: list[dict]) -> list[str]:
    """'Diagrams': a link per experiment and profile to its Drake diagram's Graphviz source
    (NAME.dot) and, where Graphviz was installed, its drawing (NAME.svg)."""
    rows = [e for e in entries if e.get("diagram")]
    if not rows:
        return []
    lines = [
        "## Diagrams",
        "",
        "Each run's Drake diagram (`GetGraphvizString`), as a file beside this report; an SVG "
        "where Graphviz's `dot` was installed (else render one with `dot -Tsvg NAME.dot`):",
        "",
    ]
    for e in rows:
        dot = e["diagram"]
        links = f"[{Path(dot).name}]({dot})"
        if e.get("diagram_svg"):
            links += f", [{Path(e['diagram_svg']).name}]({e['diagram_svg']})"
        lines.append(f"- {e['name']} ({e['profile']}): {links}")
    return lines + [""]


def _verdict(e: dict) -> dict:
    """An entry's verdict; an entry without one (one run, no seeds) is its own."""
    return e.get("verdict") or {
        "label": "yes" if e["agrees"] else "no",
        "agrees": e["agrees"],
        "runs": 1,
    }


def agrees_cell(e: dict) -> str:
    """The main table's "agrees" cell: the verdict's label (bold unless it agrees), whether the
    tighter tolerance changes it, and why a row is not counted."""
    v = _verdict(e)
    text = v["label"] if v["agrees"] else f"**{v['label']}**"
    tol = v.get("tolerance")
    if tol is not None and not tol["matches"]:
        text += f", {'agrees' if tol['agrees'] else 'disagrees'} at tol/{TIGHTER:g}"
    if e["profile"] != "nominal" and e["name"] in NOT_ROBOT_EXPERIMENTS and not v["agrees"]:
        text += " (not counted)"
    return text


def verdict_rule(seeds: int) -> str:
    """The verdict rule in words."""
    return (
        "Under a profile with sensor noise a verdict is the fraction of sensor-noise seeds whose "
        f"run agrees with the paper: the scenario's seed (its run writes the figures) and the next "
        f"{seeds - 1} (metrics only). 'yes' when at least {AGREE_AT:.0%} of the runs agree, 'no' "
        f"when at most {DISAGREE_AT:.0%} do, 'marginal' between; only 'yes' counts as agreeing. "
        f"Under nominal, {ONE_RUN_REASON}. Every default seed is run again with the integrator "
        f"{TIGHTER:g}x tighter (accuracy/{TIGHTER:g}); a cell says so where that run's verdict "
        "differs."
    )


def verdict_section(entries: list[dict], seeds: int) -> list[str]:
    """'Verdicts over seeds': the rule, the count per profile and one row per noisy verdict with
    each seed's outcome and margin."""
    lines = ["## Verdicts over seeds", "", verdict_rule(seeds), ""]
    profiles = list(dict.fromkeys(e["profile"] for e in entries))
    for p in profiles:
        mine = [e for e in entries if e["profile"] == p]
        counted = [e for e in mine if p == "nominal" or e["name"] not in NOT_ROBOT_EXPERIMENTS]
        agree = sum(_verdict(e)["agrees"] for e in counted)
        left = [e["name"] for e in mine if e not in counted]
        note = f" ({', '.join(left)} not counted: the paper's simulation)" if left else ""
        tol = [e for e in mine if _verdict(e).get("tolerance")]
        moved = [e["name"] for e in tol if not _verdict(e)["tolerance"]["matches"]]
        lines.append(
            f"- **{p}**: {agree} of {len(counted)} agree{note}; at tol/{TIGHTER:g} "
            + (
                f"the default seed's verdict changes for {', '.join(moved)}"
                if moved
                else f"every default seed's verdict holds ({len(tol)} runs)"
            )
            + "."
        )
    noisy = [e for e in entries if _verdict(e)["runs"] > 1]
    if noisy:
        seeds_of = noisy[0]["verdict"]["seeds"]
        lines += [
            "",
            "| experiment | profile | verdict | "
            + " | ".join(f"seed {s}" for s in seeds_of)
            + f" | tol/{TIGHTER:g} |",
            "|---|---|---|" + "---|" * (len(seeds_of) + 1),
        ]
        for e in noisy:
            v = e["verdict"]
            cells = [
                f"{'✓' if ok else '✗'} {m:+.2f}" if m is not None else ("✓" if ok else "✗")
                for ok, m in zip(v["per_seed"], v["margins"])
            ]
            tol = v.get("tolerance")
            tcell = "—" if tol is None else f"{'✓' if tol['agrees'] else '✗'} {tol['margin']:+.2f}"
            lines.append(md_row([e["name"], e["profile"], v["label"], *cells, tcell]))
        lines += [
            "",
            "✓/✗: the run agrees / disagrees; the number is its margin (the worst check's signed, "
            "normalized slack, analysis/experiments.py: > 0 passes with that much room).",
        ]
    return lines + [""]


def _ablation_cell(row: dict) -> str:
    fell = {"fell": f"falls {row['fell_at'] or 0:.1f} s", UNRESOLVED: UNRESOLVED}.get(
        row["status"], "no fall"
    )
    text = f"{'yes' if row['agrees'] else 'no'} {row['margin']:+.2f}, {fell}"
    return f"**{text}**" if row.get("flips") else text


def ablation_section(entries: list[dict], ran: bool) -> list[str]:
    """'Ablations': one effect off at a time, per disagreeing hardware experiment (bold: the
    verdict changes)."""
    lines = ["## Ablations: one hardware effect off at a time", ""]
    rows = [e for e in entries if e.get("ablations")]
    if not ran:
        return lines + [
            "Not run: `twmr-drake reproduce --explain` (or `--full`) re-runs each disagreeing "
            "hardware experiment's default seed with one effect switched off at a time "
            f"({', '.join(ABLATIONS)}) and shows which one changes the verdict.",
            "",
        ]
    if not rows:
        return lines + ["No hardware disagreement to explain.", ""]
    lines += [
        "Each disagreeing hardware experiment's default seed, again with ONE effect switched off "
        "(hardware/overlay.py), metrics only. Cells: agrees (yes/no), margin, fall; **bold**: the "
        "verdict changes.",
        "",
        "| experiment | profile | baseline | " + " | ".join(f"{a} off" for a in ABLATIONS) + " |",
        "|---|---|---|" + "---|" * len(ABLATIONS),
    ]
    for e in rows:
        a = e["ablations"]
        by = {r["ablation"]: r for r in a["rows"]}
        cells = [_ablation_cell(by[name]) if name in by else "—" for name in ABLATIONS]
        lines.append(md_row([e["name"], e["profile"], _ablation_cell(a["baseline"]), *cells]))
    flips = [(e["name"], e["ablations"]["flips"]) for e in rows]
    lines += [""] + [
        f"- **{n}**: "
        + (f"the verdict changes with {', '.join(f)} off." if f else "no single effect changes it.")
        for n, f in flips
    ]
    return lines + [""]


def _headline_cell(cell: dict) -> str:
    n = cell["runs"]
    unresolved = cell.get("unresolved", 0)
    if n == 1:
        if cell["falls"]:
            return f"falls at {cell['fell_at']:.1f} s"
        if cell["settled"]:
            return f"settles {cell['settling_time']:.1f} s"
        if unresolved:
            return "push unresolved (drifts farther without one)"
        return f"never settles (IAE x {cell['iae_e1']:.2f} m·s)"
    bits = []
    if cell["falls"]:
        bits.append(f"falls {cell['falls']}/{n}")
    if cell["settled"]:
        bits.append(f"settles {cell['settled']}/{n}, {cell['settling_time']:.1f} s")
    if unresolved:
        bits.append(f"push unresolved {unresolved}/{n}")
    if cell["falls"] + cell["settled"] + unresolved < n:
        bits.append(f"unsettled {n - cell['falls'] - cell['settled'] - unresolved}/{n}")
    return ", ".join(bits)


def headline_section(headline: dict | None) -> list[str]:
    """'The headline claim': per profile the table (tasks × controllers) and the sentence."""
    lines = ["## The headline claim: the FLC does better than linear k and 2k", ""]
    if not headline:
        return lines + [
            "Not run: `twmr-drake reproduce --headline` (or `--full`) runs "
            f"{', '.join(CONTROLLERS)} in {len(TASKS)} tasks ({', '.join(TASKS)}) per profile, "
            "over the seeds under a noisy profile, and says whether the claim holds.",
            "",
        ]
    lines += [
        "Tasks: "
        + "; ".join(f"**{t}**: {d}" for t, (_, d) in TASKS.items())
        + ". Settled: wheel within 2 cm and tilt within 0.01 rad of the "
        "target for the rest of the run (analysis/compare.py); times are medians over the runs "
        "that settled. Better: fewer runs that fall, then more that settle, then a settling time "
        "(or, none settling, a wheel-error IAE) shorter by more than 10 %.",
        "",
    ]
    for profile, tasks in headline["table"].items():
        lines += [
            f"### {profile}",
            "",
            "| task | " + " | ".join(CONTROLLERS) + " | FLC vs k | FLC vs 2k |",
            "|---|" + "---|" * (len(CONTROLLERS) + 2),
        ]
        claim = headline["claims"][profile]
        for task, cells in tasks.items():
            row = claim["per_task"][task]
            lines.append(
                md_row(
                    [task]
                    + [_headline_cell(cells[c]) for c in CONTROLLERS]
                    + [f"{row['vs k']} ({row['on vs k']})", f"{row['vs 2k']} ({row['on vs 2k']})"]
                )
            )
        modes = headline.get("modes", {}).get(profile, {})
        if modes:
            lines += [
                "",
                "Slow modes of the loops ("
                + (
                    "nominal plant, ZOH"
                    if profile == "nominal"
                    else "the hardware loop's smooth part"
                )
                + "): "
                + "; ".join(
                    f"{c} σ = {m['sigma']:+.3f} 1/s, ζ = {m['zeta']:+.3f}"
                    for c, m in modes.items()
                    if m.get("sigma") is not None
                )
                + ".",
            ]
        lines += ["", f"**{claim['sentence']}**", ""]
        lines += [f"- {d}" for d in claim.get("details", [])]
        lines += [""]
    return lines


def disagreement_lines(entries: list[dict]) -> list[str]:
    """'Disagreements and the reasons found': the counted disagreements, then the rows not counted
    (a hardware profile against the paper's own simulation)."""
    lines = []
    for e in entries:
        if counts_as_disagreement(e["name"], e["profile"], _verdict(e)):
            lines.append(f"- **{e['name']}** ({e['profile']}): {e.get('reason', '')}")
    for e in entries:
        v = _verdict(e)
        if not v["agrees"] and not counts_as_disagreement(e["name"], e["profile"], v):
            lines.append(
                f"- {e['name']} ({e['profile']}), not counted: "
                f"{NOT_ROBOT_EXPERIMENTS[e['name']]}. {e.get('reason', '')}"
            )
    return lines or ["None."]
