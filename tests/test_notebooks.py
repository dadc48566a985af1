"""Every teaching notebook runs top to bottom in a fresh kernel, as a reader would run it; all but the one
on your own dancer (06) with pybullet hidden, as on a laptop that cannot install it."""

import shutil
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from browser import isolated_env

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))
#: what a reader without pybullet's wheel (macOS, Windows, Python 3.12 and newer) can run
WITHOUT_PYBULLET = ("01", "02", "03", "04", "05", "07")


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
    if path.name[:2] in WITHOUT_PYBULLET:  # modules first on the kernel's path that fail as a missing package does
        hidden = tmp_path / "hidden"
        hidden.mkdir()
        for module in ("pybullet", "pybullet_data"):
            (hidden / f"{module}.py").write_text(f"raise ModuleNotFoundError('hidden by the test', name={module!r})\n")
        monkeypatch.setenv("PYTHONPATH", str(hidden))
    nb = nbformat.read(work / path.name, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(work)}}).execute()
    errors = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs if o.output_type == "error"]
    assert not errors
