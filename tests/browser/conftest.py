"""Fixtures for the real-browser tests: throw-away Jupyter servers and Debian's Chromium.

Every server runs on 127.0.0.1 with a random port and token, with its own config, data and
runtime folders and a copy of notebooks/ (so the repository is never written). Chromium is
Debian's /usr/bin/chromium driven by Playwright; no browser is ever downloaded. A missing
Chromium is a failure, not a skip: ``tools/run-tests`` installs it.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "test-artifacts"
CHROMIUM = os.environ.get("MSK_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox", "--no-first-run", "--disable-quic", "--disable-sync",
    "--disable-background-networking", "--disable-component-update",
    "--disable-default-apps", "--disable-extensions",
    # WebGL without a GPU: ANGLE on SwiftShader
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    # ...but composite the page in software, as Chrome does on a machine without a usable GPU.
    # Left on SwiftShader, headless compositing reads every frame back through a Vulkan
    # finish: ~100 ms a frame whenever anything changes, which alone doubled pen-up -> redraw
    # (292 -> 87 ms median, benchmarks/bench_widget.py, 2026-12-14).
    "--disable-gpu-compositing",
]
SERVER_START_TIMEOUT = 120


@dataclass
class Server:
    kind: str
    base: str
    token: str
    root: Path
    proc: subprocess.Popen
    log: Path
    extra: dict = field(default_factory=dict)

    def url(self, path: str) -> str:
        sep = "&" if "?" in path else "?"
        return f"{self.base}/{path.lstrip('/')}{sep}token={self.token}"

    def log_tail(self, n: int = 30) -> str:
        try:
            return "".join(self.log.read_text(errors="replace").splitlines(True)[-n:])
        except OSError:
            return "(no server log)"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _isolated_env(work: Path) -> dict:
    env = dict(os.environ)
    for key, sub in [("JUPYTER_CONFIG_DIR", "cfg"), ("JUPYTER_DATA_DIR", "data"),
                     ("JUPYTER_RUNTIME_DIR", "runtime"), ("IPYTHONDIR", "ipython"),
                     ("JUPYTERLAB_SETTINGS_DIR", "lab-settings"),
                     ("JUPYTERLAB_WORKSPACES_DIR", "lab-workspaces")]:
        (work / sub).mkdir(parents=True, exist_ok=True)
        env[key] = str(work / sub)
    env["JUPYTER_PLATFORM_DIRS"] = "1"
    env.pop("JUPYTER_TOKEN", None)
    # No "check for news/updates?" notification in the page.
    note = work / "lab-settings" / "@jupyterlab" / "apputils-extension"
    note.mkdir(parents=True, exist_ok=True)
    (note / "notification.jupyterlab-settings").write_text(
        json.dumps({"fetchNews": "false", "checkForUpdates": False}))
    return env


def _start(kind: str, cmd: list, ready_path: str, work: Path, token: str, port: int,
           env: dict) -> Server:
    log = work / f"{kind}-server.log"
    with open(log, "w") as logf:
        proc = subprocess.Popen(cmd, cwd=work / "notebooks", env=env, stdout=logf,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
    server = Server(kind, f"http://127.0.0.1:{port}", token, work / "notebooks", proc, log)
    deadline = time.monotonic() + SERVER_START_TIMEOUT
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"{kind} server exited with code {proc.returncode}:\n"
                               f"{server.log_tail()}")
        try:
            with urllib.request.urlopen(server.url(ready_path), timeout=3) as r:
                if r.status == 200:
                    return server
        except Exception:
            time.sleep(0.3)
    _stop(server)
    raise RuntimeError(f"{kind} server not ready after {SERVER_START_TIMEOUT} s:\n{server.log_tail()}")


def _stop(server: Server) -> None:
    proc = server.proc
    if proc.poll() is None:
        # The server was started in its own session: its group holds it and its kernels.
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)


def _workdir(tmp_path_factory, name: str) -> Path:
    work = tmp_path_factory.mktemp(name)
    shutil.copytree(REPO / "notebooks", work / "notebooks",
                    ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    return work


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS


@pytest.fixture(scope="session")
def chromium_path() -> str:
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        pytest.fail(f"Debian Chromium not found at {CHROMIUM}: the browser tests need it. "
                    "Install it with `apt-get update && apt-get install -y chromium "
                    "fonts-dejavu-core` (tools/run-tests does this), or set MSK_CHROMIUM.",
                    pytrace=False)
    return CHROMIUM


@pytest.fixture(scope="session")
def browser(chromium_path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=chromium_path, headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@contextmanager
def _page(browser, scale: float):
    """A fresh page (own context, ``scale`` device pixels per CSS pixel) that records
    console errors in ``page.msk_console``."""
    context = browser.new_context(viewport={"width": 1280, "height": 1000},
                                  device_scale_factor=scale)
    p = context.new_page()
    p.set_default_timeout(60_000)
    messages = []
    p.on("console", lambda m: messages.append(f"{m.type}: {m.text}")
         if m.type in ("error", "warning") else None)
    p.on("pageerror", lambda e: messages.append(f"pageerror: {e} | {(e.stack or '')[:600]}"))
    p.msk_console = messages
    try:
        yield p
    finally:
        context.close()


@pytest.fixture
def page(browser):
    with _page(browser, 1) as p:
        yield p


@pytest.fixture
def hidpi_page(browser):
    """As ``page``, on a HiDPI screen (2 device pixels per CSS pixel, as most laptops)."""
    with _page(browser, 2) as p:
        yield p


def start_jupyter(app: str, work: Path):
    """Start ``jupyter lab`` or ``jupyter notebook`` serving ``work/notebooks`` on 127.0.0.1
    with a random port and token, the app exposed in the page (for Run All)."""
    token, port = os.urandom(16).hex(), _free_port()
    bindir = Path(sys.executable).parent
    cmd = [str(bindir / "jupyter"), app, "--no-browser", "--allow-root",
           "--expose-app-in-browser", "--ip=127.0.0.1", f"--port={port}",
           f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={work / 'notebooks'}",
           "--ServerApp.port_retries=0"]
    if app == "lab":
        cmd += ["--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
                "--LabApp.news_url=None"]
    return _start(app, cmd, "api/status", work, token, port, _isolated_env(work))


@contextmanager
def _serving(server):
    """Yield a started server; stop it afterwards, whatever happened."""
    try:
        yield server
    finally:
        _stop(server)


@pytest.fixture(scope="module")
def lab_server(tmp_path_factory):
    with _serving(start_jupyter("lab", _workdir(tmp_path_factory, "lab"))) as server:
        yield server


@pytest.fixture(scope="module")
def notebook_server(tmp_path_factory):
    """Notebook 7 (``jupyter notebook``) on 127.0.0.1, app exposed for Run All."""
    with _serving(start_jupyter("notebook", _workdir(tmp_path_factory, "nb7"))) as server:
        yield server


@pytest.fixture(scope="module")
def voila_server(tmp_path_factory):
    work = _workdir(tmp_path_factory, "voila")
    token, port = os.urandom(16).hex(), _free_port()
    bindir = Path(sys.executable).parent
    cmd = [str(bindir / "voila"), "quickstart.ipynb", "--no-browser", "--Voila.ip=127.0.0.1",
           f"--port={port}", f"--Voila.root_dir={work / 'notebooks'}",
           f"--Voila.connection_dir_root={work / 'notebooks'}",
           f"--Voila.token={token}"]
    with _serving(_start("voila", cmd, "voila/static/voila.js", work, token, port,
                         _isolated_env(work))) as server:
        yield server
