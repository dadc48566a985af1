"""The workbench in a real browser: `puppeteer app` (Voila) in headless Chromium, driven by Playwright.

One page for the module, the tests in order: before any click there is no sound, the 3D canvas shows
the dancer, sound plays for a minute without running dry (unless its stream stops for longer than its
cushion) while the view keeps drawing (two in five of the frames it receives at least), a kernel stall's
backlog drains (and the jitter buffer, on a clock of its own, drains, stretches and stays bounded),
moving a slider in the page changes the pose drawn, and the page logged no errors of ours.
"""

import os
import shutil
import time

import numpy as np
import pytest
from browser import CHROMIUM, app_server, chromium_page
from page_checks import until

pytestmark = [pytest.mark.browser, pytest.mark.slow]

if not shutil.which(CHROMIUM):
    if os.environ.get("WORKBENCH_REQUIRE_BROWSER"):
        pytest.fail(f"{CHROMIUM} is missing and WORKBENCH_REQUIRE_BROWSER is set", pytrace=False)
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)", allow_module_level=True)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    home = tmp_path_factory.mktemp("browser")
    with app_server(home) as url, chromium_page(home) as page:
        page.goto(url, wait_until="commit")
        # what the page says while the workbench is being built, before the dancer is on screen
        page.said_while_loading = page.wait_for_function(
            "() => { const line = document.querySelector('.workbench-loading');"
            " return line && line.innerText.trim() && !document.querySelector('.workbench-view canvas') && line.innerText; }",
            timeout=120_000,
            polling=100,
        ).json_value()
        page.wait_for_selector(".workbench-view canvas", timeout=120_000)
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 50", timeout=60_000)
        yield page


def view_stats(page):
    return page.evaluate("({...window.__workbench_views[0], pose: Array.from(window.__workbench_views[0].pose)})")


def sound_stats(page):
    return page.evaluate("({...window.__workbench_sounds[0]})")


def test_the_page_says_what_it_is_loading_before_the_dancer_appears(page):
    assert page.said_while_loading.endswith("…"), page.said_while_loading  # e.g. "preparing the instrument…"
    assert page.locator(".workbench-loading").inner_text() == ""  # and says nothing once the dancer dances


def test_sound_waits_for_a_click(page):
    button = page.locator(".workbench-sound-start")
    assert button.is_visible() and "Start" in button.inner_text()
    assert sound_stats(page)["state"] == "stopped"  # no AudioContext before the user asks for sound


def test_canvas_shows_the_dancer(page):
    shot = page.locator(".workbench-view canvas").screenshot()
    import io

    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(shot)).convert("L"), dtype=float)
    dark = (pixels < 80).mean()  # the stick figure's lines and joints are near black on a light floor
    assert 0.0005 < dark < 0.2, dark
    assert pixels.std() > 10


