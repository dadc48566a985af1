"""Which laptops can install the workbench from wheels alone: every system and Python, every extra.

    python benchmarks/platforms.py [--jobs N] [--json FILE]

For manylinux x86_64 and aarch64, macOS arm64 and x86_64, and Windows amd64, each with CPython 3.10,
3.11, 3.12 and 3.13, resolves the runtime dependencies of the core, of each of the extras `[app]`,
`[train]`, `[sensor]`, `[midi]`, `[audio]`, `[osc]` and `[clips]` (pybullet: Linux 3.10/3.11 only, as
expected), and the build's own (hatchling, and Node.js as a wheel for a machine without it) to wheels
only, for that system: `uv pip compile --python-platform P --python-version V
--only-binary :all:` (the registry's metadata, nothing installed; uv, because pip's ``--platform`` still
judges environment markers by the machine it runs on). Prints the table: `wheels`, or the package that
has none. A requirement that a marker leaves out somewhere (python-rtmidi on 3.13) is named under it.
Exits 1 when the core or `[app]` cannot be had somewhere: then some laptop cannot open the workbench.
Needs uv (in the `[test]` extra) and the package registry; the README says what each laptop can do.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import tomllib
from packaging.requirements import Requirement
from uv import find_uv_bin

ROOT = Path(__file__).parents[1]

UV = find_uv_bin()  # once: it is not safe to ask from several threads at once
PYTHONS = ("3.10", "3.11", "3.12", "3.13")
#: uv's target of each system: glibc 2.28 (older than any Linux laptop of today), macOS 14
SYSTEMS = {
    "manylinux x86_64": "x86_64-manylinux_2_28",
    "manylinux aarch64": "aarch64-manylinux_2_28",
    "macOS arm64": "aarch64-apple-darwin",
    "macOS x86_64": "x86_64-apple-darwin",
    "Windows amd64": "x86_64-pc-windows-msvc",
}
MACOS = "14.0"
#: the environment markers of each system, for telling which of our requirements apply there
MARKERS = {
    "manylinux x86_64": dict(sys_platform="linux", platform_system="Linux", platform_machine="x86_64", os_name="posix"),
    "manylinux aarch64": dict(sys_platform="linux", platform_system="Linux", platform_machine="aarch64", os_name="posix"),
    "macOS arm64": dict(sys_platform="darwin", platform_system="Darwin", platform_machine="arm64", os_name="posix"),
    "macOS x86_64": dict(sys_platform="darwin", platform_system="Darwin", platform_machine="x86_64", os_name="posix"),
    "Windows amd64": dict(sys_platform="win32", platform_system="Windows", platform_machine="AMD64", os_name="nt"),
}
GROUPS = ("core", "app", "train", "sensor", "midi", "audio", "osc", "clips", "build")
#: resolved on their own, not with the rest: the build's environment is another, and pybullet has few wheels
APART = ("clips", "build")


def requirements() -> dict[str, list[Requirement]]:
    """Each group's requirements from pyproject.toml, the package's own extras it names written out."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    extras = project["project"]["optional-dependencies"]
    name = project["project"]["name"]

    def expand(lines):
        out = []
        for line in lines:
            req = Requirement(line)
            out += [r for extra in req.extras for r in expand(extras[extra])] if req.name == name else [req]
        return out

    groups = {
        "core": expand(project["project"]["dependencies"]),
        "build": [Requirement(r) for r in project["build-system"]["requires"]]
        + [Requirement(project["tool"]["hatch"]["build"]["hooks"]["custom"]["node-wheel"])],
    }
    groups.update({g: expand(extras[g]) for g in GROUPS if g in extras})
    return groups


def applies(req: Requirement, system: str, python: str) -> bool:
    env = dict(
        MARKERS[system],
        python_version=python,
        python_full_version=f"{python}.0",
        implementation_name="cpython",
        platform_python_implementation="CPython",
        extra="",
    )
    return req.marker is None or req.marker.evaluate(env)


