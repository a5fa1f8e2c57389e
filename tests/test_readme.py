"""The README's Python examples run as written, and its names import from ``twmr_drake``."""

import re
from pathlib import Path

import matplotlib
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_has_python_examples():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    matplotlib.use("Agg")  # the test has no display; the example itself selects no backend
    namespace: dict = {}
    exec(compile(BLOCKS[index], f"README.md python block {index}", "exec"), namespace)


def test_readme_notebook_names_import_from_the_package():
    import twmr_drake

    for name in (
        "TwmrPlant",
        "design_lqr",
        "equilibrium",
        "builtin_scenario",
        "make_closed_loop",
        "simulate",
    ):
        assert hasattr(twmr_drake, name), name


def test_importing_the_package_keeps_the_matplotlib_backend():
    """Only the command line selects Agg: a notebook's backend survives every import."""
    import os
    import subprocess
    import sys

    code = (
        "import matplotlib; import twmr_drake, twmr_drake.io.plotting, twmr_drake.io.report, "
        "twmr_drake.io.roa_plots, twmr_drake.cli; print(matplotlib.get_backend())"
    )
    env = dict(os.environ, MPLBACKEND="svg")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "svg"


def test_readme_notebook_snippet_shows_its_plot_in_a_fresh_kernel():
    """The 'In a notebook' block, run as one cell in a fresh Jupyter kernel with the kernel's own
    backend (inline), leaves an image in the cell's outputs: the plot is shown, not only a
    ``<Figure ...>`` text."""
    import nbformat
    from nbclient import NotebookClient

    block = README.read_text().split("In a notebook:", 1)[1]
    code = re.search(r"```python\n(.*?)```", block, flags=re.S).group(1)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(code)])
    NotebookClient(nb, timeout=300, kernel_name="python3").execute()
    outputs = nb.cells[0].outputs
    assert not [o for o in outputs if o.output_type == "error"], outputs
    assert any("image/png" in o.get("data", {}) for o in outputs), [o.output_type for o in outputs]


def _command_rows() -> list[str]:
    return [line for line in README.read_text().splitlines() if line.startswith("| `twmr-drake ")]


def test_readme_command_table_lists_every_command_with_an_example_that_parses():
    """Every sub-command has a row, and each row's example ("e.g. `twmr-drake ...`") is accepted
    by the command's own parser (parsed only, not run)."""
    import argparse
    import shlex

    from twmr_drake.cli.app import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    rows = _command_rows()
    named = {row.split("`")[1].split()[1] for row in rows}
    assert named == set(sub.choices), named ^ set(sub.choices)
    for row in rows:
        examples = re.findall(r"e\.g\. `(twmr-drake [^`]+)`", row)
        assert examples, row[:60]
        for example in examples:
            parser.parse_args(shlex.split(example)[1:])
