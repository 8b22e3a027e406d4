"""The browser test: ``robonav gui`` in a subprocess, driven by Debian's chromium (headless) through
Playwright. It binds loopback only, shows errors in the page and keeps serving, picks a goal by
clicking in the 3D view, and plans and executes an S4 goal with the rules agent until the result
panel says SUCCESS; the screenshot goes to the test's tmp output (and to docs/gui-screenshot.png
when ``ROBONAV_WRITE_SCREENSHOT=1``).

No browser is downloaded: chromium comes from Debian (``make test`` installs it). Without it the
test fails with a message saying how to install it; it is never skipped.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("ROBONAV_CHROMIUM", "/usr/bin/chromium")
REPO = Path(__file__).resolve().parents[2]
SCREENSHOT_DOC = REPO / "docs" / "gui-screenshot.png"
SCENARIO, SEED = "S4", 3
GOAL = (0.36, 0.64, 0.10)          # the paper's representative goal (S4 seed 3's goal 0)
CHROMIUM_ARGS = ["--no-sandbox", "--headless", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]

pytestmark = pytest.mark.timeout(300)


# --------------------------------------------------------------------------------- the server


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class GuiProcess:
    """``robonav gui`` as a subprocess; ``url`` is read from the line it prints when it listens."""

    def __init__(self, *args: str):
        env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen([sys.executable, "-m", "robonav.cli", "gui", *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True)
        self.lines: list[str] = []
        self.url: str | None = None
        self._ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            m = re.search(r"RoboNav-Arm GUI: (http://\S+)", line)
            if m:
                self.url = m.group(1)
                self._ready.set()
        self._ready.set()

    def wait_ready(self, timeout: float = 90.0) -> str:
        self._ready.wait(timeout)
        if self.url is None:
            raise AssertionError(f"robonav gui did not start (exit {self.proc.poll()}):\n" + "\n".join(self.lines))
        return self.url

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(10)
        return self.proc.returncode


def listening_addresses(port: int) -> list[str]:
    """Local addresses of the TCP sockets in LISTEN state on ``port`` (from /proc/net/tcp{,6})."""
    out = []
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            addr, p = fields[1].split(":")
            if int(p, 16) != port or fields[3] != "0A":
                continue
            raw = bytes.fromhex(addr)
            if v6:
                raw = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                out.append(socket.inet_ntop(socket.AF_INET6, raw))
            else:
                out.append(socket.inet_ntop(socket.AF_INET, raw[::-1]))
    return out


def non_loopback_addresses() -> list[str]:
    """This machine's own non-loopback addresses (IPv4 from the fib trie, global IPv6)."""
    addrs = set()
    trie = Path("/proc/net/fib_trie")
    if trie.exists():
        prev = None
        for line in trie.read_text().splitlines():
            if "/32 host LOCAL" in line and prev:
                addrs.add(prev)
            parts = line.split()
            if len(parts) >= 2 and parts[0] in ("|--", "+--"):
                prev = parts[1]
    inet6 = Path("/proc/net/if_inet6")
    if inet6.exists():
        for line in inet6.read_text().splitlines():
            hexaddr, _, _, scope = line.split()[:4]
            if scope == "00":     # global scope (link-local needs an interface)
                addrs.add(socket.inet_ntop(socket.AF_INET6, bytes.fromhex(hexaddr)))
    return sorted(a for a in addrs if not a.startswith("127.") and a != "::1")


def is_loopback(addr: str) -> bool:
    return addr.startswith("127.") or addr in ("::1", "::ffff:127.0.0.1")


# -------------------------------------------------------------------------------- the browser


@pytest.fixture(scope="module")
def chromium_path() -> str:
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        pytest.fail(f"{CHROMIUM} not found: the GUI browser test drives Debian's chromium; install it with "
                    "`make system-deps` (apt-get install chromium) or set ROBONAV_CHROMIUM", pytrace=False)
    return CHROMIUM


@pytest.fixture(scope="module")
def gui_server():
    port = free_port()
    gui = GuiProcess("--scenario", SCENARIO, "--seed", str(SEED), "--agent", "rules", "--port", str(port))
    try:
        url = gui.wait_ready()
        assert url == f"http://127.0.0.1:{port}", url
        yield gui, port
    finally:
        code = gui.stop()
        print(gui.output)
        assert code == 0, f"robonav gui exited with {code} on SIGTERM:\n{gui.output}"


