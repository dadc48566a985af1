"""Memory over repeated `Workbench.play`: each call builds a new engine, instrument and panels and lets the
old ones go; their memory should come back.

    python benchmarks/play_memory.py [--plays N] [--seconds S]

Makes the workbench (headless: no page) on the shipped model and the default dance, then plays it anew
``--plays`` times (default 10), each time live for ``--seconds`` (default 1), and prints the process's
resident memory (psutil) after each, and how many engines are still alive after a collection. Before
#37 the live clock froze everything loaded (`gc.freeze`) at each start and never gave it back, so no
engine that `play` replaced was ever collected.
"""

from __future__ import annotations

import argparse
import gc
import time
import weakref

import psutil

import workbench as wb
from workbench.widgets import Workbench


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plays", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=1.0)
    args = parser.parse_args()
    model, motion = wb.load_model(), wb.load_motion("deepmimic:dance_a")
    bench, process, engines = Workbench(motion, model, start=True), psutil.Process(), []
    time.sleep(args.seconds)
    first = process.memory_info().rss / 2**20
    print(f"after the first start: {first:.0f} MB")
    for n in range(1, args.plays + 1):
        engines.append(weakref.ref(bench.engine))
        bench.play(model, motion, start=True)
        time.sleep(args.seconds)
        gc.collect()
        alive, now = sum(ref() is not None for ref in engines), process.memory_info().rss / 2**20
        print(f"play {n:2d}: {now:6.0f} MB  ({now - first:+.0f}); engines replaced and still alive: {alive} of {len(engines)}")
    bench.engine.stop()


if __name__ == "__main__":
    main()
