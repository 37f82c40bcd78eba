"""Executes every notebook in validation/notebooks/ (jupytext percent format) with nbclient, so none rots.

Each notebook runs in a python3 kernel (ipykernel's kernelspec, installed into the venv by
requirements.txt) with its working directory set to validation/notebooks/; figures go to the git-ignored
validation/figures/. A cell that raises fails the test with the cell's traceback.
"""

from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.py"))


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 3


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(drape, path):
    import jupytext
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    nb = jupytext.read(path)
    client = NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    try:
        client.execute()
    except CellExecutionError as e:
        pytest.fail(f"{path.name}: a cell failed:\n{e}")
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert outputs, f"{path.name} produced no output (no table printed or displayed)"