def test_a_minute_of_sound_runs_dry_only_where_its_stream_stalled_while_the_view_keeps_up(page):
    page.locator(".workbench-sound-start").click()  # a real click: the gesture the autoplay rule wants
    page.wait_for_function("window.__workbench_sounds[0].playing === true", timeout=20_000)
    page.wait_for_timeout(1000)  # the first second of sound, measured
    first_second = sound_stats(page)
    heap_start = page.evaluate("performance.memory.usedJSHeapSize")
    view_start, started = view_stats(page), time.monotonic()
    page.wait_for_timeout(59_000)  # the minute measured
    view_end, seconds = view_stats(page), time.monotonic() - started
    # over the whole minute, so that a few slow seconds of a shared machine do not decide it; the frames all
    # arrive, and the view keeps drawing (how many a second a machine draws is benchmarks/browser_rate.py's
    # figure: a 2 GHz Xeon of this project's drew 39 a second here, before and after #35, an EPYC 45 and more)
    drawn, received = view_end["drawn"] - view_start["drawn"], view_end["received"] - view_start["received"]
    assert received >= 48 * seconds, f"{received} frames received in {seconds:.0f} s"
    assert drawn >= 0.4 * received, f"{drawn} distinct frames drawn in {seconds:.0f} s ({received} received)"
    end = sound_stats(page)
    figures = {k: end[k] for k in ("underruns", "stalls", "longestGap", "cushion", "fill", "drained", "dropped", "received")}
    assert end["state"] == "running" and end["sampleRate"] >= 44_100
    # the buffer runs dry only where the stream stopped for longer than its cushion (a wait between chunks
    # that a shared machine's stall can make: 129-195 ms were the longest of five quiet minutes here, against
    # a cushion of 200; a busy CI machine had 4 such waits of its 750 chunks, the longest 223 ms, a full run
    # here 13 of 739, the longest 355 ms, both without an underrun), and the stream itself keeps time: such
    # waits are rare, at most one chunk in twenty (a stream that sent its chunks in bursts would stall at each)
    stalls = end["stalls"] - first_second["stalls"]
    assert end["underruns"] - first_second["underruns"] <= stalls, figures
    assert stalls <= 0.05 * (end["received"] - first_second["received"]), figures
    assert end["lost"] == 0, figures  # every chunk's sequence number arrived
    assert end["played"] > 55.0, end
    assert end["fill"] <= 0.5, figures  # the jitter buffer stays bounded
    assert end["longestGap"] >= 75, figures  # the longest wait between chunks is at least their mean, 80 ms
    growth = (page.evaluate("performance.memory.usedJSHeapSize") - heap_start) / 2**20
    assert growth < 40, f"JS heap grew {growth:.1f} MB in a minute"


def lowest_fill(page, seconds=1.0) -> dict:
    """The sound's stats with ``fill`` the least queued over ``seconds`` (every 50 ms): the latency's floor,
    under the sawtooth of a chunk arriving every 80 ms."""
    looks = []
    for _ in range(int(seconds / 0.05)):
        looks.append(sound_stats(page))
        page.wait_for_timeout(50)
    return {**looks[-1], "fill": min(s["fill"] for s in looks)}


def device_pace(before: dict, after: dict) -> float:
    """How much sound the page's audio device asked for between two looks at the sound's stats, per second
    of the page's clock: 1 where it keeps time; less where it skipped render quanta that came late (what
    Chromium's headless device does when a busy machine holds its thread: "the next nearest ontime
    interval"), time in which the buffer plays nothing and the stream piles up."""
    return (after["rendered"] - before["rendered"]) / ((after["reportedAt"] - before["reportedAt"]) / 1000)


def test_after_the_kernel_stalls_the_sound_drains_back_to_its_cushion(page):
    """The kernel stopped for 0.4 s (SIGSTOP, as a busy laptop can hold it): the sound runs dry, the kernel
    catches up and sends what it owes at once, the latency's floor rises, and the jitter buffer plays that
    backlog away (1.5 % faster; or skips ahead, where it came to two slacks) until the floor is back within
    80 ms of its cushion, in under 25 s.

    Played away against the page's audio device: where that device itself loses time (it skipped more than
    half a percent of its render quanta while the test waited: a busy machine's headless Chromium), the
    stream piles up faster than 1.5 % plays it away, and the test says so and stops; the buffer's drain
    is then proven on a clock of its own (`test_the_jitter_buffer_on_a_clock_of_its_own`)."""
    import signal

    import psutil

    def at_cushion():
        return (lambda s: s["playing"] and s["fill"] <= s["cushion"] + 0.08 and s)(lowest_fill(page))

    def until_at_cushion(what):
        start = sound_stats(page)
        try:
            return until(page, at_cushion, timeout=25, what=what)
        except AssertionError:
            end = sound_stats(page)
            if (pace := device_pace(start, end)) < 0.995:
                pytest.skip(f"the page's audio device kept {pace:.3f} of real time while the test waited for {what}")
            raise AssertionError(f"{what}: not in 25 s, the audio device keeping {pace:.4f} of real time; {end}") from None

    assert sound_stats(page)["playing"], "the minute of sound before this test left it playing"
    (kernel,) = [p for p in psutil.Process().children(recursive=True) if "ipykernel" in " ".join(p.cmdline())]
    # from a floor at its cushion: a stall of the minute before can have left a backlog still draining
    before = until_at_cushion("the sound's floor within 80 ms of its cushion, before")
    kernel.send_signal(signal.SIGSTOP)
    time.sleep(0.4)
    kernel.send_signal(signal.SIGCONT)
    # a backlog: the floor risen, or (a backlog of two slacks and more) skipped ahead at once
    backlog = until(
        page,
        lambda: (lambda s: (s["fill"] > before["fill"] + 0.06 or s["skipped"] > before["skipped"]) and s)(lowest_fill(page)),
        timeout=10,
        what=f"a backlog: the floor above {before['fill'] + 0.06:.3f} s, or a skip ahead",
    )
    drained = until_at_cushion("the sound's floor back within 80 ms of its cushion")
    # played away or skipped ahead, not dropped at the buffer's bound
    assert drained["drained"] > before["drained"] or drained["skipped"] > before["skipped"], (backlog, drained)


