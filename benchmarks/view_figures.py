"""Screenshots of the 3D view for the README and docs/figures, from a real `puppeteer app` page.

    python benchmarks/view_figures.py [--out docs/figures]

Opens the page in headless Chromium (Debian's /usr/bin/chromium, driven by Playwright) at 1400 × 900 and
writes: view.png, the page as a person first sees it; view_hands_on.png, the view after the playhead is
held (speed 0), a click on the left hand (it reaches for a red ball), a drag of that ball, holding the
right shoulder and a drag of its ring (the trail shows the arm's swing); view_stage.png, the stage mode,
full screen, the dancer moving on; instrument_stills.png, the paper's figure 6: successive stills of the
view half a second apart, the dancer among the instrument's filters, the struck ones lit.
"""

from __future__ import annotations

import argparse
import io
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
from browser import app_server, chromium_page  # noqa: E402
from page_checks import click_point, drag, on_page, playhead_speed, view_stats  # noqa: E402

LEFT_HAND, RIGHT_SHOULDER = 15, 3  # the bundled dancer's points (deepmimic:dance_a)


def instrument_stills(page, path: Path, count: int = 6, interval_ms: int = 500) -> list[int]:
    """The paper's figure 6 ("successive stills of a screen recording"): ``count`` shots of the view
    ``interval_ms`` apart, in two rows of one image at ``path``; returns how many filters each shows lit."""
    from workbench.core.motion.animation import pyplot

    shots, lit = [], []
    for k in range(count):
        if k:
            page.wait_for_timeout(interval_ms)
        lit.append(int(view_stats(page)["lit"]))
        shots.append(page.locator(".workbench-view canvas").screenshot())
    plt = pyplot()
    columns = -(-count // 2)
    fig, axes = plt.subplots(2, columns, figsize=(3.6 * columns, 5.4), squeeze=False)
    for ax in axes.flat[count:]:
        ax.axis("off")
    for k, (ax, shot) in enumerate(zip(axes.flat, shots)):
        ax.imshow(plt.imread(io.BytesIO(shot), format="png"))
        ax.set_title(f"{k * interval_ms / 1000:.1f} s · {lit[k]} lit", fontsize=8)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return lit


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parents[1] / "docs" / "figures")
    args = parser.parse_args()
    home = Path(tempfile.mkdtemp(prefix="view-figures-"))
    with app_server(home) as url, chromium_page(home) as page:
        page.goto(url)
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 50", timeout=120_000)
        page.wait_for_function("window.__workbench_views[0].lit > 1", timeout=30_000)  # a strike or two lit
        page.screenshot(path=str(args.out / "view.png"))
        instrument_stills(page, args.out / "instrument_stills.png")
        playhead_speed(page, 0)  # the dancer in place, so that the clicks land where they are aimed
        click_point(page, LEFT_HAND)
        page.wait_for_function("window.__workbench_views[0].screen.targets.length > 0", timeout=20_000)
        x, y = on_page(page, view_stats(page)["screen"]["targets"][0][1:])
        drag(page, (x, y), (x + 60, y - 110))
        page.get_by_text("hold this joint").click()
        page.wait_for_function(
            f"window.__workbench_views[0].held === {RIGHT_SHOULDER} && window.__workbench_views[0].screen.ring"
        )
        page.wait_for_timeout(1000)  # the arm settles where it is held
        x, y = on_page(page, view_stats(page)["screen"]["ring"])
        drag(page, (x, y), (x - 40, y - 120))
        page.wait_for_timeout(700)  # the arm swings up; the trail shows where its end went
        page.mouse.move(*on_page(page, view_stats(page)["screen"]["ring"]))  # the bar says what a drag of the ring does
        page.wait_for_timeout(200)
        page.locator(".workbench-view").screenshot(path=str(args.out / "view_hands_on.png"))
        playhead_speed(page, 4)  # dancing again, for the stage
        page.locator(".workbench-stage-button").click()
        page.wait_for_function("document.fullscreenElement !== null")
        page.wait_for_timeout(1000)
        page.screenshot(path=str(args.out / "view_stage.png"))
        problems = list(page.problems)
    print(f"wrote view.png, instrument_stills.png, view_hands_on.png, view_stage.png to {args.out}; page errors: {len(problems)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
