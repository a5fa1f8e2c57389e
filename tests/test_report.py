"""reproduce's report.md: it renders (markdown-it), it is short, it links its diagrams, it shows the
hardware verdicts by the calibration's split, the explanations and the headline table."""

import json
import re

import pytest
from markdown_it import MarkdownIt

from twmr_drake.analysis.calibration import FIT_SET, VALIDATION_SET
from twmr_drake.analysis.experiments import EXPERIMENTS
from twmr_drake.analysis.explain import ABLATIONS, NOT_ROBOT_EXPERIMENTS
from twmr_drake.io.report import calibration_role, reproduce
from twmr_drake.io.sections import calibration_facts, md_cell, md_row

#: fig18's paper text and fig7's observed text carry pipes (|k_i|, max|x|); fig9 disagrees under
#: the hardware profile (explained, ablated); fig13 is in the fit set and agrees; fig7 is the
#: paper's simulation (neither set, not counted).
NAMES = ("fig7", "fig9", "fig13", "fig18")
PROFILES = ("nominal", "hardware")
#: A verdict cell: a label (one run, or a seed fraction), what the tighter tolerance changes, and
#: whether the row is not counted; bold (a disagreement) or not.
VERDICT = re.compile(
    r"^(\*\*)?(yes|no|marginal)( \(\d+/\d+\))?(\*\*)?"
    r"(, (agrees|disagrees) at tol/10)?( \(not counted\))?$"
)


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    summary = reproduce(
        out,
        names=NAMES,
        profiles=PROFILES,
        progress=lambda s: None,
        mcap=False,
        seeds=2,
        ablations=True,
        headline=True,
        headline_tasks=("tilt",),
        bar=False,
    )
    return out, summary, (out / "report.md").read_text()


def _tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """(header cells, body rows' cells) of every table markdown-it finds in ``text``."""
    tokens = MarkdownIt("commonmark").enable("table").parse(text)
    tables, row, in_head = [], None, False
    for tok in tokens:
        if tok.type == "table_open":
            tables.append(([], []))
        elif tok.type == "thead_open":
            in_head = True
        elif tok.type == "thead_close":
            in_head = False
        elif tok.type == "tr_open":
            row = []
        elif tok.type == "inline" and row is not None:
            row.append(tok.content)
        elif tok.type == "tr_close":
            (tables[-1][0].extend if in_head else tables[-1][1].append)(row)
            row = None
    return tables


def test_md_cell_escapes_pipes_and_line_breaks():
    assert md_cell("max|x| 0.1") == r"max\|x\| 0.1"
    assert md_cell("a\nb") == "a b"
    assert md_row(["|k_i|", 2]) == r"| \|k_i\| | 2 |"


def test_every_table_row_has_the_headers_columns_and_verdict_cells_are_verdicts(reproduced):
    _, summary, text = reproduced
    tables = _tables(text)
    assert len(tables) >= 6  # main, split (2-3), seeds, ablations, headline x 2
    verdict_cells = 0
    for header, rows in tables:
        assert rows, header
        for r in rows:
            assert len(r) == len(header), (header, r)
        for j, h in enumerate(header):
            if h.endswith(": agrees") or h.endswith(" verdict") or h == "verdict":
                for r in rows:
                    if r[j] != "—":
                        verdict_cells += 1
                        assert VERDICT.match(r[j]), (h, r[j])
    assert verdict_cells >= 2 * len(NAMES)
    main = tables[0]
    assert main[0] == [
        "experiment",
        "paper",
        "hardware calibration",
        "nominal: simulation",
        "nominal: agrees",
        "hardware: simulation",
        "hardware: agrees",
    ]
    rows = {r[0]: r for r in main[1]}
    assert rows["fig18"][1] == EXPERIMENTS["fig18"].paper  # its |k_i| pipes stay in the cell
    assert "max|x|" in rows["fig7"][3]


