"""Real servers (`puppeteer app` on Voila, JupyterLab) and headless Chromium (Debian's) driven by Playwright.

Shared by the browser tests and `benchmarks/browser_rate.py`. Jupyter's and Chromium's folders point at
a temporary directory so that nothing leaks into the user's home.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import urlsplit

from workbench.cli import ISOLATED

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
#: the hosts a page of the workbench may ask anything of: this computer
LOCAL = ("127.0.0.1", "localhost", "::1")
#: console errors of pages that are not ours (JupyterLab's own, as it looks for news offline)
FOREIGN = ("ERR_NAME_NOT_RESOLVED",)
#: anywidget (0.9.21-0.11) gives a widget's code 2 s to load and logs this if it has not, though it may load after (its runtime's
#: ``AbortSignal.timeout(2e3)``): on a machine busy with the whole suite it came twice in one of two full runs. A
#: time of the machine, not an error of the page, so it goes to ``page.late_widgets``; a widget it leaves
#: deaf fails the tests' own checks (a view that stops drawing, a sound that stops)
LATE_WIDGET = "[anywidget] Failed to initialize model."


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def isolated_env(home: Path) -> dict:
    names = ["JUPYTER_CONFIG_DIR", "JUPYTER_DATA_DIR", "JUPYTER_RUNTIME_DIR", "IPYTHONDIR", "XDG_CONFIG_HOME", "XDG_CACHE_HOME"]
    for name in names:
        (home / name.lower()).mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, **{name: str(home / name.lower()) for name in names})
    env.pop("JUPYTER_PATH", None)
    return env


@contextmanager
def _server(command: list[str], port: int, home: Path, name: str, env: dict, timeout: float):
    """Run ``command`` (a server on ``port``), wait until the port answers, stop it afterwards."""
    log = open(home / f"{name}.log", "w")
    server = subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=2).close()
                break
            except OSError:
                if server.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"{name} did not start: {(home / f'{name}.log').read_text()[-3000:]}") from None
                time.sleep(0.5)
        yield
    finally:
        server.terminate()
        try:
            server.wait(10)
        except subprocess.TimeoutExpired:
            server.kill()
        log.close()


@contextmanager
def app_server(home: Path, timeout: float = 90.0, python=sys.executable, env: dict | None = None):
    """Start ``puppeteer app`` on a free loopback port (with ``python``, in ``env`` over this process's
    environment); yield the workbench page's URL."""
    port, token = free_port(), "workbench-test-token"
    command = [str(python), "-m", "workbench.cli", "app", f"--port={port}", f"--token={token}", "--no-browser"]
    with _server(command, port, home, "voila", {**isolated_env(home), **(env or {})}, timeout):
        yield f"http://127.0.0.1:{port}/?token={token}"


@contextmanager
def voila_server(home: Path, notebook: Path, timeout: float = 90.0):
    """Serve one ``notebook`` with Voila on a free loopback port, as `puppeteer app` serves its own (its
    template, nothing from a CDN); yield its URL."""
    port, token = free_port(), "workbench-test-token"
    command = [
        sys.executable,
        "-m",
        "voila",
        str(notebook),
        "--no-browser",
        "--Voila.ip=127.0.0.1",
        f"--port={port}",
        "--Voila.port_retries=0",
        f"--token={token}",
        "--show_tracebacks=True",
        "--template=workbench",
        ISOLATED,
    ]
    env = isolated_env(home)
    env["JUPYTER_PATH"] = str(Path(__file__).parents[1] / "workbench")
    with _server(command, port, home, "voila", env, timeout):
        yield f"http://127.0.0.1:{port}/?token={token}"


@contextmanager
def lab_server(home: Path, timeout: float = 120.0):
    """Start JupyterLab on a free loopback port serving ``home``; yield ``url(notebook)``."""
    port, token = free_port(), "workbench-test-token"
    command = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--no-browser",
        "--allow-root",
        "--ServerApp.ip=127.0.0.1",
        f"--ServerApp.port={port}",
        f"--IdentityProvider.token={token}",
        f"--ServerApp.root_dir={home}",
        f"--LabApp.workspaces_dir={home / 'workspaces'}",
        "--LabApp.expose_app_in_browser=True",
    ]
    with _server(command, port, home, "lab", isolated_env(home / "jupyter-home"), timeout):
        yield lambda notebook: f"http://127.0.0.1:{port}/lab/tree/{notebook}?token={token}"


@contextmanager
def chromium_page(home: Path, extra_flags=()):
    """A fresh headless Chromium page; ``page.problems`` collects console errors and page errors (but `LATE_WIDGET`)."""
    from playwright.sync_api import sync_playwright

    if not shutil.which(CHROMIUM):
        raise RuntimeError(f"{CHROMIUM} is missing: apt-get install chromium")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=[*FLAGS, *extra_flags])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.problems, page.away, page.late_widgets = [], [], []  # errors; requests off this computer; LATE_WIDGET

            def console(message):
                if message.type == "error" and not any(f in message.text for f in FOREIGN):
                    (page.late_widgets if LATE_WIDGET in message.text else page.problems).append(message.text)

            page.on("console", console)
            page.on(
                "request",
                lambda r: (
                    urlsplit(r.url).scheme in ("http", "https", "ws", "wss")
                    and urlsplit(r.url).hostname not in LOCAL
                    and page.away.append(r.url)
                ),
            )
            page.on("pageerror", lambda e: page.problems.append(str(e)))
            yield page
        finally:
            browser.close()
