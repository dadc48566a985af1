"""Your own dancer in a real page (`puppeteer app`, Voila, headless Chromium): upload a BVH of another
skeleton (the CMU recording with Unity names, inches, Z up), a quick training, Play; the view then
draws the new skeleton and keeps drawing. And a view on the page told to follow another dancer draws
the new skeleton in place."""

import os
import re
import shutil
from dataclasses import replace

import nbformat
import pytest
from browser import CHROMIUM, app_server, chromium_page, voila_server
from test_roles import renamed

import workbench as wb
from workbench.widgets.own_dancer import QUICK_EPOCHS

pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.train]

if not shutil.which(CHROMIUM):
    if os.environ.get("WORKBENCH_REQUIRE_BROWSER"):
        pytest.fail(f"{CHROMIUM} is missing and WORKBENCH_REQUIRE_BROWSER is set", pytrace=False)
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)", allow_module_level=True)

VIEW = "window.__workbench_views && window.__workbench_views.length === 1 && window.__workbench_views[0]"


def test_upload_train_quickly_and_play_a_dancer_of_another_skeleton(tmp_path, cmu_dir):
    cmu = wb.load_motion(cmu_dir / "01_01.bvh")
    cmu = replace(cmu, rotations=cmu.rotations[:400], root_positions=cmu.root_positions[:400])
    path = tmp_path / "my_dance.bvh"
    wb.save_bvh(cmu, path, names=renamed(cmu, "unity"), unit="inch", up="+Z")
    points = len(cmu.skeleton.names)
    with app_server(tmp_path) as url, chromium_page(tmp_path) as page:
        page.goto(url)
        page.wait_for_function(f"{VIEW}.drawn > 20", timeout=120_000)
        before = page.evaluate("window.__workbench_views[0].pose.length")
        assert before != points * 3
        page.get_by_text("your own dancer").click()
        with page.expect_file_chooser() as chooser:
            page.locator(".workbench-own-upload").click()
        chooser.value.set_files(str(path))
        page.wait_for_selector(".workbench-skeleton", timeout=30_000)
        assert "unit inch" in page.inner_text(".workbench-panels") and "up +Z" in page.inner_text(".workbench-panels")
        page.get_by_text("a quick try").click()
        page.locator(".workbench-own-train").click()
        page.wait_for_selector(".workbench-curves", timeout=60_000)  # the curves grow while it trains
        assert page.evaluate(f"{VIEW}.drawn") > 20  # and the dancer goes on
        play = page.locator(".workbench-own-play")
        play.wait_for(state="visible", timeout=120_000)
        trained = re.search(r"Trained (\d+) epochs", page.inner_text(".workbench-panels"))
        assert trained and QUICK_EPOCHS / 2 < int(trained[1]) <= QUICK_EPOCHS, page.inner_text(".workbench-panels")
        play.click()
        page.wait_for_function(f"{VIEW}.pose && {VIEW}.pose.length === {points * 3} && {VIEW}.drawn > 20", timeout=60_000)
        drawn, last = page.evaluate(f"[{VIEW}.drawn, {VIEW}.last]")
        page.wait_for_function(f"{VIEW}.drawn > {drawn + 30} && {VIEW}.last > {last + 30}", timeout=10_000)  # it dances on
        assert "Playing it now" in page.inner_text(".workbench-panels")
        assert page.problems == [], page.problems


FOLLOW = """\
import ipywidgets as widgets
import workbench as wb
from workbench.core.model.network import AdversarialAutoencoder, weights_of
from workbench.widgets import DancerView

cmu = wb.load_motion("CMU")
config = wb.ModelConfig(n_joints=cmu.skeleton.n_joints, hidden=16, dense=16, disc_hidden=16)
engines = [wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_a")),
           wb.Engine(wb.Model(config, weights_of(AdversarialAutoencoder(config)), cmu.skeleton), cmu)]
view = DancerView(engines[0])
button = widgets.Button(description="another dancer")
button.add_class("another-dancer")
def another(_):
    engines[0].stop()
    view.follow(engines[1])
    engines[1].start()
button.on_click(another)
engines[0].start()
widgets.VBox([view, button])
"""


def test_a_view_on_the_page_follows_a_dancer_of_another_skeleton_in_place(tmp_path, cmu_dir):
    points = len(wb.load_motion(cmu_dir / "01_01.bvh").skeleton.names)
    notebook = tmp_path / "follow.ipynb"
    code = FOLLOW.replace('"CMU"', repr(str(cmu_dir / "01_01.bvh")))
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(code)]), notebook)
    with voila_server(tmp_path, notebook) as url, chromium_page(tmp_path) as page:
        page.goto(url)
        page.wait_for_function(f"{VIEW}.drawn > 20", timeout=120_000)
        assert page.evaluate(f"{VIEW}.pose.length") != points * 3
        page.evaluate("window.__workbench_views[0].before = true")  # the stats of the figure drawn first
        page.locator(".another-dancer").click()
        page.wait_for_function(f"{VIEW}.pose && {VIEW}.pose.length === {points * 3} && {VIEW}.drawn > 20", timeout=60_000)
        assert page.evaluate(f"{VIEW}.before") is None  # drawn anew, in the same page view
        drawn = page.evaluate(f"{VIEW}.drawn")
        page.wait_for_function(f"{VIEW}.drawn > {drawn + 30}", timeout=10_000)  # it dances on
        assert page.problems == [], page.problems
