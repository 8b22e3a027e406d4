"""Browser tests of the operator's console (Playwright + Debian chromium, as tests/gui/test_browser.py):
a run streams its steps before it ends and Cancel stops the arm (record: cancelled, no contact);
the server-wide run limit; two tabs run different scenes at once without mixing; ``--open`` replays
a finished result file."""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import test_browser as tb

pytestmark = pytest.mark.timeout(420)
chromium_path = tb.chromium_path


def _browser(chromium_path, tmp_path_factory):
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    ctx = pw.chromium.launch_persistent_context(str(tmp_path_factory.mktemp("chromium-profile")),
                                                executable_path=chromium_path, headless=True,
                                                args=tb.CHROMIUM_ARGS, viewport={"width": 1600, "height": 900})
    return pw, ctx


def _open(ctx, url):
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(url)
    pg.get_by_role("button", name="Plan & execute").wait_for(timeout=60_000)
    pg.locator("#robonav-status", has_text="loaded").wait_for(timeout=60_000)
    pg.page_errors = errors
    return pg


def _server(*args):
    gui = tb.GuiProcess(*args, "--port", str(tb.free_port()))
    gui.wait_ready()
    return gui


def _stop(gui):
    code = gui.stop()
    assert code == 0, f"robonav gui exited with {code}:\n{gui.output}"


def test_a_streamed_run_shows_its_steps_and_cancel_stops_the_arm(chromium_path, tmp_path_factory):
    # paced to a tenth of real time: the ~6 s motion lasts about a minute, well past the checks before Cancel
    gui = _server("--scenario", "S4", "--seed", "3", "--agent", "rules", "--max-runs", "1", "--realtime", "0.1")
    pw, ctx = _browser(chromium_path, tmp_path_factory)
    try:
        other = _open(ctx, gui.url)     # a second tab, loaded before the run
        pg = _open(ctx, gui.url)
        pg.bring_to_front()
        tb.set_text(pg, "Goal x y z [m]", tb.GOAL)
        pg.wait_for_timeout(300)
        pg.get_by_role("button", name="Plan & execute").click()
        result = pg.locator("#robonav-result")
        # the decisions appear as they are taken, the perception and the arm while the run goes on
        pg.locator("#robonav-decisions", has_text="env").wait_for(timeout=120_000)
        pg.locator("#robonav-decisions", has_text="plan").wait_for(timeout=120_000)
        assert "Result:" not in result.inner_text()
        # a second tab meanwhile: the server's run limit (1 here) says no, clearly
        other.bring_to_front()          # a background tab runs no animation frames: Playwright waits on them
        other.get_by_role("button", name="Plan & execute").dispatch_event("click")
        other.locator("#robonav-status", has_text="its limit").wait_for(timeout=20_000)
        assert "No run yet" in other.locator("#robonav-result").inner_text()
        other.close()
        pg.bring_to_front()
        pg.wait_for_function("() => { const e = document.querySelector('#robonav-live');"
                             " return e && parseInt(e.dataset.samples) >= 10; }", timeout=120_000)
        live = pg.locator("#robonav-live")
        n1, t1 = int(live.get_attribute("data-samples")), float(live.get_attribute("data-t"))
        pg.wait_for_timeout(600)
        n2, t2 = int(live.get_attribute("data-samples")), float(live.get_attribute("data-t"))
        assert n2 > n1 and t2 > t1, (n1, n2, t1, t2)       # the arm moves, the plot grows
        assert "Result:" not in result.inner_text()
        # Cancel: the arm brakes, the record says cancelled, no contact
        pg.get_by_role("button", name="Cancel").click()
        result.filter(has_text="Result:").wait_for(timeout=60_000)
        text = pg.locator("#robonav-result").inner_text()
        assert result.get_attribute("data-success") == "false"
        assert "cancelled" in text, text
        # the agent log and the decisions table may be drawn a page update after the result
        pg.wait_for_function("() => document.body.innerText.includes('cancelled by the operator')"
                             " && document.body.innerText.includes('braked along the path')", timeout=30_000)
        metrics = pg.locator("#robonav-metrics").inner_text()
        assert "collided\tno" in metrics.replace("  ", "\t") or "collided no" in " ".join(metrics.split()), metrics
        duration = float(pg.locator("#robonav-time").get_attribute("data-duration"))
        assert duration < t2 + 5.0, (duration, t2)       # it stopped soon after the cancel
        assert not pg.page_errors, pg.page_errors
    finally:
        ctx.close()
        pw.stop()
        _stop(gui)


