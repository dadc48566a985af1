"""A wheel that works without PyTorch and pybullet: built from a copy of this checkout on a PATH with no
Node.js (the build takes Node from a wheel) and installed in a fresh virtual environment in which neither
torch nor pybullet can be found, it finds the shipped model and the default dance without the repository
around it, plays (the engine, both controls, the instrument, `puppeteer perform`), serves the workbench
page that a browser draws, and says in one line what training and pybullet's other clips need. The
wheel asks for torch only in its ``[train]`` extra and for pybullet only in ``[clips]`` (and ``[test]``)."""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from browser import CHROMIUM, app_server, chromium_page

pytestmark = [pytest.mark.slow]

ROOT = Path(__file__).parents[1]
#: what a fresh install of the wheel must do without: PyTorch (training's extra) and what only it brings,
#: and pybullet (the other clips' extra)
LEFT_OUT = ("torch", "functorch", "torchgen", "nvidia", "triton", "pybullet")
#: what must not be on the PATH of the build: the wheel is built without Node.js installed
NODE = ("node", "nodejs", "npm", "npx", "corepack")


def path_without_node(folder: Path) -> str:
    """A PATH of this environment's scripts and a folder of links to every program of the system's but Node's."""
    folder.mkdir()
    for place in ("/usr/local/bin", "/usr/bin", "/bin"):
        for program in Path(place).iterdir() if Path(place).is_dir() else ():
            if program.name not in NODE and not (folder / program.name).exists():
                (folder / program.name).symlink_to(program)
    return f"{Path(sys.executable).parent}:{folder}"


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """The new environment: the wheel installed, its other packages this environment's, borrowed through
    a folder of links to every one but `LEFT_OUT` (a .pth line) so that nothing is downloaded and no torch
    can be found; Jupyter's data (Voila's templates, the kernel) linked as pip would have installed it."""
    tmp = tmp_path_factory.mktemp("wheel")
    source = tmp / "source"  # the checkout's files without the built front ends, so that the build must make them
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True, capture_output=True
    ).stdout
    for name in filter(None, files.decode().split("\0")):
        if (ROOT / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, source / name)
    path = path_without_node(tmp / "bin")
    assert shutil.which("npm", path=path) is None and shutil.which("node", path=path) is None
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(source)],
        check=True,
        env=dict(os.environ, PATH=path),
    )
    (wheel,) = (tmp / "dist").glob("puppeteering_workbench-*.whl")
    ours, borrowed = Path(sysconfig.get_paths()["purelib"]), tmp / "borrowed"
    borrowed.mkdir()
    for entry in ours.iterdir():
        name = entry.name.lower()
        if not (name.endswith(".pth") or name.startswith(("_editable", "__editable", "puppeteering_workbench", *LEFT_OUT))):
            (borrowed / entry.name).symlink_to(entry)
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], check=True, capture_output=True, text=True
    ).stdout.strip()
    (Path(site) / "borrowed.pth").write_text(f"{borrowed}\n")
    (venv / "share").mkdir(exist_ok=True)
    (venv / "share" / "jupyter").symlink_to(Path(sys.prefix) / "share" / "jupyter")
    subprocess.run([python, "-m", "pip", "install", "--no-deps", "-q", str(wheel)], check=True)
    return venv, tmp, wheel


def environment(venv, tmp):
    return {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp), "PUPPETEER_CACHE": str(tmp / "cache")}


def run(venv, tmp, *command):
    return subprocess.run(command, cwd=tmp, capture_output=True, text=True, timeout=300, env=environment(venv, tmp))


def test_the_wheel_asks_for_torch_only_to_train(fresh):
    *_, wheel = fresh
    with zipfile.ZipFile(wheel) as z:
        metadata = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))).decode()
    requires = [line.split(":", 1)[1].strip() for line in metadata.splitlines() if line.startswith("Requires-Dist:")]

    def extra(line):
        return line.split("extra ==")[1].strip(" '\"") if "extra ==" in line else None

    torch = {extra(line) for line in requires if line.startswith("torch")}
    assert torch == {"train", "test"}, torch  # [test] asks for [train]: the tests train
    playing = [line for line in requires if extra(line) in (None, "app")]
    assert not any(line.startswith(LEFT_OUT) for line in playing), playing


def test_the_wheel_asks_for_pybullet_only_for_the_other_clips(fresh):
    *_, wheel = fresh
    with zipfile.ZipFile(wheel) as z:
        metadata = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))).decode()
        names = z.namelist()
    pybullet = [line for line in metadata.splitlines() if line.startswith("Requires-Dist: pybullet")]
    assert pybullet and all("extra == 'clips'" in line or "extra == 'test'" in line for line in pybullet), pybullet
    assert {"workbench/data/deepmimic_dance.npz", "workbench/data/README.md", "workbench/widgets/static/view.js"} <= set(names)