def resolve(reqs: list[Requirement], system: str, python: str) -> tuple[bool, str]:
    """(True, versions of note) when there are wheels of all of ``reqs`` for the system, else (False, what has none)."""
    with tempfile.TemporaryDirectory() as tmp:
        wanted = Path(tmp) / "requirements.in"
        wanted.write_text("".join(f"{r}\n" for r in reqs))
        done = subprocess.run(
            [
                UV,
                "pip",
                "compile",
                "--quiet",
                "--no-header",
                "--no-annotate",
                "--only-binary",
                ":all:",
                "--prerelease",
                "disallow",  # as pip does: a laptop gets no beta
                "--python",
                sys.executable,
                "--python-platform",
                SYSTEMS[system],
                "--python-version",
                python,
                str(wanted),
            ],
            capture_output=True,
            text=True,
            timeout=600,
            env=dict(os.environ, MACOSX_DEPLOYMENT_TARGET=MACOS, UV_PYTHON_DOWNLOADS="never"),
        )
    if done.returncode == 0:
        got = dict(line.split("==", 1) for line in done.stdout.splitlines() if "==" in line)
        return True, ", ".join(f"{n} {got[n]}" for n in ("numba", "torch") if n in got)
    return False, (done.stderr.strip().splitlines() or ["uv failed"])[0]


def culprits(base: list[Requirement], group: list[Requirement], system: str, python: str) -> str:
    """Which of ``group``'s requirements have no wheels beside ``base`` (``base`` itself, where it fails alone)."""
    if not resolve(base, system, python)[0]:
        return ", ".join(str(r).split(";")[0] for r in base if not resolve([r], system, python)[0]) or "the whole"
    return ", ".join(
        str(r).split(";")[0] for r in group if applies(r, system, python) and not resolve(base + [r], system, python)[0]
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=4, help="systems resolved at once")
    parser.add_argument("--json", help="also write the table as JSON here")
    args = parser.parse_args()
    groups = requirements()
    combos = [(s, p) for s in SYSTEMS for p in PYTHONS]
    together = [g for g in GROUPS if g not in APART]
    everything = [r for g in together for r in groups[g]]

    def own(group):
        return groups[group] if group != "core" else []

    def check(combo):
        """The runtime groups at once; where that fails, each group on its own and then each requirement of
        a failing group, to name the ones that have no wheels."""
        whole = resolve(everything, *combo)
        cells = {g: whole for g in together}
        for g in GROUPS:
            if g in APART or not whole[0]:
                base = groups["core"] if g != "build" else []
                cells[g] = resolve(base + own(g), *combo)
                if not cells[g][0]:
                    cells[g] = (False, culprits(base, own(g), *combo))
        return cells

    with ThreadPoolExecutor(args.jobs) as pool:
        results = {(s, p, g): cell for (s, p), cells in zip(combos, pool.map(check, combos)) for g, cell in cells.items()}

    print("| system | Python | " + " | ".join(f"[{g}]" if g not in ("core", "build") else g for g in GROUPS) + " |")
    print("|---|---|" + "---|" * len(GROUPS))
    for system in SYSTEMS:
        for python in PYTHONS:
            row = [("wheels" if ok else f"**none: {what}**") for ok, what in (results[(system, python, g)] for g in GROUPS)]
            print(f"| {system} | {python} | " + " | ".join(row) + " |")
    print()
    for system in SYSTEMS:
        for python in PYTHONS:
            wanted = [r for g in GROUPS for r in groups[g]]
            kept = {r.name for r in wanted if applies(r, system, python)}
            left = sorted({r.name for r in wanted} - kept)
            versions = (
                results[(system, python, "train")][1]
                if results[(system, python, "train")][0]
                else results[(system, python, "core")][1]
            )
            note = f"; left out by a marker: {', '.join(left)}" if left else ""
            print(f"- {system}, {python}: {versions or 'no versions of note'}{note}")
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                [dict(system=s, python=p, group=g, wheels=ok, detail=what) for (s, p, g), (ok, what) in results.items()], indent=1
            )
        )
    broken = [(s, p, g) for (s, p, g), (ok, _) in results.items() if g in ("core", "app") and not ok]
    if broken:
        print("the workbench cannot be installed from wheels on: " + "; ".join(f"{s} {p} ({g})" for s, p, g in broken))
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
