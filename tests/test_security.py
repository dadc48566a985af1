"""Servers listen on loopback unless told otherwise; `puppeteer app` serves nothing without its random
token; a performance writes only into its output folder (and the two documented caches)."""

import http.client
import os
import re
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from pathlib import Path

import pytest
from browser import _server, free_port, isolated_env

from workbench.cli import build_parser


def test_servers_listen_on_loopback_by_default():
    parser = build_parser()
    assert parser.parse_args(["app"]).ip == "127.0.0.1"
    serve = parser.parse_args(["serve"])
    assert serve.osc_listen.startswith("127.0.0.1:") and serve.osc_send.startswith("127.0.0.1:")


@pytest.mark.slow
def test_a_performance_writes_only_into_its_folder_and_the_caches(tmp_path):
    home, work, caches = tmp_path / "home", tmp_path / "work", tmp_path / "caches"
    for d in (home, work):
        d.mkdir()
    env = dict(
        os.environ,
        HOME=str(home),
        PUPPETEER_CACHE=str(caches / "index"),
        NUMBA_CACHE_DIR=str(caches / "numba"),
        XDG_CACHE_HOME=str(home / ".cache"),
        MPLCONFIGDIR=str(caches / "matplotlib"),
    )
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "workbench.cli",
            "perform",
            "--reach",
            "right_hand",
            "--target",
            "30",
            "0",
            "0",
            "--instrument",
            "--out",
            "show",
        ],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    written = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())
    outside = [p for p in written if not p.startswith(("work/show/", "caches/"))]
    assert outside == [], outside
    assert "work/show/motion.bvh" in written and any(p.startswith("caches/index/") for p in written)


@pytest.mark.slow
def test_the_app_refuses_anyone_without_its_random_token(tmp_path):
    port = free_port()
    command = [sys.executable, "-m", "workbench.cli", "app", "--no-browser", f"--port={port}"]
    with _server(command, port, tmp_path, "voila", isolated_env(tmp_path), 90.0):
        log = tmp_path / "voila.log"
        first = log.read_text().splitlines()[0]
        found = re.fullmatch(rf"The workbench is at (http://127\.0\.0\.1:{port}/\?token=([\w-]+)) \(this computer only\)", first)
        assert found, first
        url, token = found.groups()
        assert len(token) >= 20, token  # secrets.token_urlsafe(16)
        for path in ("/", "/?token=wrong"):
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
            conn.request("GET", path)
            refused = conn.getresponse()
            assert refused.status == 302 and refused.getheader("Location").startswith("/login"), (path, refused.status)
            conn.close()
        assert "Kernel started" not in log.read_text()  # nobody without the token gets to run code
        with urllib.request.urlopen(url, timeout=60) as page:
            assert page.status == 200 and b"voila" in page.read().lower()
        assert "Kernel started" in log.read_text()


@pytest.mark.slow
def test_the_browser_it_opens_gets_the_token(tmp_path):
    opened = tmp_path / "opened.txt"
    browser = tmp_path / "browser.py"  # a stand-in browser: writes down what it was asked to open
    browser.write_text(f"import sys; open({str(opened)!r}, 'w').write(sys.argv[1])\n")
    port = free_port()
    env = dict(isolated_env(tmp_path), BROWSER=f"{sys.executable} {browser} %s")
    with _server([sys.executable, "-m", "workbench.cli", "app", f"--port={port}"], port, tmp_path, "voila", env, 90.0):
        url = (tmp_path / "voila.log").read_text().splitlines()[0].split()[4]
        deadline = time.monotonic() + 30
        while not opened.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        forward = Path(urllib.request.url2pathname(urllib.parse.urlparse(opened.read_text()).path))
        assert forward.stat().st_mode & 0o077 == 0  # only its owner can read the token in it
        assert f'url={url}"' in forward.read_text(), forward.read_text()
        forward.unlink()


@pytest.mark.slow
def test_the_app_says_when_its_port_is_taken_or_its_token_empty():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        run = subprocess.run(
            [sys.executable, "-m", "workbench.cli", "app", "--no-browser", f"--port={port}"],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert run.returncode == 2 and f"cannot listen on 127.0.0.1 port {port}" in run.stderr and "--port" in run.stderr, run.stderr
    run = subprocess.run(
        [sys.executable, "-m", "workbench.cli", "app", "--no-browser", "--token="], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 2 and "--token ''" in run.stderr, run.stderr
