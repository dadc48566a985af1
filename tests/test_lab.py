"""The workbench in JupyterLab in headless Chromium: a tab closed and reopened on a running workbench."""

import os
import shutil
import time

import pytest

from browser import CHROMIUM, chromium_page, lab_server

if not shutil.which(CHROMIUM):
    if os.environ.get("WORKBENCH_REQUIRE_BROWSER"):
        pytest.fail(f"{CHROMIUM} is missing and WORKBENCH_REQUIRE_BROWSER is set", pytrace=False)
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)", allow_module_level=True)


def test_a_tab_closed_and_reopened_on_a_running_workbench_catches_up(tmp_path):
    """JupyterLab keeps the kernel when a tab closes: the engine dances on, and a new tab's view picks up
    the stream where it is now (not where the old tab left it)."""
    import nbformat

    notebook = nbformat.v4.new_notebook()
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    notebook.cells = [nbformat.v4.new_code_cell("import workbench as wb\nbench = wb.Workbench()\nbench")]
    nbformat.write(notebook, tmp_path / "show.ipynb")
    with lab_server(tmp_path) as url:
        with chromium_page(tmp_path) as page:
            page.goto(url("show.ipynb"))
            page.wait_for_function("window.jupyterapp && document.querySelector('.jp-Notebook')", timeout=120_000)
            page.wait_for_timeout(3000)
            page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
            page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 100", timeout=120_000)
            page.evaluate("window.jupyterapp.commands.execute('docmanager:save')")
            page.wait_for_timeout(2000)
            left_at = page.evaluate("window.__workbench_views[0].last")
            problems = list(page.problems)
        time.sleep(5)  # no tab open: the dancer goes on in the kernel
        with chromium_page(tmp_path) as page:
            page.goto(url("show.ipynb"))
            page.wait_for_function("window.__workbench_views && window.__workbench_views.length && window.__workbench_views[0].drawn > 50",
                                   timeout=120_000)
            now_at = page.evaluate("window.__workbench_views[0].last")
            problems += page.problems
    assert now_at > left_at + 5 * 50 * 0.8, (left_at, now_at)  # the engine kept running while no tab was open
    assert problems == []
