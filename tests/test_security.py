"""Servers listen on loopback unless told otherwise; a performance writes only into its output folder
(and the two documented caches)."""

import os
import subprocess
import sys

from workbench.cli import build_parser


def test_servers_listen_on_loopback_by_default():
    parser = build_parser()
    assert parser.parse_args(["app"]).ip == "127.0.0.1"
    serve = parser.parse_args(["serve"])
    assert serve.osc_listen.startswith("127.0.0.1:") and serve.osc_send.startswith("127.0.0.1:")


def test_a_performance_writes_only_into_its_folder_and_the_caches(tmp_path):
    home, work, caches = tmp_path / "home", tmp_path / "work", tmp_path / "caches"
    for d in (home, work):
        d.mkdir()
    env = dict(os.environ, HOME=str(home), PUPPETEER_CACHE=str(caches / "index"), NUMBA_CACHE_DIR=str(caches / "numba"),
               XDG_CACHE_HOME=str(home / ".cache"), MPLCONFIGDIR=str(caches / "matplotlib"))
    run = subprocess.run([sys.executable, "-m", "workbench.cli", "perform", "--reach", "right_hand", "--target", "30", "0", "0",
                          "--instrument", "--out", "show"], cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    written = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())
    outside = [p for p in written if not p.startswith(("work/show/", "caches/"))]
    assert outside == [], outside
    assert "work/show/motion.bvh" in written and any(p.startswith("caches/index/") for p in written)