def test_the_wheel_runs_puppeteer_info(fresh):
    venv, tmp, _ = fresh
    done = run(venv, tmp, str(venv / "bin" / "puppeteer"), "info", "deepmimic:dance_a")
    assert done.returncode == 0, done.stderr
    assert "dance_a" in done.stdout and "frames:   81 at 50 fps" in done.stdout


def test_the_other_clips_say_which_extra_they_need(fresh):
    venv, tmp, _ = fresh
    listed = run(venv, tmp, str(venv / "bin" / "puppeteer"), "info", "--list")
    assert listed.returncode == 0, listed.stderr
    assert [line.split("\t")[0] for line in listed.stdout.splitlines()[:2]] == ["deepmimic:dance_a", "deepmimic:dance_b"]
    assert "[clips]" in listed.stdout.splitlines()[2]
    done = run(venv, tmp, str(venv / "bin" / "puppeteer"), "info", "deepmimic:walk")
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "deepmimic:walk" in done.stderr and "pip install 'puppeteering-workbench[clips]'" in done.stderr


def test_the_wheel_carries_the_default_model(fresh):
    venv, tmp, _ = fresh
    done = run(
        venv,
        tmp,
        str(venv / "bin" / "python"),
        "-c",
        "import workbench as wb, workbench.core.model.trained as f; m = wb.load_model(); print(f.DEFAULT_MODEL); print(wb.__file__)",
    )
    assert done.returncode == 0, done.stderr
    model_dir, package = done.stdout.split()
    assert str(venv) in package and str(ROOT) not in package  # the installed wheel, not this checkout
    assert model_dir.startswith(str(venv)) and model_dir.endswith("workbench/models/default")


PLAY = """
import importlib.util, sys
import numpy as np
import workbench as wb
assert importlib.util.find_spec("torch") is None, "torch is installed here"
assert importlib.util.find_spec("pybullet_data") is None, "pybullet is installed here"
motion = wb.load_motion("deepmimic:dance_b")
engine = wb.Engine(wb.load_model(), motion)
engine.set_orientation("right_shoulder", euler=(0, 0, 60), enc=10, int=10)
engine.set_reach("left_hand", (30.0, 40.0, 20.0), png=20, sca=1.0)
frames = engine.render(100)
sound, _ = wb.play(frames.positions, motion.skeleton)
print(len(frames), float(np.abs(sound).max()), sorted(m for m in sys.modules if m.split(".")[0] == "torch"))
"""


def test_playing_needs_no_torch(fresh):
    venv, tmp, _ = fresh
    done = run(venv, tmp, str(venv / "bin" / "python"), "-c", PLAY)
    assert done.returncode == 0, done.stderr
    frames, peak, loaded = done.stdout.split(maxsplit=2)
    assert int(frames) == 100 and 0 < float(peak) <= 1 and loaded.strip() == "[]"


def test_perform_writes_its_files_without_torch(fresh):
    venv, tmp, _ = fresh
    out = tmp / "performance"
    done = run(
        venv,
        tmp,
        str(venv / "bin" / "puppeteer"),
        "perform",
        "--seconds",
        "3",
        "--reach",
        "right_hand",
        "--target",
        "20",
        "50",
        "30",
        "--instrument",
        "--out",
        str(out),
    )
    assert done.returncode == 0, done.stderr
    assert {"motion.bvh", "metrics.json", "audio.wav"} <= {p.name for p in out.iterdir()}
    assert json.loads((out / "metrics.json").read_text())["frames"] >= 150


def test_training_says_in_one_line_what_to_install(fresh):
    venv, tmp, _ = fresh
    done = run(venv, tmp, str(venv / "bin" / "puppeteer"), "train", "deepmimic:dance_a", "--out", str(tmp / "model"))
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1, done.stderr
    assert "needs PyTorch" in done.stderr and "pip install 'puppeteering-workbench[train]'" in done.stderr
    for call in ("wb.train(['deepmimic:dance_a'], 'x')", "TrainingProcess('x.bvh', 'x')"):
        done = run(
            venv,
            tmp,
            str(venv / "bin" / "python"),
            "-c",
            f"import workbench as wb\nfrom workbench.core.training.process import TrainingProcess\n{call}",
        )
        assert "NotInstalledError" in done.stderr and "[train]" in done.stderr.strip().splitlines()[-1], done.stderr


@pytest.mark.skipif(
    not shutil.which(CHROMIUM) and not os.environ.get("WORKBENCH_REQUIRE_BROWSER"), reason=f"{CHROMIUM} is missing"
)
def test_the_workbench_page_draws_without_torch(fresh):
    venv, tmp, _ = fresh
    home = tmp / "browser"
    home.mkdir()
    with app_server(home, python=venv / "bin" / "python", env=environment(venv, tmp)) as url, chromium_page(home) as page:
        page.goto(url, wait_until="commit")
        page.wait_for_selector(".workbench-view canvas", timeout=120_000)
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 50", timeout=60_000)
        assert page.problems == []