def test_the_jitter_buffer_on_a_clock_of_its_own(page):
    """The page's jitter buffer (the worklet's own code, run in the page) fed and played by a simulated
    clock (tests/jitter_clock.js), a 440 Hz tone through it, and no click in any scene (no step between two
    samples played on more than the drain's 1.5 % above the tone's own):
    - a kernel stall of 0.4 s runs it dry once, and the backlog plays away to within 80 ms of the cushion
      in under 10 s, nothing thrown away; one of 0.7 s is skipped ahead within a second;
    - a device clock 0.3 % fast never runs it dry in a minute (the buffer plays that much slower);
    - a device that skips 4 % of its render quanta keeps the latency near its cushion (skipping ahead, the
      median floor within a slack of the cushion), where it used to sit at its bound of 0.5 s."""
    import re
    from pathlib import Path

    root = Path(__file__).parents[1]
    source = re.search(r"const WORKLET = `(.*?)`;", (root / "js" / "audio.js").read_text(), re.S).group(1)
    clock = (root / "tests" / "jitter_clock.js").read_text()
    slack = float(re.search(r"const SLACK_S = ([\d.]+)", source).group(1))

    def scene(seconds, pace=1.0, stall_at=0.0, stall_s=0.0):
        r = page.evaluate(clock, [source, {"seconds": seconds, "pace": pace, "stallAt": stall_at, "stallS": stall_s}])
        assert r["jump"] <= 1.02, r
        return r

    stall = scene(40, stall_at=10, stall_s=0.4)
    after = stall["floors"][11:]  # the seconds from the one after the stall
    assert stall["underruns"] == 1 and stall["dropped"] == stall["skipped"] == 0, stall
    assert after[0] > stall["cushion"] + 0.06, stall  # the backlog
    back = next(i for i, floor in enumerate(after) if floor <= stall["cushion"] + 0.08)
    assert back < 10 and stall["drained"] > 0.05, (back, stall)
    long = scene(20, stall_at=10, stall_s=0.7)
    assert long["skipped"] > 0.1 and long["floors"][11] <= long["cushion"] + 0.08, long
    fast = scene(60, pace=1.003)
    assert fast["underruns"] == 0 and fast["stretched"] > 0.05, fast
    slow = scene(40, pace=0.96)
    floors = sorted(slow["floors"][1:])
    assert slow["underruns"] == 0 and slow["dropped"] == 0 and slow["skipped"] > 0, slow
    assert floors[-1] <= slow["cushion"] + 2 * slack and floors[len(floors) // 2] <= slow["cushion"] + slack, slow


def test_the_views_jitter_buffer_holds_its_cushion_and_finds_it_again_after_a_stall(page):
    """The frame of the last second that came latest waits between half the view's delay and the delay
    before its turn (held there by playing 5 % faster or slower): so the dancer answers no later than it
    must, and hardly a frame comes after its turn. After the kernel stops for 0.4 s (its frames then come
    late, and then all at once) the cushion is back in that band within 10 s."""
    import signal

    import psutil

    from workbench.widgets import DancerView

    delay = DancerView.delay_ms.default_value

    def cushions(n=6):
        values = []
        for _ in range(n):
            page.wait_for_timeout(250)
            values.append(page.evaluate("window.__workbench_views[0].cushion"))
        return values

    def held(values):  # a late burst now and then sets the cushion back for its second: 5 of 6 looks
        return sum(delay / 2 - 15 <= c <= delay + 15 for c in values) >= 5

    until(page, lambda: held(cushions()), timeout=10, what=f"the view's cushion within {delay / 2:.0f}-{delay:.0f} ms")
    late = "[window.__workbench_views[0].late, window.__workbench_views[0].received]"
    before = page.evaluate(late)
    page.wait_for_timeout(4000)
    after = page.evaluate(late)
    came, received = after[0] - before[0], after[1] - before[1]
    assert received > 100 and came <= 0.05 * received, f"{came} of {received} frames came after their turn"
    (kernel,) = [p for p in psutil.Process().children(recursive=True) if "ipykernel" in " ".join(p.cmdline())]
    kernel.send_signal(signal.SIGSTOP)
    time.sleep(0.4)
    kernel.send_signal(signal.SIGCONT)
    until(page, lambda: held(cushions()), timeout=10, what=f"the view's cushion back within {delay / 2:.0f}-{delay:.0f} ms")


def elbow_direction(page, seconds=4.5):
    """The mean direction from the right shoulder (point 3) to the right elbow (point 4), as drawn, over
    three loops of the playhead through dance_a (1.5 s each), so that the dance itself averages out."""
    directions = []
    for _ in range(int(seconds * 10)):
        p = np.asarray(view_stats(page)["pose"]).reshape(-1, 3)
        d = p[4] - p[3]
        directions.append(d / np.linalg.norm(d))
        page.wait_for_timeout(100)  # ten samples a second
    mean = np.mean(directions, axis=0)
    return mean / np.linalg.norm(mean)


def test_moving_a_slider_changes_the_pose_drawn(page):
    page.get_by_text("hold this joint").click()
    page.wait_for_function("window.__workbench_views[0].held >= 0", timeout=10_000)  # the view draws the joint held
    before = elbow_direction(page)
    slider = page.locator(".widget-hslider", has=page.locator(".widget-label", has_text="turn Z °"))
    track, handle = slider.locator(".noUi-target").bounding_box(), slider.locator(".noUi-handle").bounding_box()
    page.mouse.move(handle["x"] + handle["width"] / 2, handle["y"] + handle["height"] / 2)
    page.mouse.down()
    page.mouse.move(track["x"] + track["width"] / 6, handle["y"] + handle["height"] / 2, steps=10)  # to −120°
    page.mouse.up()
    readout = slider.locator(".widget-readout").inner_text().replace("\u2212", "-")  # a typographic minus
    assert -135 <= float(readout) <= -105, readout
    turned = 0.0
    for _ in range(5):  # the held orientation reaches the dancer within a few steps; each look averages 3 s
        turned = np.degrees(np.arccos(np.clip(before @ elbow_direction(page), -1, 1)))
        if turned > 30:
            break
    assert turned > 30, f"the upper arm turned only {turned:.1f}° on average"


def test_the_page_logged_no_errors_of_ours(page):
    assert page.problems == []


def test_the_page_asks_nothing_of_another_host(page):
    """Everything the page loads comes from this computer (Voila's lab template fetched FontAwesome from a CDN)."""
    assert page.away == []


@pytest.mark.parametrize("width", [700, 1000, 1400, 1920])
def test_the_view_and_the_panels_never_overlap(page, width):
    from page_checks import canvas_aspect, layout_problems, until

    page.set_viewport_size({"width": width, "height": 1080 if width >= 1920 else 800})
    until(page, lambda: layout_problems(page) == [] and abs(canvas_aspect(page) - 4 / 3) < 0.02, timeout=5)
    assert layout_problems(page) == []
    assert abs(canvas_aspect(page) - 4 / 3) < 0.02  # the view keeps its aspect at every width
    page.set_viewport_size({"width": 1400, "height": 900})


@pytest.mark.parametrize("size", [(700, 800), (1000, 700), (1400, 1000)])
def test_the_dancer_stays_in_sight_while_a_panel_far_down_is_used(page, size):
    """The own-dancer panel's Train, the lowest control on the page, brought into view as a person scrolls to
    it: the panel column scrolls on its own (and the view sticks beside it; where the column wraps under the
    view, a narrow window, it is half a window tall), so at least half the view stays on screen."""
    from page_checks import train_reached_with_the_dancer_in_sight

    page.set_viewport_size({"width": size[0], "height": size[1]})
    train_reached_with_the_dancer_in_sight(page, size)
    page.get_by_text("hold a joint (orientation control)").click()  # the page as it was
    page.evaluate("window.scrollTo(0, 0)")
    page.set_viewport_size({"width": 1400, "height": 900})


def test_the_page_speaks_plain_words(page):
    assert page.title() == "Puppeteering workbench"
    assert page.locator("h2", has_text="Puppeteering workbench").is_visible()
    assert page.get_by_text("What to try").is_visible()
    assert page.locator("a", has_text="teaching notebooks").count() == 1
    assert page.locator('[title="null"]').evaluate_all("els => els.map(e => e.outerHTML.slice(0, 200))") == []
    page.get_by_text("hold a joint (orientation control)").click() if not page.get_by_text(
        "passes through the model (enc)"
    ).is_visible() else None
    assert page.get_by_text("passes through the model (enc)").is_visible()
    options = page.locator(".widget-dropdown select").first.locator("option").all_inner_texts()
    assert len(options) == len(set(options)) and not any("(right_shoulder)" in o for o in options), options


EXTREMES = """async () => {
  // every slider to its ends, every toggle button and checkbox pressed twice, every dropdown to its first and
  // last choice, every multiple selection emptied — as a person trying everything would
  const pause = () => new Promise((done) => setTimeout(done, 60));
  const panels = document.querySelector('.workbench-panels');
  let moved = 0;
  for (const title of panels.querySelectorAll('.jp-Collapse-header, .lm-AccordionPanel-title, .p-Collapse-header')) {
    if (/sensor/.test(title.textContent)) continue;  // the sensor panel has its own page test
    if (!title.classList.contains('jp-mod-expanded') && !title.classList.contains('lm-mod-expanded')) title.click();
    await pause();
  }
  for (const handle of panels.querySelectorAll('.noUi-handle')) {
    for (const key of ['End', 'Home', 'End']) {
      handle.focus();
      handle.dispatchEvent(new KeyboardEvent('keydown', {key, bubbles: true}));
      await pause();
    }
    moved++;
  }
  for (const select of panels.querySelectorAll('select')) {
    if (select.multiple) { for (const o of select.options) o.selected = false; }
    else select.selectedIndex = select.options.length - 1;
    select.dispatchEvent(new Event('change', {bubbles: true}));
    await pause();
    moved++;
  }
  for (const box of panels.querySelectorAll('input[type=checkbox]')) {
    box.click(); await pause(); box.click(); await pause();
    moved++;
  }
  for (const button of panels.querySelectorAll('.widget-toggle-button')) {
    if (/connect|Record|record/.test(button.textContent)) continue;
    button.click(); await pause(); button.click(); await pause();  // a pause pressed twice plays on
    moved++;
  }
  return moved;
}"""


def test_no_control_freezes_the_dancer_or_the_sound(page):
    """Every control of every panel at its extremes, every selection emptied: frames keep coming and
    sound keeps flowing (the sound started in the test above)."""
    moved = page.evaluate(EXTREMES)
    assert moved > 20, moved
    page.wait_for_timeout(1500)  # the kernel takes the controls' messages (no one state says all are taken)
    view, sound = view_stats(page), sound_stats(page)
    page.wait_for_timeout(3000)  # three seconds measured
    view2, sound2 = view_stats(page), sound_stats(page)
    # frames keep coming and the view keeps drawing them (the rate a machine draws is benchmarks/browser_rate.py's;
    # a frozen view draws none, and a 2 GHz Xeon's software WebGL drew 27 a second with every control at its extreme)
    assert view2["received"] - view["received"] >= 0.8 * 3 * 50, (view, view2)
    assert view2["drawn"] - view["drawn"] >= 0.3 * (view2["received"] - view["received"]), (view, view2)
    assert sound2["received"] - sound["received"] >= 0.8 * 3 * 50 / 4, (sound, sound2)  # a chunk every 4 frames
    assert sound2["played"] - sound["played"] > 2.0, (sound, sound2)
