"""The console command, run as a user runs it: the installed `puppeteer` script in a subprocess."""

import shutil
import subprocess

import pytest


def puppeteer(*args):
    exe = shutil.which("puppeteer")
    assert exe, "the console script `puppeteer` is not installed (pip install -e .)"
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=120)


def test_info_on_the_bundled_default():
    out = puppeteer("info", "deepmimic:dance_a")
    assert out.returncode == 0, out.stderr
    assert "frames:   81 at 50 fps (98 at 60 fps in the source)" in out.stdout
    assert "duration: 1.600 s" in out.stdout and "unit:     m in the source" in out.stdout
    assert "right_elbow" in out.stdout and "parent right_shoulder" in out.stdout
    assert "= right_hand" in out.stdout


def test_info_on_a_cmu_file(cmu_dir):
    out = puppeteer("info", str(cmu_dir / "01_01.bvh"), "--fps", "120")
    assert out.returncode == 0, out.stderr
    assert "frames:   2752 at 120 fps" in out.stdout and "31 joints" in out.stdout and "unit:     cmu" in out.stdout


def test_list_names_every_bundled_clip():
    out = puppeteer("info", "--list")
    assert out.returncode == 0
    names = [line.split("\t")[0] for line in out.stdout.splitlines()]
    assert "deepmimic:dance_a" in names and "deepmimic:walker/turn_left0" in names and len(names) == 20


@pytest.mark.parametrize("args, message", [
    (("info", "nowhere.bvh"), "nowhere.bvh: no such file"),
    (("info", "deepmimic:tango"), "no bundled clip"),
])
def test_errors_are_one_clear_line(args, message):
    out = puppeteer(*args)
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr
