"""Frames drawn per second in a real browser, and what the kernel and the browser spend, at 50 fps.

    python benchmarks/browser_rate.py [--seconds S] [--sound]

Starts `puppeteer app` (Voila) on loopback, opens it in headless Chromium (Debian's /usr/bin/chromium,
driven by Playwright), optionally presses Start sound, and counts inside the page for S seconds:
distinct frames drawn per second (goal ≥ 45 of the engine's 50), frames the page skipped, and,
with sound, the jitter buffer's underruns. CPU is read from /proc for the kernel process and for all of
Chromium's processes over the same seconds (100 % = one core).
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
    with app_server(home) as url, chromium_page(home) as page:
        page.goto(url)
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 50", timeout=120_000)
        if args.sound:
            page.locator(".workbench-sound-start").click()
            page.wait_for_function("window.__workbench_sounds[0].playing === true", timeout=20_000)
        page.wait_for_timeout(2000)
        stats = "({...window.__workbench_views[0], sound: window.__workbench_sounds[0]})"
        before, kernel0, chrome0, t0 = page.evaluate(stats), cpu_seconds("ipykernel"), cpu_seconds("chromium"), time.monotonic()
        page.wait_for_timeout(args.seconds * 1000)
        after, kernel1, chrome1, t1 = page.evaluate(stats), cpu_seconds("ipykernel"), cpu_seconds("chromium"), time.monotonic()
        problems = list(page.problems)
    wall = t1 - t0
    drawn = after["drawn"] - before["drawn"]
    print(f"seconds            {wall:.1f}")
    print(f"frames drawn/s     {drawn / wall:.1f}   (goal >= 45 of 50; {drawn} distinct frames)")
    print(f"frames skipped     {after['skipped'] - before['skipped']}   (two due within one animation frame)")
    print(f"kernel CPU         {100 * (kernel1 - kernel0) / wall:.0f} %")
    print(f"browser CPU        {100 * (chrome1 - chrome0) / wall:.0f} %   (all Chromium processes, software WebGL)")
    if args.sound:
        s0, s1 = before["sound"], after["sound"]
        print(f"sound underruns    {s1['underruns'] - s0['underruns']}   (chunks lost: {s1['lost']}, buffered {s1['fill'] * 1000:.0f} ms)")
    print(f"page errors        {len(problems)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
