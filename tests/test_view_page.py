"""The 3D view in a real browser: `puppeteer app` (Voila) in headless Chromium, driven by Playwright.

One page for the module, the tests in order, as a person would go: the body is drawn with volume
(pixels, against the stick figure), a strike lights its filter, stills of it as the paper's figure 6, a
click on the hand makes it reach, a drag of the red ball moves the engine's target (read back from the kernel within 200 ms), a drag of the
ring turns the held joint, a click moves the hold, the camera presets frame everything, and the stage
mode fills the screen. (The minute-long frame-rate test is in test_browser.py, over the same view.)
"""

import io
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from browser import CHROMIUM, app_server, chromium_page
from page_checks import click_point, drag, hand_to_ball_px, on_page, playhead_speed, until, view_stats

sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
from view_figures import instrument_stills  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.slow]

if not shutil.which(CHROMIUM):
    if os.environ.get("WORKBENCH_REQUIRE_BROWSER"):
        pytest.fail(f"{CHROMIUM} is missing and WORKBENCH_REQUIRE_BROWSER is set", pytrace=False)
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)", allow_module_level=True)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    home = tmp_path_factory.mktemp("view-page")
    with app_server(home) as url, chromium_page(home) as page:
        page.goto(url)
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 50", timeout=120_000)
        yield page


def canvas_pixels(page) -> np.ndarray:
    from PIL import Image

    shot = page.locator(".workbench-view canvas").screenshot()
    return np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"), dtype=int)


def reaching_line(page) -> str:
    return page.evaluate(
        "[...document.querySelectorAll('.workbench-panels .widget-html')]"
        ".map(e => e.textContent).find(t => t.startsWith('reaching now')) || ''"
    )


def test_the_body_has_volume_where_the_stick_figure_has_lines(page):
    from scipy.ndimage import binary_erosion

    def thick_body(pixels):
        r, b = pixels[..., 0], pixels[..., 2]
        body = (b - r > 40) & (r < 120)  # the body's blue, lit or in shade (not the pale ghost, not the grey filters)
        return binary_erosion(body, np.ones((5, 5))).mean()  # only where it is at least 5 px across

    assert thick_body(canvas_pixels(page)) > 0.003
    page.locator(".workbench-simple input").check()
    until(page, lambda: thick_body(canvas_pixels(page)) == 0, what="lines and dots: nothing 5 px across")
    page.locator(".workbench-simple input").uncheck()
    until(page, lambda: thick_body(canvas_pixels(page)) > 0.003, what="the body with volume again")


def test_a_strike_lights_its_filter_and_the_joint_that_struck_glows(page):
    page.wait_for_function("window.__workbench_views[0].strikes > 0 && window.__workbench_views[0].glowing > 0", timeout=20_000)
    for _ in range(20):  # each time the view says a filter is lit, it must show amber (a lit filter fades in its T60)
        page.wait_for_function("window.__workbench_views[0].lit > 0", timeout=20_000)
        pixels = canvas_pixels(page)
        r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
        amber = (r > 200) & (g > 100) & (g < 200) & (b < 90)  # a lit filter (the quiet ones are pale grey)
        if amber.sum() >= 20:
            break
        page.wait_for_timeout(250)
    assert amber.sum() >= 20, amber.sum()