@pytest.fixture(scope="module")
def page(chromium_path, gui_server, tmp_path_factory):
    from playwright.sync_api import sync_playwright

    gui, _ = gui_server
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(str(profile), executable_path=chromium_path, headless=True,
                                                   args=CHROMIUM_ARGS, viewport={"width": 1600, "height": 900})
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(gui.url)
        pg.get_by_role("button", name="Plan & execute").wait_for(timeout=60_000)
        pg.locator("#robonav-status", has_text="loaded").wait_for(timeout=60_000)
        pg.page_errors = errors
        yield pg
        ctx.close()


def close_notifications(pg) -> None:
    """Close the notices over the view (the software-WebGL notice, an earlier error's)."""
    buttons = pg.locator(".mantine-Notification-closeButton")
    for _ in range(10):
        if buttons.count() == 0:
            return
        try:
            buttons.first.click(timeout=2_000)
        except Exception:  # noqa: BLE001 - it closed itself meanwhile
            pass
        pg.wait_for_timeout(300)


def row_inputs(pg, label: str):
    """The text inputs of the control labelled ``label`` (a vector has several)."""
    return pg.locator(f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
                      "//input[not(@type='hidden')]")


def choose(pg, label: str, option: str) -> None:
    row_inputs(pg, label).first.click()
    pg.get_by_role("option", name=option, exact=True).click()


def set_text(pg, label: str, values) -> None:
    inputs = row_inputs(pg, label)
    for i, v in enumerate(values):
        box = inputs.nth(i)
        box.fill(str(v))
        box.press("Tab")


def status(pg) -> tuple[str, str]:
    s = pg.locator("#robonav-status")
    return s.get_attribute("data-kind"), s.inner_text()


def wait_status(pg, kinds: tuple[str, ...], timeout_s: float = 60.0) -> tuple[str, str]:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        kind, text = status(pg)
        if kind in kinds:
            return kind, text
        time.sleep(0.2)
    raise AssertionError(f"status stayed {status(pg)}")


# ---------------------------------------------------------------------------------- the tests


def test_binds_loopback_only(gui_server):
    gui, port = gui_server
    addrs = listening_addresses(port)
    assert addrs, f"nothing listens on port {port}"
    assert all(is_loopback(a) for a in addrs), f"robonav gui listens on {addrs}, not only on loopback"
    for addr in non_loopback_addresses():
        family = socket.AF_INET6 if ":" in addr else socket.AF_INET
        with socket.socket(family, socket.SOCK_STREAM) as s:
            s.settimeout(2.0)
            assert s.connect_ex((addr, port)) != 0, f"port {port} accepts connections on {addr}"
    with urllib.request.urlopen(gui.url, timeout=10) as r:     # and it serves the page on loopback
        assert r.status == 200 and b"<html" in r.read(2000).lower()


def test_an_error_shows_in_the_page_and_the_server_keeps_serving(page, gui_server):
    choose(page, "Source", "scene file")
    set_text(page, "Scene file", ["/nonexistent/scene.json"])
    page.get_by_role("button", name="Load scene").click()
    kind, text = wait_status(page, ("error",))
    assert "Error" in text and "nonexistent" in text, text
    # the same page goes on working: back to the scenario
    choose(page, "Source", "scenario")
    page.get_by_role("button", name="Load scene").click()
    kind, text = wait_status(page, ("ok",))
    assert f"{SCENARIO.lower()}" in text.lower(), text
    assert gui_server[0].proc.poll() is None


def test_a_scenario_of_mesh_objects_loads_and_shows(page):
    """S6's everyday objects are mesh objects (#12): drawn, and the page goes on (then back to S4)."""
    for name in ("S6", SCENARIO):
        choose(page, "Scenario", name)
        page.get_by_role("button", name="Load scene").click()
        page.locator("#robonav-status", has_text=f"{name.lower()}_seed{SEED}").or_(
            page.locator("#robonav-status[data-kind='error']")).wait_for(timeout=60_000)
        kind, text = status(page)
        assert kind == "ok" and "loaded" in text, text


