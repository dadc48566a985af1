"""The live-sensor panel in a real page: `puppeteer app` (Voila) in headless Chromium, a simulated BNO055
on a pty in this process. In the page: open the sensor's section, try a port that is not there, type the
simulator's, connect, see the calibration, let the sensor drive, unplug it and see the panel retry, plug it
back, disconnect; and a sensor held still drives the hand onto its ball."""

import os
import re
import shutil

import pytest
from browser import CHROMIUM, app_server, chromium_page

from workbench.devices.bno055 import euler_to_quat
from workbench.devices.bno055_sim import Bno055Simulator

if not shutil.which(CHROMIUM):
    if os.environ.get("WORKBENCH_REQUIRE_BROWSER"):
        pytest.fail(f"{CHROMIUM} is missing and WORKBENCH_REQUIRE_BROWSER is set", pytrace=False)
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)", allow_module_level=True)

from playwright.sync_api import expect  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def button(section, words):
    """The button that reads exactly ``words`` (its icon is drawn by CSS, not text)."""
    return section.locator("button", has_text=re.compile(rf"^\s*{words}\s*$"))


def bars_at(section, width):
    """All four calibration bars drawn ``width`` wide (waits for it)."""
    expect(section.locator(f".widget-hprogress .progress-bar[style*='width: {width};']")).to_have_count(4, timeout=20_000)


def test_connect_unplug_replug_disconnect_from_the_page(tmp_path):
    with Bno055Simulator(calibration_seconds=0.5) as sim, app_server(tmp_path) as url, chromium_page(tmp_path) as page:
        page.goto(url)
        page.wait_for_selector(".workbench-view canvas", timeout=180_000)
        header = page.locator(".jupyter-widget-Collapse-header", has_text="sensor")  # whatever the section's title says
        section = page.locator(".jupyter-widget-Collapse").filter(has=header)
        header.click()
        connect = button(section, "connect")
        drives = section.get_by_role("checkbox", name=re.compile("sensor drives"))
        expect(connect).to_be_visible()
        expect(drives).to_be_disabled()
        bars_at(section, "0%")

        port = section.locator("input[list]")  # the port box (a combobox)
        port.fill("/dev/does-not-exist")
        connect.click()
        expect(section).to_contain_text("cannot open /dev/does-not-exist: there is no such port", timeout=20_000)
        expect(connect).to_be_visible()  # offers to connect again, never "disconnect" beside a port that did not open
        expect(button(section, "disconnect")).to_have_count(0)

        port.fill(sim.port)
        connect.click()
        expect(section).to_contain_text(f"connected to {sim.port}", timeout=20_000)
        expect(button(section, "disconnect")).to_be_visible()
        bars_at(section, "100%")  # the simulator's calibration is full after half a second
        expect(section).to_contain_text("from the floor")
        expect(drives).to_be_enabled()
        drives.check()
        expect(drives).to_be_checked()

        sim.disappear()
        expect(section).to_contain_text("connection lost", timeout=20_000)
        expect(section).to_contain_text("trying again")
        expect(button(section, "stop retrying")).to_be_visible()
        bars_at(section, "0%")

        sim.reappear()
        expect(section).to_contain_text("reconnected 1 time", timeout=20_000)
        bars_at(section, "100%")

        button(section, "disconnect").click()
        expect(section).to_contain_text("not connected", timeout=20_000)
        expect(connect).to_be_visible()
        expect(section).not_to_contain_text("from the floor")
        bars_at(section, "0%")
        expect(drives).not_to_be_checked()
        expect(drives).to_be_disabled()
        assert page.problems == [], page.problems


def test_a_sensor_held_pointing_ahead_puts_the_hand_on_its_ball(tmp_path, dance_a):
    """The sensor path of the drag test (#36): the simulated sensor points straight ahead, level, the nearest
    filter (50 cm ahead, 11 cm below the root: within 6 cm of a recorded place of the right hand) becomes
    the target, and the hand is drawn within 30 px of its ball within 2 s of the target reaching the page."""
    import numpy as np
    from page_checks import hand_to_ball_px, until, view_stats

    hand = dance_a.skeleton.index("right_hand")
    ahead = euler_to_quat(0.0, 0.0, 0.0)
    with Bno055Simulator(orientation=lambda t: ahead, calibration_seconds=0.5) as sim, app_server(tmp_path) as url:
        with chromium_page(tmp_path) as page:
            page.goto(url)
            page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 20", timeout=180_000)
            header = page.locator(".jupyter-widget-Collapse-header", has_text="sensor")
            section = page.locator(".jupyter-widget-Collapse").filter(has=header)
            header.click()
            section.locator("input[list]").fill(sim.port)
            button(section, "connect").click()
            expect(section).to_contain_text(f"connected to {sim.port}", timeout=20_000)
            section.get_by_role("checkbox", name=re.compile("sensor drives")).check()

            def aimed():
                targets = np.reshape(view_stats(page).get("targetsReceived") or [], (-1, 4))
                return len(targets) == 1 and targets[0, 0] == hand and np.allclose(targets[0, 1:], (50, -11.1, 0), atol=1)

            until(page, aimed, timeout=20, what="the sensor's target, 50 cm ahead, for the right hand")
            try:
                page.wait_for_function(f"{hand_to_ball_px(hand)} < 30", timeout=2_000)
            except Exception:
                pytest.fail(f"the hand was drawn {page.evaluate(hand_to_ball_px(hand)):.0f} px from the sensor's ball after 2 s")
            assert page.problems == [], page.problems
