"""Every teaching notebook runs top to bottom in a fresh kernel, as a reader would run it."""

import shutil
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from browser import isolated_env

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))


def test_the_notebooks_are_numbered_and_all_here():
    assert [n.name[:2] for n in NOTEBOOKS] == ["01", "02", "03", "04", "05", "06", "07"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_top_to_bottom(path, tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    shutil.copy(path, work)  # it may write files (a BVH, a model): into a scratch folder, not the repo
    for name, value in isolated_env(tmp_path / "home").items():
        monkeypatch.setenv(name, value)
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))
    nb = nbformat.read(work / path.name, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(work)}}).execute()
    errors = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs if o.output_type == "error"]
    assert not errors
