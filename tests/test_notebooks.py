"""The notebooks in ``notebooks/``: committed without outputs, and executed (a copy) with nbclient.

Execution runs each notebook in a fresh IPython kernel of *this* interpreter (``sys.executable -m
ipykernel_launcher``, through a kernelspec written to a temporary directory, so that a user-level
``python3`` kernelspec pointing at another Python cannot be picked up), with
``TWMR_NOTEBOOK_QUICK=1`` so that long runs are shortened, in a temporary working directory.  The
executed notebook is written to the temporary directory only; the files in the repository are never
modified.

Clear outputs before committing with e.g.
``jupyter nbconvert --clear-output --inplace notebooks/*.ipynb``.
"""

import json
import os
import sys
from pathlib import Path

import pytest

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
EXPECTED = {
    "01_plant_and_lqr.ipynb",
    "02_fuzzy_rule_base.ipynb",
    "03_paper_experiments.ipynb",
    "04_hardware_effects.ipynb",
    "05_region_of_attraction.ipynb",
    "06_synthesized_flc.ipynb",
}
QUICK_FLAG = 'QUICK = os.environ.get("TWMR_NOTEBOOK_QUICK") == "1"'
CELL_TIMEOUT = 300  # [s] per cell


def _ids(paths):
    return [p.name for p in paths]


def _source(cell) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def test_the_notebooks_are_there():
    assert EXPECTED <= {p.name for p in NOTEBOOKS}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_committed_without_outputs(path):
    """No outputs, no execution counts (plain JSON: runs without nbformat installed)."""
    nb = json.loads(path.read_text(encoding="utf-8"))
    dirty = [
        i
        for i, cell in enumerate(nb["cells"])
        if cell["cell_type"] == "code"
        and (cell.get("outputs") or cell.get("execution_count") is not None)
    ]
    assert not dirty, (
        f"{path.name}: code cells {dirty} have outputs or execution counts; clear them "
        f"(jupyter nbconvert --clear-output --inplace {path.relative_to(NOTEBOOK_DIR.parent)})"
    )
    code = [cell for cell in nb["cells"] if cell["cell_type"] == "code"]
    assert code and QUICK_FLAG in _source(code[0]), (
        f"{path.name}: the first code cell must set the test flag: {QUICK_FLAG}"
    )


@pytest.fixture(scope="module")
def kernel_dir(tmp_path_factory):
    """A kernelspec for this interpreter, in a directory of its own."""
    root = tmp_path_factory.mktemp("kernels")
    spec = root / "twmr-notebook-test"
    spec.mkdir()
    repo = str(NOTEBOOK_DIR.parent)
    pythonpath = os.pathsep.join(
        [repo] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])
    )
    (spec / "kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": "twmr_drake notebook test",
                "language": "python",
                # The kernel inherits this process's environment; these are added on top.
                "env": {"TWMR_NOTEBOOK_QUICK": "1", "PYTHONPATH": pythonpath, "MPLBACKEND": "Agg"},
            }
        )
    )
    return root


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_executes(path, kernel_dir, tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import KernelManager

    nb = nbformat.read(path, as_version=4)
    # First, in the executed copy only: which interpreter runs the kernel.
    nb.cells.insert(0, nbformat.v4.new_code_cell("import sys; print(sys.executable)"))
    ksm = KernelSpecManager(kernel_dirs=[str(kernel_dir)])
    km = KernelManager(kernel_name="twmr-notebook-test", kernel_spec_manager=ksm)
    client = nbclient.NotebookClient(
        nb,
        km=km,
        timeout=CELL_TIMEOUT,
        allow_errors=False,
        resources={"metadata": {"path": str(tmp_path)}},
    )
    try:
        client.execute()
    finally:
        nbformat.write(nb, tmp_path / path.name)  # the executed copy, for inspection
    printed = "".join(o.get("text", "") for o in nb.cells[0].outputs).strip()
    assert os.path.realpath(printed) == os.path.realpath(sys.executable)
