"""What a person would check and do on a workbench page, as functions over a Playwright page."""

from __future__ import annotations

import time

#: JavaScript: the 3D view's canvas is on top at every point of a grid over its drawn box (nothing lies
#: over it), and nothing around or in the workbench scrolls sideways. Returns a list of what is wrong.
LAYOUT_PROBLEMS = """() => {
  const problems = [];
  const canvas = document.querySelector('.workbench-view canvas');
  if (!canvas) return ['no canvas'];
  canvas.scrollIntoView({block: 'nearest', inline: 'nearest'});
  const r = canvas.getBoundingClientRect();
  if (r.width < 100 || r.height < 75) problems.push(`canvas only ${r.width} x ${r.height}`);
  const top = Math.max(r.top, 0), bottom = Math.min(r.bottom, window.innerHeight);
  const left = Math.max(r.left, 0), right = Math.min(r.right, window.innerWidth);
  if (right - left < r.width - 1) problems.push(`canvas ${r.left}..${r.right} does not fit the window's ${window.innerWidth} px`);
  for (let i = 1; i < 10; i++) for (let j = 1; j < 10; j++) {
    const x = left + (right - left) * i / 10, y = top + (bottom - top) * j / 10;
    const hit = document.elementFromPoint(x, y);
    if (hit !== canvas) problems.push(`(${x.toFixed(0)}, ${y.toFixed(0)}) is covered by ${hit ? hit.tagName + '.' + hit.className : 'nothing'}`);
  }
  // the view's ancestors (a sideways scroll bar under the workbench) and everything in the workbench;
  // not the notebook's own code editors, whose long lines scroll as they should
  const ancestors = [];
  for (let el = canvas.parentElement; el; el = el.parentElement) ancestors.push(el);
  const bench = canvas.closest('.workbench') || canvas.closest('.jp-OutputArea-output') || document.body;
  for (const el of new Set([document.scrollingElement, ...ancestors, ...bench.querySelectorAll('*')])) {
    const style = getComputedStyle(el);
    const scrolls = el === document.scrollingElement || ['auto', 'scroll'].includes(style.overflowX);
    if (scrolls && el.scrollWidth > el.clientWidth + 1 && el.clientWidth > 0)
      problems.push(`${el.tagName}.${el.className} scrolls sideways (${el.scrollWidth} > ${el.clientWidth})`);
  }
  return problems.slice(0, 12);
}"""


def until(page, check, timeout: float = 10.0, what: str = ""):
    """Wait until ``check()`` returns a true value, looking every 50 ms, and return it: a wait on the
    condition itself rather than a fixed time (quick where the page is quick, patient where it is slow).
    After ``timeout`` seconds the last value is said in the failure, with ``what`` was awaited."""
    end = time.monotonic() + timeout
    while True:
        value = check()
        if value or time.monotonic() > end:
            break
        page.wait_for_timeout(50)
    assert value, f"waited {timeout:g} s for {what or 'a condition'}: {value!r}"
    return value


def layout_problems(page) -> list[str]:
    return page.evaluate(LAYOUT_PROBLEMS)


def train_reached_with_the_dancer_in_sight(page, size) -> None:
    """The own-dancer panel's Train, the lowest control on the page, brought into view as a person scrolls to
    it (the nearest scrolling box first: the panel column, then the page or the notebook, each no further
    than it must): it is on screen, and so is at least half the view."""
    title = page.locator(".workbench-panels").first.get_by_text("your own dancer", exact=True)
    # each scrolling box only as far as it must go to show the title, then Train, as a wheel goes (Playwright
    # would centre them, scrolling the page further than a person does)
    nearest = "(element) => element.scrollIntoView({block: 'nearest', inline: 'nearest'})"
    title.evaluate(nearest)
    title.click()
    page.locator(".workbench-own-train").first.wait_for()
    page.locator(".workbench-own-train").first.evaluate(nearest)
    page.wait_for_timeout(300)  # the scroll settles
    train = page.locator(".workbench-own-train").first.bounding_box()
    view = page.locator(".workbench-view canvas").first.bounding_box()
    assert 0 <= train["y"] and train["y"] + train["height"] <= size[1], train
    shown = min(view["y"] + view["height"], size[1]) - max(view["y"], 0)
    assert shown >= 0.5 * view["height"], (view, size)


def hand_to_ball_px(point: int) -> str:
    """JavaScript: how far (CSS pixels) the view drew ``point`` from the first red ball, in its last frame
    (Infinity while no ball is drawn)."""
    return f"""(() => {{ const s = window.__workbench_views[0], ball = s.screen && s.screen.targets[0];
               if (!ball) return Infinity;
               const [px, py] = s.screen.points[{point}], [, tx, ty] = ball; return Math.hypot(px - tx, py - ty); }})()"""


def canvas_aspect(page) -> float:
    box = page.locator(".workbench-view canvas").first.bounding_box()
    return box["width"] / box["height"]


def view_stats(page, i: int = 0) -> dict:
    """What the view drew last (`window.__workbench_views[i]`, see js/view.js), the pose as a list."""
    return page.evaluate(
        f"(() => {{ const s = window.__workbench_views[{i}]; return {{...s, pose: Array.from(s.pose), project: null}}; }})()"
    )


def on_page(page, xy) -> tuple[float, float]:
    """A point of the view's canvas (CSS pixels, as the view's stats give them) in page coordinates."""
    box = page.locator(".workbench-view canvas").bounding_box()
    return box["x"] + xy[0], box["y"] + xy[1]


def click_point(page, point: int, tries: int = 4) -> None:
    """Click where the view draws ``point`` now (again if the dancer moved, or the page's layout did, and the
    view picked another or none: the view's last pick is cleared first, so that only this click's counts)."""
    for _ in range(tries):
        page.evaluate("window.__workbench_views[0].selected = null")
        page.mouse.click(*on_page(page, view_stats(page)["screen"]["points"][point]))
        try:
            until(page, lambda: view_stats(page).get("selected") == point, timeout=0.5)
            return
        except AssertionError:
            pass
    raise AssertionError(f"the view never picked point {point}: {view_stats(page).get('selected')}")


def drag(page, start, end, steps: int = 12) -> None:
    """A mouse drag from ``start`` to ``end`` (page coordinates) in ``steps`` moves."""
    page.mouse.move(*start)
    page.mouse.down()
    page.mouse.move(*end, steps=steps)
    page.mouse.up()


def playhead_speed(page, speed: int) -> None:
    """Set the playhead panel's speed (frames per step) with the keyboard, as a person would; 0 holds the
    dancer in place (breathing through the model), so that a click lands on the joint it was aimed at
    although a round trip to the page takes a while."""
    page.get_by_text("the recording (playhead)").click()
    slider = page.locator(".widget-hslider", has=page.locator(".widget-label", has_text="speed (frames/step)"))
    slider.locator(".noUi-handle").focus()
    now = int(slider.locator(".widget-readout").inner_text().replace("\u2212", "-"))
    for _ in range(abs(now - speed)):
        page.keyboard.press("ArrowLeft" if now > speed else "ArrowRight")
    assert slider.locator(".widget-readout").inner_text().replace("\u2212", "-") == str(speed)
    page.get_by_text("hold a joint (orientation control)").click()  # the panel open as the page opened
    page.wait_for_timeout(1000)  # the kernel's next steps take the speed: nothing on the page says when
