"""A wheel that works: built from this checkout, installed in a fresh virtual environment, it runs
`puppeteer info` and finds the shipped model without the repository around it."""

import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """A new virtual environment with the wheel installed; its other packages are this one's (a .pth
    line, which does not run this environment's editable-install hook), so nothing is downloaded."""
    tmp = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(ROOT)], check=True)
    (wheel,) = (tmp / "dist").glob("puppeteering_workbench-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], check=True,
                          capture_output=True, text=True).stdout.strip()
    (Path(site) / "borrowed.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([python, "-m", "pip", "install", "--no-deps", "-q", str(wheel)], check=True)
    return venv, tmp


def run(venv, tmp, *command):
    return subprocess.run(command, cwd=tmp, capture_output=True, text=True, timeout=300,
                          env={"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp), "PUPPETEER_CACHE": str(tmp / "cache")})


def test_the_wheel_runs_puppeteer_info(fresh):
    venv, tmp = fresh
    done = run(venv, tmp, str(venv / "bin" / "puppeteer"), "info", "deepmimic:dance_a")
    assert done.returncode == 0, done.stderr
    assert "dance_a" in done.stdout


def test_the_wheel_carries_the_default_model(fresh):
    venv, tmp = fresh
    done = run(venv, tmp, str(venv / "bin" / "python"), "-c",
               "import workbench as wb, workbench.core.model_file as f; m = wb.load_model(); print(f.DEFAULT_MODEL); print(wb.__file__)")
    assert done.returncode == 0, done.stderr
    model_dir, package = done.stdout.split()
    assert str(venv) in package and str(ROOT) not in package  # the installed wheel, not this checkout
    assert model_dir.startswith(str(venv)) and model_dir.endswith("workbench/models/default")
