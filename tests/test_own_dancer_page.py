"""Your own dancer in a real page (`puppeteer app`, Voila, headless Chromium): upload a BVH of another
skeleton (the CMU recording with Unity names, inches, Z up), a quick training, Play; the view then
draws the new skeleton and keeps drawing."""

import os
import shutil
from dataclasses import replace

import pytest
from browser import CHROMIUM, app_server, chromium_page
from test_roles import renamed

import workbench as wb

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
        assert "Trained 5 epochs" in page.inner_text(".workbench-panels")
        play.click()
        page.wait_for_function(f"{VIEW}.pose && {VIEW}.pose.length === {points * 3} && {VIEW}.drawn > 20", timeout=60_000)
        drawn, last = page.evaluate(f"[{VIEW}.drawn, {VIEW}.last]")
        page.wait_for_function(f"{VIEW}.drawn > {drawn + 30} && {VIEW}.last > {last + 30}", timeout=10_000)  # it dances on
        assert "Playing it now" in page.inner_text(".workbench-panels")
        assert page.problems == [], page.problems