def test_report_is_short_and_links_each_diagram(reproduced):
    out, summary, text = reproduced
    lines = text.splitlines()
    assert len(lines) < 300
    assert "digraph" not in text  # the Graphviz sources are files, not pasted
    for profile in PROFILES:
        for name in ("fig7", "fig9", "fig13"):
            rel = f"{profile}/{name}.dot"
            assert f"- {name} ({profile}): [{name}.dot]({rel})" in lines
            dot = (out / rel).read_text()
            assert dot.startswith("digraph") and "plant" in dot and "controller" in dot
            svg = out / profile / f"{name}.svg"
            assert (f"[{name}.svg]({profile}/{name}.svg)" in text) == svg.exists()
    assert "hardware" in (out / "hardware" / "fig9.dot").read_text()


def test_hardware_verdicts_by_the_calibration_split(reproduced):
    _, summary, text = reproduced
    section = text.split("## The hardware verdicts by the calibration's split")[1].split("\n## ")[0]
    facts = calibration_facts()
    assert (
        f"**{len(facts['parameters'])} parameters** ({', '.join(facts['parameters'])}) "
        f"**fitted against {len(facts['observations'])} observations**"
    ) in section
    assert "not independent evidence" in section
    by = {(e["name"], e["profile"]): e for e in summary["experiments"]}
    tables = _tables(section)
    titles = re.findall(r"^\*\*(.+?)\*\* \(", section, flags=re.M)
    assert titles == ["Fit set", "Validation set", "In neither set"]
    expected = [
        [n for n in NAMES if n in FIT_SET],
        [n for n in NAMES if n in VALIDATION_SET],
        [n for n in NAMES if n not in FIT_SET and n not in VALIDATION_SET],
    ]
    for (_, rows), names in zip(tables, expected):
        assert [r[0] for r in rows] == names
        for r in rows:
            v = by[(r[0], "hardware")].get("verdict")
            label = v["label"] if v else "yes"
            assert label in r[1]
            assert label.endswith(("/2)",)) or r[0] == "fig18"
    fig7 = next(r for r in tables[2][1] if r[0] == "fig7")
    assert NOT_ROBOT_EXPERIMENTS["fig7"] in fig7[-1] and "not counted" in fig7[-1]


def test_fig7_under_hardware_is_the_papers_simulation_and_not_counted(reproduced):
    _, summary, text = reproduced
    assert "(simulation)" in EXPERIMENTS["fig7"].paper
    line = next(ln for ln in text.splitlines() if ln.startswith("- **hardware**: "))
    counted = [n for n in NAMES if n != "fig7"]
    assert f"of {len(counted)} agree (fig7 not counted: the paper's simulation)" in line
    assert "- **fig7** (hardware)" not in text


def test_full_report_has_explanations_and_the_headline(reproduced):
    _, summary, text = reproduced
    fig9 = next(
        e for e in summary["experiments"] if (e["name"], e["profile"]) == ("fig9", "hardware")
    )
    assert [r["ablation"] for r in fig9["ablations"]["rows"]] == list(ABLATIONS)
    assert "σ = " in fig9["reason"] and "One effect off at a time" in fig9["reason"]
    assert "| fig9 | hardware |" in text.split("## Ablations")[1]
    head = summary["headline"]
    assert set(head["table"]) == set(PROFILES)
    assert head["table"]["hardware"]["tilt"]["flc"]["runs"] == 2
    for p in PROFILES:
        sentence = head["claims"][p]["sentence"]
        assert f"**{sentence}**" in text
        assert sentence.startswith(f"{p}: the claim ") and sentence.count(". ") == 0
    data = json.loads((summary and (reproduced[0] / "summary.json")).read_text())
    assert data["ablations_run"] is True and data["headline"]["claims"]


def test_report_names_each_experiment_s_part_in_the_calibration():
    assert [calibration_role(n) for n in FIT_SET] == ["fit"] * len(FIT_SET)
    assert [calibration_role(n) for n in VALIDATION_SET] == ["validation"] * len(VALIDATION_SET)
    assert calibration_role("fig7") == "—" and calibration_role("eq13") == "—"
