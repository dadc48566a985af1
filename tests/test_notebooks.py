"""Every teaching notebook runs top to bottom in a fresh kernel, as a reader would run it; all but the one
on your own dancer (06) with pybullet hidden, as on a laptop that cannot install it."""

import shutil
from pathlib import Path

import nbformat
import pytest
from browser import isolated_env
from nbclient import NotebookClient

pytestmark = [pytest.mark.slow]

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))
#: what a reader without pybullet's wheel (macOS, Windows, Python 3.12 and newer) can run
WITHOUT_PYBULLET = ("01", "02", "03", "04", "05", "07", "08")


def test_the_notebooks_are_numbered_and_all_here():
    assert [n.name[:2] for n in NOTEBOOKS] == ["01", "02", "03", "04", "05", "06", "07", "08"]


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


#: what the notebooks emphasise that is no control of the page: names of methods and terms, Jupyter's own menu
NOT_CONTROLS = {
    "iterative autoencoding",
    "run all",
    "forward kinematics + kd-tree + latent difference",
    "current",
    "target",
    "the reach",
    "impulse",
    "chain",
    "noise",
    "bno055",
    "through",
    "blue figure",
    "pale blue ghost",
    "red box",
    "red ball",
    "the data used in this project was obtained from mocap.cs.cmu.edu. the database was created with "
    "funding from nsf eia-0196217.",
}


def page_words() -> set[str]:
    """Every word a person reads on the workbench page: the panels' titles, labels, buttons and options
    (from a real `Workbench`), and the text of the page's own browser code (the view's bar, the sound)."""
    import re

    import ipywidgets as widgets

    import workbench as wb

    bench = wb.Workbench(start=False)
    words, seen = set(), [bench]
    try:
        while seen:
            w = seen.pop()
            for name in ("description", "value", "placeholder"):
                text = getattr(w, name, None)
                if isinstance(text, str):
                    words.add(re.sub(r"<[^>]+>", " ", text))
            words.update(str(label) for label in getattr(w, "_options_labels", ()))
            if isinstance(w, widgets.Accordion):
                words.update(w.titles)
            seen.extend(c for c in getattr(w, "children", ()) if isinstance(c, widgets.Widget))
    finally:
        bench.close()
    for script in (Path(__file__).parents[1] / "js").glob("*.js"):
        words.update(re.findall(r'"([^"\n]+)"', script.read_text()))
    return {" ".join(w.lower().split()) for w in words}


def test_the_notebooks_name_the_pages_controls_in_its_own_words():
    """Each control a notebook names (in bold or italics) is on the page, as the page says it."""
    import re

    words = page_words()
    wrong = []
    for path in NOTEBOOKS:
        if path.name.startswith("07"):  # the paper's experiments: its terms, no page
            continue
        for cell in nbformat.read(path, as_version=4).cells:
            if cell.cell_type != "markdown":
                continue
            for phrase in re.findall(r"\*\*([^*]+)\*\*|(?<!\*)\*([^*\s][^*]*?)\*(?!\*)", cell.source):
                phrase = " ".join("".join(phrase).lower().split())
                if phrase not in NOT_CONTROLS and not any(phrase in w for w in words):
                    wrong.append(f"{path.name}: {phrase!r}")
    assert not wrong, wrong
