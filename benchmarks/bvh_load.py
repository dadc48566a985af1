"""Time loading the largest CMU BVH file against BVH libraries from PyPI, in one run, and FK speed.

    python benchmarks/bvh_load.py [FILE]

Prints one line per reader (best of several runs) and the ratio to the fastest other library; then
forward kinematics of the whole file in joint-frames per second. Goal: >= 5x, >= 1 million/s.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import workbench as wb

DEFAULT = Path("/usr/share/assimp/models/BVH/01_03.bvh")  # the largest of Debian's assimp-testmodels


def best_of(fn, repeats=5):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def others(path):
    """The BVH readers from PyPI that are installed, each as a zero-argument loader."""
    found = {}
    try:
        import bvhio

        found["bvhio.readAsBvh (parse to Euler only)"] = lambda: bvhio.readAsBvh(str(path))
    except ImportError:
        pass
    try:
        from bvh import Bvh  # the "bvh" package

        def load_bvh_package():
            with open(path) as f:
                mocap = Bvh(f.read())
            return mocap.frames

        found["bvh.Bvh (parse to strings)"] = load_bvh_package
    except ImportError:
        pass
    return found


def main():
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    motion = wb.load_motion(path, fps=None)  # warm-up: imports, caches
    print(f"file: {path} ({motion.n_frames} frames, {motion.skeleton.n_joints} joints)")
    ours = best_of(lambda: wb.load_motion(path, fps=None))
    ours_50 = best_of(lambda: wb.load_motion(path))
    print(f"{'workbench.load_motion (to quaternions, cm)':48s} {ours * 1e3:9.1f} ms")
    print(f"{'workbench.load_motion + resample to 50 fps':48s} {ours_50 * 1e3:9.1f} ms")
    timings = {name: best_of(fn, repeats=3) for name, fn in others(path).items()}
    for name, seconds in timings.items():
        print(f"{name:48s} {seconds * 1e3:9.1f} ms   ours is {seconds / ours:5.1f}x faster")
    if timings:
        fastest = min(timings, key=timings.get)
        print(f"ratio to the fastest library compared ({fastest.split()[0]}): {timings[fastest] / ours:.1f}x (goal >= 5x)")
    else:
        print("no BVH library from PyPI installed to compare with (pip install bvhio)")
    fk = best_of(motion.positions)
    joint_frames = motion.n_frames * len(motion.skeleton.names)
    print(
        f"forward kinematics: {joint_frames} joint-frames in {fk * 1e3:.1f} ms = {joint_frames / fk / 1e6:.1f} million/s (goal >= 1)"
    )


if __name__ == "__main__":
    main()