def test_pick_the_goal_by_clicking_in_the_scene(page):
    page.get_by_role("button", name="Pick goal in 3D").click()
    page.get_by_role("button", name="Click in the 3D view (cancel)").wait_for(timeout=10_000)
    canvas = page.locator("canvas[data-engine^='three.js']").first
    box = canvas.bounding_box()
    canvas.click(position={"x": box["width"] / 2, "y": box["height"] * 0.6})
    page.locator("#robonav-status", has_text="Goal set 3 cm off").wait_for(timeout=20_000)
    x, y, z = (float(row_inputs(page, "Goal x y z [m]").nth(i).input_value()) for i in range(3))
    assert z >= 0.03 - 2e-4                                  # off the clicked surface (the floor at the least)
    assert -0.5 < x < 1.5 and -1.0 < y < 1.0, (x, y)         # where the view looks at the table
    assert row_inputs(page, "Scene goal").first.input_value() == "custom"


def test_plan_and_execute_an_s4_goal(page, gui_server, tmp_path):
    set_text(page, "Goal x y z [m]", GOAL)
    page.wait_for_timeout(500)
    values = tuple(float(row_inputs(page, "Goal x y z [m]").nth(i).input_value()) for i in range(3))
    assert values == pytest.approx(GOAL)
    t0 = time.monotonic()
    page.get_by_role("button", name="Plan & execute").click()
    result = page.locator("#robonav-result", has_text="Result:")
    deadline = time.monotonic() + 20.0
    while status(page)[0] != "busy" and not result.count():   # the worker took the job
        assert time.monotonic() < deadline, f"the run did not start: {status(page)}"
        time.sleep(0.1)
    # the page stays responsive while the agent works: the playback speed can be changed meanwhile
    choose(page, "Speed", "4x")
    result.wait_for(timeout=180_000)
    elapsed = time.monotonic() - t0
    text = result.inner_text()
    metrics = page.locator("#robonav-metrics").inner_text() if page.locator("#robonav-metrics").count() else ""
    assert result.get_attribute("data-success") == "true", f"{text}\n{metrics}\n{status(page)}\n{gui_server[0].output}"
    assert "Result: SUCCESS" in text
    # the robot is animated along the executed motion; wait for the playback to reach the end
    page.wait_for_function(
        "() => { const e = document.querySelector('#robonav-time');"
        " return e && Math.abs(parseFloat(e.dataset.t) - parseFloat(e.dataset.duration)) < 1e-3; }", timeout=60_000)
    duration = float(page.locator("#robonav-time").get_attribute("data-duration"))
    assert duration > 0.2
    # the decision trace and the clearance plot are filled
    trace = page.locator("#robonav-decisions").inner_text()
    assert "env" in trace and "plan" in trace and "done" in trace, trace
    page.locator("#robonav-clearance").wait_for(timeout=10_000)
    close_notifications(page)
    page.wait_for_timeout(1500)
    shot = tmp_path / "gui-s4.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 50_000
    if os.environ.get("ROBONAV_WRITE_SCREENSHOT") == "1":
        SCREENSHOT_DOC.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shot, SCREENSHOT_DOC)
    print(f"S4 run in the browser: {elapsed:.1f} s; screenshot {shot}")
    # the camera panel shows the last perception's image; its depth, then its mask, replace it on demand
    images = "() => Array.from(document.querySelectorAll('img')).map(i => i.src).filter(s => /^(data|blob):/.test(s))"
    shown = page.evaluate(images)
    assert shown, "no camera image in the panel"
    for kind in ("depth", "mask", "rgb"):
        choose(page, "Camera shows", kind)
        page.wait_for_function(f"(before) => ({images})().join() !== before.join()", arg=shown, timeout=15_000)
        shown = page.evaluate(images)
    # Reset clears the run and puts the robot back at the start
    page.get_by_role("button", name="Reset").click()
    page.locator("#robonav-result", has_text="No run yet").wait_for(timeout=20_000)
    assert page.locator("#robonav-time").count() == 0
    assert gui_server[0].proc.poll() is None
    assert not page.page_errors, page.page_errors