def test_figure_6_is_successive_stills_of_the_dancer_among_its_lit_filters(page, tmp_path):
    from PIL import Image

    lit = instrument_stills(page, tmp_path / "stills.png", count=6, interval_ms=400)
    assert len(lit) == 6 and sum(lit) > 0, lit
    picture = np.asarray(Image.open(tmp_path / "stills.png").convert("L"), dtype=int)
    stills = [c for row in np.array_split(picture, 2, axis=0) for c in np.array_split(row, 3, axis=1)]  # two rows of three
    views = [still[len(still) // 5 :] for still in stills]  # below each title: the view itself
    assert all(np.abs(a - b).mean() > 0.5 for a, b in zip(views, views[1:]))  # the dancer moved between them


def test_clicking_a_joint_with_nothing_held_makes_it_reach(page, dance_a):
    hand = dance_a.skeleton.index("right_hand")
    playhead_speed(page, 0)  # the dancer stays in place, so that a click lands where it is aimed
    assert "right hand" not in reaching_line(page)
    click_point(page, hand)
    page.wait_for_function(
        f"(window.__workbench_views[0].targets || []).some((v, i) => i % 4 == 0 && v == {hand})", timeout=20_000
    )
    assert "right hand" in reaching_line(page)  # the panel shows what the engine does


def test_dragging_the_red_ball_moves_the_reach_target_within_200_ms(page, dance_a):
    hand = dance_a.skeleton.index("right_hand")
    page.wait_for_function("window.__workbench_views[0].screen.targets.length > 0")
    page.evaluate("""() => {
      const line = [...document.querySelectorAll('.workbench-panels .widget-html')].find(e => e.textContent.startsWith('reaching now'));
      window.__reach_changed = null;
      new MutationObserver(() => { window.__reach_changed = window.__reach_changed || performance.now(); })
        .observe(line, {subtree: true, childList: true, characterData: true});
    }""")
    before, (start,) = reaching_line(page), np.reshape(view_stats(page)["targets"], (-1, 4))
    _, x, y = view_stats(page)["screen"]["targets"][0]
    x, y = on_page(page, (x, y))
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 4, y - 3)  # the first move sends the first target
    page.wait_for_function("window.__reach_changed !== null", timeout=5_000)
    latency = page.evaluate("window.__reach_changed - window.__workbench_views[0].firstSend")
    assert 0 < latency < 200, f"the kernel's reach line changed {latency:.0f} ms after the drag sent its target"
    page.mouse.move(x + 80, y - 60, steps=12)
    page.mouse.up()
    assert reaching_line(page) != before

    def moved():  # the engine's target, as the kernel sends it, away from where the drag began and no longer moving
        ((point, *target),) = np.reshape(last_target(page)["targetsReceived"], (-1, 4))
        return np.linalg.norm(np.subtract(target, start[1:])) > 10 and (point, target)

    point, target = until(page, moved, what="the engine's target to follow the drag")
    assert point == hand
    page.wait_for_timeout(500)  # the panel has shown the target, and its z slider's page sent back its snap of it
    ((_, *settled),) = np.reshape(last_target(page)["targetsReceived"], (-1, 4))
    assert abs(settled[2] - round(settled[2])) > 1e-4, f"the engine's target came back rounded by the panel: {settled}"
    said = f"({target[0]:.0f}, {target[1]:.0f}, {target[2]:.0f})"
    until(page, lambda: said in reaching_line(page).replace("\u2212", "-"), what=f"the reach line to say {said}")
    until(  # the ball is drawn where the engine has it
        page,
        lambda: (lambda s: np.allclose(s["targets"], s["targetsReceived"], atol=0.01))(view_stats(page)),
        what="the ball drawn at the engine's target",
    )


def test_a_finger_drags_the_red_ball_as_the_mouse_does(page):
    """A tablet: the same drag by touch (Chromium's touch input, which reaches the view as pointer events)."""
    before = np.reshape(view_stats(page)["targetsReceived"], (-1, 4))[0, 1:]
    _, x, y = view_stats(page)["screen"]["targets"][0]
    x, y = on_page(page, (x, y))
    cdp = page.context.new_cdp_session(page)

    def touch(kind, points=()):
        cdp.send("Input.dispatchTouchEvent", {"type": kind, "touchPoints": [{"x": px, "y": py} for px, py in points]})

    touch("touchStart", [(x, y)])
    for k in range(1, 13):
        touch("touchMove", [(x - 6 * k, y + 4 * k)])
        page.wait_for_timeout(30)
    touch("touchEnd")
    until(
        page,
        lambda: np.linalg.norm(np.reshape(view_stats(page)["targetsReceived"], (-1, 4))[0, 1:] - before) > 10,
        what="the engine's target to follow the finger",
    )


def reach_for_where_it_is(page, point: int) -> None:
    """Let the reach go (the panel's tick) and click ``point`` again: its ball is then where it is drawn now
    (earlier drags can have left the ball where the dancer, held elsewhere, cannot get)."""
    page.get_by_text("reach for a target (position control)").click()
    page.locator(".workbench-panels .widget-checkbox", has_text="reach for a target").locator("input").uncheck()
    until(page, lambda: len(view_stats(page)["targetsReceived"]) == 0, what="the reach let go")
    page.get_by_text("hold a joint (orientation control)").click()  # the panel open as the page opened
    click_point(page, point)
    until(
        page,
        lambda: (lambda s: list(s["targetsReceived"][:1]) == [point] and len(s["screen"]["targets"]) == 1)(view_stats(page)),
        what="the reach taken again, its ball drawn",
    )


def test_a_drag_begun_near_the_ball_moves_only_the_ball_at_its_depth_and_the_hand_gets_there(page, dance_a):
    """A press 25 px from the ball takes hold of it (the camera does not turn), the ball moves on the plane
    facing the camera through it (its depth kept within 5 cm), it stays where the right hand was recorded,
    and the hand is drawn within 30 px of it within 2 s (the grip). The spot is one the arm reaches from
    where the dancer is: the recorded places are relative to the root, and a body the model has lying back
    (the held playhead can stop anywhere in the dance) cannot raise a hand to where a standing one did, so
    where none is in reach the playhead is held again a little further on."""
    hand = dance_a.skeleton.index("right_hand")
    page.wait_for_function("window.__workbench_views[0].region && window.__workbench_views[0].region.count > 0", timeout=20_000)

    def look():  # the ball, the camera and the spots the drag may aim at, for the body as it is drawn now
        s = view_stats(page)
        camera, (_, x, y) = s["camera"], s["screen"]["targets"][0]
        ((_, *before),) = np.reshape(s["targetsReceived"], (-1, 4))
        depth = lambda target: float(np.dot(np.subtract(target, camera["position"]), camera["direction"]))  # noqa: E731
        # toward the spot nearest the ball, 8 cm from it or more and on the canvas, at the ball's depth and within 10 cm
        # of a recorded place of the hand (the view's dots; #36's "inside the reach"): each dot's line of sight met at the
        # ball's depth
        assert s["region"]["point"] == hand
        recorded = np.reshape(s["region"]["points"], (-1, 3))
        eye = np.asarray(camera["position"])
        spots = eye + (recorded - eye) * (depth(before) / np.array([depth(p) for p in recorded]))[:, None]
        off = np.linalg.norm(spots[:, None] - recorded[None], axis=-1).min(axis=1)
        screen = np.array(page.evaluate("(ps) => ps.map((p) => window.__workbench_views[0].project(p))", recorded.tolist()))
        box = page.locator(".workbench-view canvas").bounding_box()
        away = np.linalg.norm(spots - before, axis=1)
        pose = np.reshape(s["pose"], (-1, 3))
        shoulder, elbow = (pose[dance_a.skeleton.index(j)] for j in ("right_shoulder", "right_elbow"))
        arm = np.linalg.norm(elbow - shoulder) + np.linalg.norm(pose[hand] - elbow)
        usable = (
            (away >= 8)
            & (off < 10)
            & (np.linalg.norm(spots - shoulder, axis=1) < 0.9 * arm)
            & (screen[:, 0] > 20)
            & (screen[:, 0] < box["width"] - 20)
            & (screen[:, 1] > 20)
            & (screen[:, 1] < box["height"] - 20)
        )
        return camera, x, y, before, depth, screen, away, arm, off, usable

    camera, x, y, before, depth, screen, away, arm, off, usable = look()
    for _ in range(8):  # where the body or the ball left no such spot in reach, hold the dancer elsewhere, the ball at its hand
        if usable.any():
            break
        playhead_speed(page, 1)
        page.wait_for_timeout(700)  # a stretch of the dance, then held again
        playhead_speed(page, 0)
        reach_for_where_it_is(page, hand)
        camera, x, y, before, depth, screen, away, arm, off, usable = look()
    assert usable.any(), f"no recorded place of the hand at the ball's depth in sight and in reach ({off.min():.1f} cm off)"
    k = np.where(usable, away, np.inf).argmin()
    goal = screen[k]
    start = on_page(page, (x + 20, y + 15))  # 25 px off the ball's centre
    drag(page, start, (start[0] + goal[0] - x, start[1] + goal[1] - y))

    def received():  # the engine's target, back from the kernel, moved by the drag (and the view's stats with it)
        s = last_target(page)
        ((point, *after),) = np.reshape(s["targetsReceived"], (-1, 4))
        return np.linalg.norm(np.subtract(after, before)) > 5 and (s, point, after)

    s, point, after = until(page, received, what="the engine's target to follow the drag")
    assert s["camera"] == camera, "the drag turned the camera"
    assert point == hand
    assert abs(depth(after) - depth(before)) < 5, (depth(before), depth(after))
    assert s["outside"] is not None and s["outside"] < 15, f"the target left where the hand was recorded: {s['outside']:.1f} cm"
    gap = hand_to_ball_px(hand)
    try:
        page.wait_for_function(f"{gap} < 30", timeout=2_000)
    except Exception:
        shoulder = np.reshape(view_stats(page)["pose"], (-1, 3))[dance_a.skeleton.index("right_shoulder")]
        pytest.fail(
            f"the hand was drawn {page.evaluate(gap):.0f} px from the ball 2 s after the drag "
            f"(target {np.round(after, 1)}, {np.linalg.norm(after - shoulder):.1f} cm from the shoulder, the arm {arm:.1f} cm)"
        )


def test_with_shift_a_drag_moves_the_ball_nearer_or_farther_where_it_is_on_the_screen(page):
    s = view_stats(page)
    camera, (_, x, y) = s["camera"], s["screen"]["targets"][0]
    ((_, *before),) = np.reshape(s["targetsReceived"], (-1, 4))
    start = on_page(page, (x, y))
    page.keyboard.down("Shift")
    drag(page, start, (start[0], start[1] - 40))  # up: farther
    page.keyboard.up("Shift")

    def farther():  # how much farther from the camera the engine's target is than before the drag
        s = last_target(page)
        ((_, *after),) = np.reshape(s["targetsReceived"], (-1, 4))
        away = np.linalg.norm(np.subtract(after, camera["position"])) - np.linalg.norm(np.subtract(before, camera["position"]))
        return away > 5 and s

    s = until(page, farther, what="the target to go farther from the camera")
    _, x2, y2 = s["screen"]["targets"][0]
    assert np.hypot(x2 - x, y2 - y) < 3  # the ball stayed under the pointer's start


def last_target(page) -> dict:
    """The view's stats once the target the kernel sends back has stopped changing (a drag's last move
    arrives after the ones before it): two looks 150 ms apart that agree (the last look after 6 s)."""
    s = view_stats(page)
    for _ in range(40):
        page.wait_for_timeout(150)
        again = view_stats(page)
        if again["targetsReceived"] == s["targetsReceived"]:
            break
        s = again
    return again


def test_the_ball_says_under_the_pointer_how_to_move_it_in_depth(page):
    _, x, y = view_stats(page)["screen"]["targets"][0]
    page.mouse.move(*on_page(page, (x + 10, y)))
    hint = until(page, lambda: page.locator(".workbench-view-hint").inner_text(), what="the hint under the pointer")
    assert "drag the red ball" in hint and "shift" in hint
    assert page.evaluate("getComputedStyle(document.querySelector('.workbench-view canvas')).cursor") == "grab"


def slider_angles(page):
    sliders = page.locator(".widget-hslider", has=page.locator(".widget-label", has_text="turn"))
    return [float(t.replace("\u2212", "-")) for t in sliders.locator(".widget-readout").all_inner_texts()]


def test_dragging_the_ring_turns_the_held_joint(page, dance_a):
    """The ring's drag sets the held orientation, and the upper arm comes to point where it was dragged,
    however long a busy machine takes to show it. (The orientation's arithmetic is checked exactly in
    test_widgets.py; here, the page's path. The model holds an orientation to some degrees and its
    answer turns the chest, more the farther the arm is turned: seen here 7° to 22° off after a drag of
    60° to 80°. So: the arm goes more than half the way, within 10 s.)"""
    shoulder = dance_a.skeleton.index("right_shoulder")
    playhead_speed(page, 0)  # the dancer stays in place: only the answer to the held arm moves the chest
    page.get_by_text("reach for a target (position control)").click()  # let the hand go: its reach turns the chest
    page.get_by_text("reach for a target", exact=True).click()
    page.wait_for_function("window.__workbench_views[0].targets.length === 0", timeout=10_000)
    page.get_by_text("hold a joint (orientation control)").click()
    page.get_by_text("hold this joint").click()
    page.wait_for_function(
        f"window.__workbench_views[0].held === {shoulder} && window.__workbench_views[0].screen.ring", timeout=10_000
    )
    assert slider_angles(page) == [0, 0, 0]
    angle = lambda a, b: np.degrees(np.arccos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))  # noqa: E731

    def settled():  # the arm still where it is held: its bone turns less than a degree in 0.2 s
        before = view_stats(page)["boxDirection"]
        page.wait_for_timeout(200)
        now = view_stats(page)["boxDirection"]
        return angle(before, now) < 1 and list(now)

    pointed = np.asarray(until(page, settled, what="the held arm to settle"))
    x, y = on_page(page, view_stats(page)["screen"]["ring"])
    drag(page, (x, y), (x - 40, y - 50))
    aimed = np.asarray(page.evaluate("window.__workbench_views[0].aim"))
    turned = angle(pointed, aimed)
    assert turned > 30, "the drag turns the arm by a good deal"
    nearest = 180.0
    for _ in range(40):  # the model takes a few steps to show the set orientation
        page.wait_for_timeout(250)
        s = view_stats(page)
        nearest = min(nearest, angle(s["boxDirection"], aimed))
        if nearest < 0.5 * turned:
            break
    assert max(abs(a) for a in slider_angles(page)) > 10, slider_angles(page)  # the sliders show the held orientation
    assert nearest < 0.5 * turned, (
        f"the upper arm came no nearer than {nearest:.0f}° to where it was dragged (it pointed {turned:.0f}° away)"
    )
    assert s["trail"] > 10  # the trail of the held bone's end