def test_two_tabs_run_different_scenes_at_once(chromium_path, tmp_path_factory):
    gui = _server("--scenario", "S1", "--seed", "0", "--agent", "rules", "--max-runs", "2")
    pw, ctx = _browser(chromium_path, tmp_path_factory)
    try:
        a, b = _open(ctx, gui.url), _open(ctx, gui.url)
        a.bring_to_front()
        tb.choose(a, "Scenario", "S3")
        a.get_by_role("button", name="Load scene").click()
        a.locator("#robonav-status", has_text="loaded").wait_for(timeout=60_000)
        a.wait_for_timeout(500)
        assert "S3" in a.locator("body").inner_text()
        b_info = b.locator("body").inner_text()
        assert "Loaded" in b_info and "(S1 seed 0)" in b_info and "(S3 seed 0)" not in b_info   # b kept its scene
        a.bring_to_front()
        a.get_by_role("button", name="Plan & execute").click()
        b.bring_to_front()
        b.get_by_role("button", name="Plan & execute").click()
        # both run at once: each shows its own live steps before either has finished
        for pg in (a, b):
            pg.locator("#robonav-decisions", has_text="env").wait_for(timeout=120_000)
        for pg in (a, b):
            pg.locator("#robonav-result", has_text="Result:").wait_for(timeout=240_000)
        for pg in (a, b):
            assert pg.locator("#robonav-result").get_attribute("data-success") == "true", pg.locator("body").inner_text()
        ra, rb = a.locator("#robonav-result").locator("xpath=..").inner_text(), b.locator("#robonav-result").locator("xpath=..").inner_text()
        assert "s3_seed0" in ra and "s1_seed0" in rb and "s1_seed0" not in ra and "s3_seed0" not in rb, (ra, rb)
        da, db = a.locator("#robonav-decisions").inner_text(), b.locator("#robonav-decisions").inner_text()
        assert "0 obstacles" in db and "0 obstacles" not in da, (da, db)   # S1 is empty, S3 is not
        assert not a.page_errors and not b.page_errors
    finally:
        ctx.close()
        pw.stop()
        _stop(gui)


def test_open_a_result_file_replays_it(chromium_path, tmp_path_factory, tmp_path):
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "robonav.cli", "run", "--scenario", "S3", "--seed", "0", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    record = json.loads((out / "result.json").read_text())
    span = record["executed"]["t"][-1] - record["executed"]["t"][0]
    gui = _server("--open", str(out / "result.json"))
    pw, ctx = _browser(chromium_path, tmp_path_factory)
    try:
        pg = ctx.new_page()
        pg.goto(gui.url)
        pg.locator("#robonav-result", has_text="Result: SUCCESS").wait_for(timeout=60_000)
        pg.locator("#robonav-status", has_text="Opened a finished run").wait_for(timeout=30_000)
        duration = float(pg.locator("#robonav-time").get_attribute("data-duration"))
        assert duration == pytest.approx(span, abs=0.05)
        trace = pg.locator("#robonav-decisions").inner_text()
        assert all(d["tool"] in trace for d in record["decisions"])
        goal = [float(pg.locator("xpath=//label[normalize-space()='Goal x y z [m]']/ancestor::div[contains(@class,"
                                 "'mantine-Flex-root')][1]//input[not(@type='hidden')]").nth(i).input_value())
                for i in range(3)]
        assert goal == pytest.approx(record["goal"], abs=1e-4)
        pg.wait_for_timeout(int(span * 1000) + 1500)        # it plays to the end
        t = float(pg.locator("#robonav-time").get_attribute("data-t"))
        assert t == pytest.approx(duration, abs=1e-3)
    finally:
        ctx.close()
        pw.stop()
        _stop(gui)


