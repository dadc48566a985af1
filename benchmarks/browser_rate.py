"""Frames drawn per second in a real browser, and what the kernel and the browser spend, at 50 fps.

    python benchmarks/browser_rate.py [--seconds S] [--sound]

Starts `puppeteer app` (Voila) on loopback, opens it in headless Chromium (Debian's /usr/bin/chromium,
driven by Playwright), optionally presses Start sound, and counts inside the page for S seconds, first
with the view as it is (the body with volume, lights, shadows) and then, in the same page, with the plain
stick figure (the view's "stick figure" box): distinct frames drawn per second (goal ≥ 45 of the engine's
50), frames the page skipped, and, with sound, the jitter buffer's underruns. CPU is read from /proc for
the kernel process and for all of Chromium's processes over the same seconds (100 % = one core).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
from browser import app_server, chromium_page  # noqa: E402

TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(match: str) -> float:
    """User + system CPU seconds of every process whose command line contains ``match``."""
    total = 0.0
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            if match in cmdline:
                fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
                total += (int(fields[11]) + int(fields[12])) / TICKS
        except OSError:  # the process ended meanwhile
            continue
    return total


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--sound", action="store_true", help="press Start sound first and count underruns")
    args = parser.parse_args()
    home = Path(tempfile.mkdtemp(prefix="browser-rate-"))
    stats = "({...window.__workbench_views[0], pose: null, screen: null, sound: window.__workbench_sounds[0]})"
    with app_server(home) as url, chromium_page(home) as page:
        page.goto(url)
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 50", timeout=120_000)
        if args.sound:
            page.locator(".workbench-sound-start").click()
            page.wait_for_function("window.__workbench_sounds[0].playing === true", timeout=20_000)
        runs = {}
        for name in ("body", "stick figure"):
            if name == "stick figure":
                page.locator(".workbench-simple input").check()
            page.wait_for_timeout(2000)
            before, kernel0, chrome0, t0 = (
                page.evaluate(stats),
                cpu_seconds("ipykernel"),
                cpu_seconds("chromium"),
                time.monotonic(),
            )
            page.wait_for_timeout(args.seconds * 1000)
            after, kernel1, chrome1, t1 = (
                page.evaluate(stats),
                cpu_seconds("ipykernel"),
                cpu_seconds("chromium"),
                time.monotonic(),
            )
            runs[name] = (before, after, t1 - t0, kernel1 - kernel0, chrome1 - chrome0)
        problems = list(page.problems)
    print(f"{'':20}{'body (new)':>14}{'stick figure (old)':>20}")
    rows = {
        "seconds": lambda b, a, wall, k, c: f"{wall:.1f}",
        "frames drawn/s": lambda b, a, wall, k, c: f"{(a['drawn'] - b['drawn']) / wall:.1f}",
        "frames skipped": lambda b, a, wall, k, c: f"{a['skipped'] - b['skipped']}",
        "kernel CPU %": lambda b, a, wall, k, c: f"{100 * k / wall:.0f}",
        "browser CPU %": lambda b, a, wall, k, c: f"{100 * c / wall:.0f}",
    }
    if args.sound:
        rows["sound underruns"] = lambda b, a, wall, k, c: f"{a['sound']['underruns'] - b['sound']['underruns']}"
    for row, value in rows.items():
        print(f"{row:20}{value(*runs['body']):>14}{value(*runs['stick figure']):>20}")
    print(
        "goal: >= 45 frames drawn/s of the engine's 50; browser CPU is all Chromium's processes (software WebGL), 100 % = one core"
    )
    print(f"page errors         {len(problems)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
