"""Recording in a real page: a Voila notebook shows the record panel beside the dancer; Record, 2 s, Stop,
and the motion download is saved by the browser as a BVH that reads back."""

import os
import shutil

import nbformat
import pytest
from browser import CHROMIUM, chromium_page, voila_server

import workbench as wb

pytestmark = [pytest.mark.browser, pytest.mark.slow]

if not shutil.which(CHROMIUM):
    if os.environ.get("WORKBENCH_REQUIRE_BROWSER"):
        pytest.fail(f"{CHROMIUM} is missing and WORKBENCH_REQUIRE_BROWSER is set", pytrace=False)
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)", allow_module_level=True)

NOTEBOOK = """\
import ipywidgets as widgets
import workbench as wb
from workbench.core.instrument import Instrument
from workbench.widgets import DancerView, RecordPanel

engine = wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_a"))
instrument = Instrument(engine.motion.skeleton)
engine.start()
widgets.HBox([DancerView(engine, instrument), RecordPanel(engine, instrument)])
"""


def test_record_stop_and_download_the_motion(tmp_path):
    notebook = tmp_path / "record.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(NOTEBOOK)]), notebook)
    with voila_server(tmp_path, notebook) as url, chromium_page(tmp_path) as page:
        page.goto(url)
        page.wait_for_selector(".workbench-view canvas", timeout=120_000)
        record = page.locator(".workbench-record")
        assert "Record" in record.inner_text() and record.get_attribute("title")
        record.click()
        page.wait_for_function("document.body.innerText.includes('Recording take 1')", timeout=20_000)
        page.wait_for_timeout(2000)  # a take of two seconds
        assert "Stop" in record.inner_text()
        record.click()
        button = page.locator(".workbench-download-bvh")
        button.wait_for(state="visible", timeout=20_000)
        with page.expect_download(timeout=20_000) as caught:
            button.click()
        download = caught.value
        assert download.suggested_filename.startswith("performance-") and download.suggested_filename.endswith(".bvh")
        saved = tmp_path / download.suggested_filename
        download.save_as(saved)
        motion = wb.load_motion(saved)
        assert 80 <= motion.n_frames <= 200, motion.n_frames  # about 2 s at 50 fps, and the clicks' delays
        assert page.problems == [], page.problems
