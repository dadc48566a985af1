"""What a new user waits for and installs: a fresh `[app]` environment without torch, beside one with it.

    python benchmarks/startup.py [--runs N] [--keep DIR]

Builds the wheel of this checkout, installs it with its `[app]` extra into a fresh virtual environment
(from the package registry, through pip's cache), and a second one with PyTorch's CPU build added
(`torch==2.13.0`, the build on this machine's disk: what `[train]` brings; a CUDA build is several GB
more). Then, for each: the environment's size on disk (goal ≤ 700 MB without torch), `import workbench`
(the best and the median of N fresh processes; goal ≤ 1 s; with torch it is `import torch, workbench`,
what importing the workbench cost while it imported torch), the resident memory of the live chain (the
model loaded, the engine's 50 fps clock running with orientation control, the instrument rendering what
it plays into the sound buffer a sound card's callback empties, for five seconds; goal ≤ 300 MB) and, twice, the time from `puppeteer app` to the first
frame drawn in headless Chromium (goal ≤ 10 s after the first run, once numba's caches are warm).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from browser import app_server, chromium_page  # noqa: E402

CHAIN = """
import time, workbench as wb
from workbench.devices.audio import LiveSound
motion = wb.load_motion("deepmimic:dance_b")
engine = wb.Engine(wb.load_model(), motion)
engine.set_orientation("right_shoulder", euler=(0, 0, 60), enc=10, int=10)
sound = LiveSound(engine, wb.Instrument(motion.skeleton))
engine.add_listener(sound.on_frame)  # the instrument plays every frame (no sound card here)
engine.start()
time.sleep(5)
engine.stop()
print(next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmRSS:")) / 1024)
"""


def size_mb(folder: Path) -> float:
    total = 0
    for here, _, files in os.walk(folder):
        for name in files:
            total += os.lstat(os.path.join(here, name)).st_size
    return total / 2**20


def fresh_env(folder: Path, wheel: Path, with_torch: bool) -> Path:
    subprocess.run([sys.executable, "-m", "venv", str(folder)], check=True)
    pip = [str(folder / "bin" / "python"), "-m", "pip", "install", "-q"]
    subprocess.run([*pip, "--upgrade", "pip"], check=True)
    if with_torch:
        subprocess.run([*pip, "torch==2.13.0"], check=True)
    subprocess.run([*pip, f"{wheel}[app]"], check=True)
    return folder / "bin" / "python"


def seconds(python: Path, code: str, runs: int) -> list[float]:
    out = []
    for _ in range(runs):
        began = time.perf_counter()
        subprocess.run([str(python), "-c", code], check=True)
        out.append(time.perf_counter() - began)
    return out


def first_frame_s(python: Path, home: Path) -> float:
    began = time.perf_counter()
    with (
        app_server(home, timeout=180, python=python, env={"PATH": f"{python.parent}:/usr/bin:/bin"}) as url,
        chromium_page(home) as page,
    ):
        page.goto(url, wait_until="commit")
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn >= 1", timeout=180_000, polling=50)
        return time.perf_counter() - began


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="fresh processes for the import time")
    parser.add_argument("--keep", help="build the environments here and keep them (default: a temporary folder)")
    args = parser.parse_args()
    work = Path(args.keep or tempfile.mkdtemp(prefix="startup-"))
    work.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(work / "dist"), str(ROOT)], check=True)
    (wheel,) = (work / "dist").glob("puppeteering_workbench-*.whl")
    rows = {}
    for name, with_torch in (("[app], no torch", False), ("[app] + torch 2.13 CPU", True)):
        began = time.perf_counter()
        python = fresh_env(work / ("torch" if with_torch else "app"), wheel, with_torch)
        install = time.perf_counter() - began
        has_torch = (
            subprocess.run(
                [str(python), "-c", "import importlib.util as u; print(u.find_spec('torch') is not None)"],
                capture_output=True,
                text=True,
                check=True,
            ).stdout.strip()
            == "True"
        )
        imports = seconds(python, "import torch, workbench" if with_torch else "import workbench", args.runs)
        rss = float(
            subprocess.run(
                [str(python), "-c", ("import torch\n" if with_torch else "") + CHAIN],
                capture_output=True,
                text=True,
                check=True,
                env={**os.environ, "PUPPETEER_CACHE": str(work / "cache")},
            ).stdout
        )
        frames = [first_frame_s(python, Path(tempfile.mkdtemp(prefix="page-", dir=work))) for _ in range(2)]
        rows[name] = {
            "size": size_mb(python.parents[1]),
            "install": install,
            "torch": has_torch,
            "import_best": min(imports),
            "import_median": statistics.median(imports),
            "rss": rss,
            "frame_first": frames[0],
            "frame_again": frames[1],
        }
        print(f"{name}: built in {install:.0f} s", flush=True)
    print()
    print(f"{'':28}" + "".join(f"{name:>26}" for name in rows))
    lines = [
        ("environment on disk (MB)", "size", "{:.0f}"),
        ("torch importable", "torch", "{}"),
        ("import workbench, best (s)", "import_best", "{:.2f}"),
        ("import workbench, median (s)", "import_median", "{:.2f}"),
        ("live chain resident (MB)", "rss", "{:.0f}"),
        ("app to first frame, 1st (s)", "frame_first", "{:.1f}"),
        ("app to first frame, 2nd (s)", "frame_again", "{:.1f}"),
    ]
    for label, key, form in lines:
        print(f"{label:28}" + "".join(f"{form.format(row[key]):>26}" for row in rows.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