def _canvas_pixels(pg) -> np.ndarray:
    from PIL import Image

    box = pg.locator("canvas[data-engine^='three.js']").first.bounding_box()
    png = pg.screenshot(clip=box)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels whose colour differs by more than 24 levels in some channel."""
    return float(np.mean(np.max(np.abs(a - b), axis=2) > 24))


@pytest.mark.timeout(720)      # a pick, a whole run and five layer toggles on a shared 2-core machine
def test_a_surface_picked_goal_its_check_and_the_layer_toggles(chromium_path, tmp_path_factory):
    """Clicks put the goal 3 cm off the clicked surface (an object or the floor) along its normal;
    the page then shows its reachability and its clearance to the nearest object; after a run, the
    true objects, the occupancy belief and the envelopes each leave the view when unchecked and come
    back when checked again."""
    from robonav.gui import geometry as geo
    from robonav.world.scenarios import generate_scenario

    scene = generate_scenario("S4", 3)
    objects = {o.id: geo.object_dims(o) + (o.position,) for o in scene.objects}
    gui = _server("--scenario", "S4", "--seed", "3", "--agent", "rules", "--realtime", "4")
    pw, ctx = _browser(chromium_path, tmp_path_factory)
    try:
        pg = _open(ctx, gui.url)
        tb.close_notifications(pg)
        canvas = pg.locator("canvas[data-engine^='three.js']").first
        box = canvas.bounding_box()
        targets = []
        for fx, fy in ((0.5, 0.5), (0.46, 0.56), (0.54, 0.46)):
            pg.get_by_role("button", name="Pick goal in 3D").click()
            pg.locator("#robonav-status", has_text="Click a surface").wait_for(timeout=10_000)
            canvas.click(position={"x": box["width"] * fx, "y": box["height"] * fy})
            text = pg.locator("#robonav-status", has_text="Goal set").inner_text(timeout=20_000)
            m = re.search(r"off (the floor|object (\S+)) at", text)
            assert m, text
            goal = np.array([float(tb.row_inputs(pg, "Goal x y z [m]").nth(i).input_value()) for i in range(3)])
            if m.group(2) is None:
                assert goal[2] == pytest.approx(geo.PICK_STANDOFF_M, abs=2e-4), text
                targets.append("floor")
            else:
                shape, dims, yaw, pos = objects[m.group(2)]
                d = geo.point_obstacle_distance(goal, shape, dims, pos, yaw)
                assert d == pytest.approx(geo.PICK_STANDOFF_M, abs=1.5e-3), (text, d)
                targets.append(m.group(2))
            nearest = min(geo.point_obstacle_distance(goal, s, dm, p, y) for s, dm, y, p in objects.values())
            check = pg.locator("#robonav-goalcheck[data-state='done']")
            check.wait_for(timeout=60_000)
            assert float(check.get_attribute("data-clearance")) == pytest.approx(nearest, abs=1e-3)
            assert check.get_attribute("data-reachable") in ("0", "1")
            assert "IK solution" in check.inner_text(), check.inner_text()
        assert any(t != "floor" for t in targets), f"no click met an object: {targets}"
        print(f"picked surfaces: {targets}")

        # a run, then the layers
        tb.set_text(pg, "Goal x y z [m]", tb.GOAL)
        check = pg.locator("#robonav-goalcheck[data-state='done']", has_text="reachable: ")
        check.wait_for(timeout=60_000)
        assert check.get_attribute("data-reachable") == "1" and int(check.get_attribute("data-valid")) > 0
        pg.get_by_role("button", name="Plan & execute").click()
        pg.locator("#robonav-result", has_text="Result: SUCCESS").wait_for(timeout=300_000)
        pg.wait_for_function(
            "() => { const e = document.querySelector('#robonav-time');"
            " return e && Math.abs(parseFloat(e.dataset.t) - parseFloat(e.dataset.duration)) < 1e-3; }", timeout=120_000)
        tb.close_notifications(pg)
        note = pg.locator("#robonav-layers")
        note.wait_for(timeout=10_000)
        assert int(note.get_attribute("data-occupied")) + int(note.get_attribute("data-unknown")) > 0, note.inner_text()
        pg.mouse.move(5, 5)
        pg.wait_for_timeout(1000)
        # The pixel comparison of the five toggles runs on a developer machine only: in CI (a clean
        # clone on 2 loaded cores, software WebGL) the page once stopped answering a screenshot
        # for over 10 minutes during them. Picking, the goal check, the run and the belief counts
        # above are checked everywhere.
        toggled = () if os.environ.get("CI") else (
            "true objects", "occupancy belief", "inflated envelopes", "camera image", "moving paths")
        for layer in toggled:
            before = _canvas_pixels(pg)
            cb = tb.row_inputs(pg, layer).first
            cb.click()
            pg.wait_for_timeout(1200)
            off = _canvas_pixels(pg)
            cb.click()
            pg.wait_for_timeout(2500)
            again = _canvas_pixels(pg)
            print(f"layer {layer}: {100 * _changed(before, off):.2f} % of the view changed when off")
            restored = _changed(before, again)
            # a transparent layer (the envelopes) can come back drawn in another order: 1 %
            assert restored < 0.01, layer
            if layer in ("true objects", "occupancy belief", "inflated envelopes"):
                # a layer's own pixels (the belief's few boxes: about 0.2 % of the view), well
                # above the redraw noise between two identical views
                assert _changed(before, off) > max(0.001, 5 * restored), layer
        assert not pg.page_errors, pg.page_errors
    finally:
        ctx.close()
        pw.stop()
        _stop(gui)


def test_the_camera_trackers_tracks_are_drawn_while_the_arm_moves(chromium_path, tmp_path_factory):
    """S5: obstacles slide through the workspace; during execution the tracks layer shows what the
    camera tracker follows (volume at the predicted sweep's centre, predicted travel), with a speed."""
    from robonav.world.scenarios import generate_scenario

    goal = generate_scenario("S5", 0).goal(0).position
    gui = _server("--scenario", "S5", "--seed", "0", "--agent", "rules", "--realtime", "0.5")
    pw, ctx = _browser(chromium_path, tmp_path_factory)
    try:
        pg = _open(ctx, gui.url)
        pg.bring_to_front()
        tb.set_text(pg, "Goal x y z [m]", goal)
        pg.wait_for_timeout(300)
        pg.get_by_role("button", name="Plan & execute").click()
        pg.wait_for_function("() => { const e = document.querySelector('#robonav-tracks');"
                             " return e && parseInt(e.dataset.tracks) >= 1; }", timeout=180_000)
        note = pg.locator("#robonav-tracks").inner_text()
        assert "m/s" in note, note
        pg.locator("#robonav-result", has_text="Result:").wait_for(timeout=240_000)
        assert not pg.page_errors, pg.page_errors
    finally:
        ctx.close()
        pw.stop()
        _stop(gui)