def test_clicking_a_joint_while_one_is_held_moves_the_hold(page, dance_a):
    elbow = dance_a.skeleton.index("left_elbow")
    click_point(page, elbow)
    page.wait_for_function(f"window.__workbench_views[0].held === {elbow}", timeout=10_000)
    chosen = page.evaluate(
        "[...document.querySelectorAll('.workbench-panels select')].map(s => s.selectedOptions[0]?.textContent)"
    )
    assert "left elbow" in [c.replace("\xa0", " ") for c in chosen], chosen


@pytest.mark.parametrize("preset", ["front", "side", "top", "orbit", "reset"])
def test_every_camera_preset_frames_the_dancer_ghost_filters_and_targets(page, preset):
    page.locator(f".workbench-camera-{preset}").click()
    mode = "home" if preset == "reset" else preset
    s = until(page, lambda: (lambda s: s["mode"] == mode and s)(view_stats(page)), what=f"the camera's {mode} mode")
    assert s["inView"]


def test_the_stage_mode_fills_the_screen(page):
    from page_checks import canvas_aspect, layout_problems

    page.locator(".workbench-stage-button").click()
    page.wait_for_function(
        "document.fullscreenElement && document.fullscreenElement.classList.contains('workbench-stage')", timeout=5_000
    )
    screen = page.evaluate("({width: window.innerWidth, height: window.innerHeight})")

    def filled():
        box = page.locator(".workbench-view canvas").bounding_box()
        return box["width"] >= 0.95 * screen["width"] - 20 and box["height"] >= 0.7 * screen["height"]

    until(page, filled, what="the view to fill the screen")
    assert page.locator(".workbench-stage-strip").get_by_text("hold").is_visible()  # the main controls in a strip
    assert page.locator(".workbench-sound-start, .workbench-sound-stop").first.is_visible()
    page.locator(".workbench-stage-button").click()  # "leave stage"
    page.wait_for_function("document.fullscreenElement === null", timeout=5_000)
    until(page, lambda: not page.locator(".workbench-stage-strip").is_visible(), what="the strip to go")
    until(page, lambda: abs(canvas_aspect(page) - 4 / 3) < 0.02, what="the view's own shape again")
    assert layout_problems(page) == []


def test_the_page_logged_no_errors_of_ours(page):
    assert page.problems == []
