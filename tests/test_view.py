"""pass.html, the 3-D view: what it holds (checked against MuJoCo and report.json), and the page
itself in a real browser (Debian's chromium driven by playwright, the network blocked).

The run is seam 2 with its simulated seam-deviation limit lowered to 0.5 um, so the seam
check fails at some welding samples (their seam samples must be red) and passes at others.
Screenshots go to ``$DUALWELD_TEST_ARTIFACTS/pass_html`` when that is set, else to pytest's tmp.
"""
from __future__ import annotations

import csv
import json
import os
import re
import shutil
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest

from dualweld_sim import pipeline, resources, scene
from dualweld_sim.view import read_view_data

CHROMIUM = Path("/usr/bin/chromium")
#: Chromium on software WebGL (SwiftShader); software compositing as Chromium chooses itself
#: on a machine without a GPU (compositing through SwiftShader measured 5 frames/s for a bare
#: clear loop here, against 50 with it off)
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-gpu-compositing"]
VIEWPORT = {"width": 960, "height": 540}
#: the lowered limit (mm): the simulated tip is 0.1-1 um off the seam while welding
SEAM_LIMIT_MM = 0.0005


@pytest.fixture(scope="module")
def failing_run(tmp_path_factory):
    """Seam 2 with max_seam_deviation_mm = 0.0005, run without video and plots."""
    tmp = tmp_path_factory.mktemp("view")
    text = resources.bundled_scene("zhang2012_seam2").read_text(encoding="utf-8")
    text, n = re.subn(r"(?m)^max_seam_deviation_mm = .*$",
                      f"max_seam_deviation_mm = {SEAM_LIMIT_MM}", text)
    assert n == 1
    path = tmp / "seam2_tight.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp / "out"
    sc = scene.load(str(path))
    res = pipeline.run(sc, out, video=False, plots=False, progress=False)
    return res, out


@pytest.fixture(scope="module")
def run_model(failing_run):
    """The run's own compiled model, rebuilt (model.xml rounds body positions to ~3 um, too
    coarse for a 0.5 um limit)."""
    return pipeline.build_cell_model(scene.load("zhang2012_seam2"))[1]


def _table(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_page_is_small_fast_and_self_contained(failing_run, tmp_path_factory):
    """At most 3 MB, written in at most 2 s (recorded in size.json beside a bare load of
    model.xml), and nothing in it points outside the file."""
    res, out = failing_run
    page = (out / "pass.html").read_text(encoding="utf-8")
    size = (out / "pass.html").stat().st_size
    t0 = time.perf_counter()
    mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    load_s = time.perf_counter() - t0
    (_artifacts(tmp_path_factory) / "size.json").write_text(json.dumps(
        {"pass_html_bytes": size, "html_s": res.timings["html_s"], "model_xml_load_s": load_s},
        indent=1))
    assert size <= 3e6, size
    assert res.timings["html_s"] <= 2.0, res.timings
    # nothing to fetch: no src/href to anything but data:, no fetch/XHR, a CSP forbidding it
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:)""", page)
    assert "default-src 'none'" in page
    for word in ("fetch(", "XMLHttpRequest", "WebSocket(", "import("):
        assert word not in page.split('<script id="dw-data"')[0], word


def test_page_data_matches_the_model_and_the_report(failing_run):
    """Frames are sim.csv's joints, the seam is seam.csv's, each sampled check's worst value
    is report.json's, and its failing spans exist exactly when the check failed."""
    res, out = failing_run
    d = read_view_data(out / "pass.html")
    a = d["arrays"]
    model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    assert d["model"]["nq"] == model.nq
    _, sim = _table(out / "sim.csv")
    assert a["qpos"].shape == (len(sim), model.nq)   # seam 2: 6075 samples, not thinned
    np.testing.assert_allclose(a["t"], sim[:, 0], atol=1e-5)
    np.testing.assert_allclose(a["qpos"], sim[:, 1:], atol=1e-6)
    seam = np.loadtxt(out / "seam.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(a["seam_p"], seam[:, 1:4], atol=1e-7)
    assert {g["label"].split(" ·")[0] for g in d["model"]["geoms"]} >= {
        "r1/link2", "r2/link4", "torch", "gripper", "pipe", "world"}
    report = json.loads((out / "report.json").read_text())
    by_name = {c["name"]: c for c in report["checks"]}
    sampled = [c for c in d["checks"] if "series" in c]
    assert {c["name"] for c in sampled} >= {"seam_deviation", "joint_speed", "collisions",
                                            "clearance_self_r2"}
    for c in sampled:
        v = a["check_" + c["series"]].astype(float)
        worst = np.nanmin(v) if c["lower_bound"] else np.nanmax(v)
        assert worst == pytest.approx(by_name[c["name"]]["value"], rel=1e-5, abs=1e-9), c["name"]
        assert bool(c["spans"]) == (not by_name[c["name"]]["passed"]), c["name"]
    assert not by_name["seam_deviation"]["passed"] and report["passed"] is False


def test_red_seam_samples_are_those_mujoco_puts_off_the_seam(failing_run, run_model):
    """Replay sim.csv in MuJoCo: the seam samples whose torch tip is more than the limit off
    the seam point (work_frame) are exactly the page's failing (red) ones."""
    _, out = failing_run
    d = read_view_data(out / "pass.html")
    model = run_model
    data = mujoco.MjData(model)
    _, sim = _table(out / "sim.csv")
    seam = np.loadtxt(out / "seam.csv", delimiter=",", skiprows=1)
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "torch_tip")
    wf = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "work_frame")
    row = np.searchsorted(sim[:, 0], seam[:, 0] - 1e-9)   # the sample that welds each point
    assert np.allclose(sim[row, 0], seam[:, 0], atol=1e-9)
    dev = np.empty(len(seam))
    for k, i in enumerate(row):
        data.qpos[:] = sim[i, 1:]
        mujoco.mj_kinematics(model, data)
        R = data.site_xmat[wf].reshape(3, 3)
        dev[k] = np.linalg.norm(data.site_xpos[tip] - (R @ seam[k, 1:4] + data.site_xpos[wf]))
    # sim.csv keeps 10 digits; leave out points within 1 nm of the limit
    clear = np.abs(dev - SEAM_LIMIT_MM * 1e-3) > 1e-9
    red = d["arrays"]["seam_fail"] != 0
    off = dev > SEAM_LIMIT_MM * 1e-3
    assert 0 < off.sum() < len(seam)
    assert np.array_equal(red[clear], off[clear])


# ------------------------------------------------------------------------------- the browser

def _playwright():
    if not CHROMIUM.exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (Debian: apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed (pip install -e '.[test]')")
    return sync_playwright


def _artifacts(tmp_path_factory) -> Path:
    base = os.environ.get("DUALWELD_TEST_ARTIFACTS")
    d = Path(base) / "pass_html" if base else tmp_path_factory.mktemp("pass_html_artifacts")
    d.mkdir(parents=True, exist_ok=True)
    return d


def _png(data: bytes) -> np.ndarray:
    import imageio.v3 as iio

    return iio.imread(data)[..., :3].astype(int)


@pytest.fixture(scope="module")
def browser_page(failing_run, tmp_path_factory):
    """The page opened from disk in headless Chromium, every non-file request aborted."""
    sync_playwright = _playwright()
    _, out = failing_run
    art = _artifacts(tmp_path_factory)
    shutil.copy(out / "pass.html", art / "pass.html")
    blocked, requests, errors = [], [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        page = browser.new_page(viewport=VIEWPORT)
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: requests.append(r.url))

        def route(r):
            if r.request.url.startswith("file://"):
                r.continue_()
            else:
                blocked.append(r.request.url)
                r.abort()

        page.route("**/*", route)
        page.goto((out / "pass.html").resolve().as_uri())
        page.wait_for_selector("body[data-ready='1']", state="attached", timeout=60_000)
        yield {"page": page, "browser": browser, "blocked": blocked, "requests": requests,
               "errors": errors, "art": art, "out": out}
        browser.close()


def _shot(bp, name: str) -> np.ndarray:
    """The whole page saved as an artifact; returns the canvas part as RGB (canvas pixels)."""
    png = bp["page"].screenshot()
    (bp["art"] / f"{name}.png").write_bytes(png)
    x, y, w, h = (int(round(c)) for c in bp["page"].evaluate("window.dualweldView.canvasRect()"))
    return _png(png)[y:y + h, x:x + w]


def test_browser_draws_the_cell_and_the_timeline_moves_it(browser_page):
    bp = browser_page
    page = bp["page"]
    v = "window.dualweldView"
    duration = page.evaluate(f"{v}.duration")
    _, table = _table(bp["out"] / "sim.csv")            # the page plays the simulated pass
    assert duration == pytest.approx(float(table[-1, 0]), abs=0.01)
    pics = {}
    for t in (2.0, 15.0, 45.0):
        page.evaluate(f"{v}.setTime({t})")
        pics[t] = _shot(bp, f"mp4_view_t{t:04.1f}s")
    for t, img in pics.items():
        flat = img.reshape(-1, 3)
        bg = np.median(flat, axis=0)
        differs = np.mean(np.abs(flat - bg).sum(axis=1) > 30)
        colours = len(np.unique(flat // 8, axis=0))
        assert differs > 0.3 and colours > 100 and flat.std(axis=0).mean() > 20, (t, differs,
                                                                                  colours)
        # the robots' orange (material rgba 0.93 0.55 0.10) is on screen
        orange = (flat[:, 0] > 150) & (flat[:, 1] > 60) & (flat[:, 1] < 150) & (flat[:, 2] < 60)
        assert orange.mean() > 0.02, t
    change = np.abs(pics[15.0] - pics[45.0]).sum(axis=2) > 30
    assert change.mean() > 0.02, change.mean()
    status = page.evaluate(f"{v}.statusAt(15.0)")
    assert any(s["name"] == "seam_deviation" and s["evaluated"] for s in status)
    for cam in page.evaluate(f"{v}.cameras"):
        assert page.evaluate(f"{v}.setCamera({json.dumps(cam)})")
        _shot(bp, "camera_" + cam.replace(" ", "_"))
    assert set(page.evaluate(f"{v}.cameras")) >= {"MP4 view", "torch close-up", "top", "r1",
                                                  "r2"}


def test_browser_kinematics_match_mujoco(browser_page, run_model):
    """The page's body poses (its own mj_kinematics from qpos) are MuJoCo's."""
    bp = browser_page
    model = run_model
    data = mujoco.MjData(model)
    _, sim = _table(bp["out"] / "sim.csv")
    for i in (0, 1500, 4100):
        poses = np.array(bp["page"].evaluate(f"window.dualweldView.bodyPoses({sim[i, 0]})"))
        data.qpos[:] = sim[i, 1:]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(poses[:, :3], data.xpos, atol=2e-6)
        sign = np.sign(np.sum(poses[:, 3:] * data.xquat, axis=1))[:, None]
        np.testing.assert_allclose(poses[:, 3:] * sign, data.xquat, atol=2e-6)


def test_browser_red_samples_and_jumps(browser_page, failing_run):
    bp = browser_page
    page = bp["page"]
    v = "window.dualweldView"
    d = read_view_data(bp["out"] / "pass.html")
    red = np.flatnonzero(d["arrays"]["seam_fail"])
    assert page.evaluate(f"{v}.redSampleCount") == len(red) > 0
    spans = page.evaluate(f"{v}.failSpans()")
    first = min(s[0] for s in spans if s[2] == "seam_deviation")
    page.evaluate(f"{v}.setTime({first}); {v}.setCamera('torch close-up')")
    img = _shot(bp, "failing_sample_close_up")
    status = {s["name"]: s for s in page.evaluate(f"{v}.statusAt({first})")}
    assert status["seam_deviation"]["failing"] and status["joint_speed"]["failing"] is False
    is_red = (img[..., 0] > 200) & (img[..., 1] < 70) & (img[..., 2] < 70)
    hits = 0
    for k in red[:: max(1, len(red) // 50)]:
        x, y = page.evaluate(f"{v}.projectSeam({int(k)})")
        xi, yi = int(round(x)), int(round(y))
        if 3 <= xi < img.shape[1] - 3 and 3 <= yi < img.shape[0] - 3:
            hits += bool(is_red[yi - 3:yi + 4, xi - 3:xi + 4].any())
    assert hits > 0 and is_red.sum() > 20, (hits, is_red.sum())


def test_browser_click_names_the_geom(browser_page):
    page = browser_page["page"]
    v = "window.dualweldView"
    page.evaluate(f"{v}.setTime(10); {v}.setCamera('r2')")
    x, y = page.evaluate(f"{v}.projectBody('r2/link2')")
    label = page.evaluate(f"{v}.pickAt({x}, {y})")
    assert label.startswith("r2/"), label
    assert page.text_content("#dw-picked") == "clicked: " + label
    _shot(browser_page, "clicked_r2")


#: the frame-rate target on an idle machine (issue 16), and the floor kept on a busy one
FPS_TARGET, FPS_FLOOR_BUSY = 20.0, 3.0


def test_browser_plays_fast_enough_and_fetches_nothing(browser_page, tmp_path_factory):
    """Frames per second while playing (requestAnimationFrame callbacks over ~2 s), beside a
    bare WebGL clear loop in the same browser and the load average, all in fps.json. The
    target, 20 frames/s, holds on an idle machine (load average below the core count); on a
    shared one (here often 6-12 processes on 2 cores) SwiftShader's rate follows the CPU share
    it gets (9-29 frames/s measured for the same page), so only a floor is asserted."""
    bp = browser_page
    page = bp["page"]
    v = "window.dualweldView"
    page.evaluate(f"{v}.setCamera('MP4 view'); {v}.setTime(0); {v}.play()")
    page.wait_for_timeout(700)   # the motion resolution settles
    n0, t0 = page.evaluate(f"{v}.frameCount()"), time.perf_counter()
    page.wait_for_timeout(2000)
    fps = (page.evaluate(f"{v}.frameCount()") - n0) / (time.perf_counter() - t0)
    page.evaluate(f"{v}.pause()")
    bare = bp["browser"].new_page(viewport=VIEWPORT)
    bare.set_content("<canvas id=c style='width:100vw;height:100vh'></canvas><script>"
                     "const gl=document.getElementById('c').getContext('webgl2');let n=0;"
                     "window.count=()=>n;(function f(){n++;gl.clearColor(n%2,0,0,1);"
                     "gl.clear(gl.COLOR_BUFFER_BIT);requestAnimationFrame(f)})()</script>")
    bare.wait_for_timeout(500)
    b0, t0 = bare.evaluate("count()"), time.perf_counter()
    bare.wait_for_timeout(2000)
    bare_fps = (bare.evaluate("count()") - b0) / (time.perf_counter() - t0)
    bare.close()
    load = os.getloadavg()[0]
    busy = load > (os.cpu_count() or 1)
    record = {"fps": fps, "bare_webgl_fps": bare_fps, "load_average_1min": load,
              "cpus": os.cpu_count(), "viewport": VIEWPORT,
              "motion_scale": page.evaluate(f"{v}.motionScale()"),
              "draw_calls": page.evaluate(f"{v}.drawCalls()"), "args": CHROMIUM_ARGS}
    (bp["art"] / "fps.json").write_text(json.dumps(record, indent=1))
    print("pass.html:", record)
    assert fps >= (FPS_FLOOR_BUSY if busy else FPS_TARGET), record
    assert bp["blocked"] == [] and all(u.startswith("file://") for u in bp["requests"]), \
        (bp["blocked"], bp["requests"])
    assert bp["errors"] == [], bp["errors"]


def test_html_false_and_no_html_skip_the_page(tmp_path, monkeypatch):
    """``[output] html = false`` reads as OutputSpec.html False; ``--no-html`` reaches
    pipeline.run as html=False (and its absence as None: as the scene says)."""
    text = resources.bundled_scene("zhang2012_seam2").read_text(encoding="utf-8")
    assert scene.load("zhang2012_seam2").output.html is True
    path = tmp_path / "no_html.toml"
    path.write_text(re.sub(r"(?m)^\[output\]$", "[output]\nhtml = false", text), encoding="utf-8")
    assert scene.load(str(path)).output.html is False
    from dualweld_sim import cli

    seen = []

    def fake_run(sc, out, **kw):
        seen.append(kw["html"])
        raise SystemExit(0)

    monkeypatch.setattr(pipeline, "run", fake_run)
    for args, want in ((["--no-html"], False), ([], None)):
        with pytest.raises(SystemExit):
            cli.main(["run", str(path), "--out", str(tmp_path / "o"), *args])
        assert seen[-1] is want


# ------------------------------------------------------------------ a plan that failed

@pytest.fixture(scope="module")
def failed_plan_run(tmp_path_factory):
    """Seam 3 at seam 2's placement: the part robot cannot keep one joint branch along arc 1,
    so planning stops there (tests/test_hard_cases.py) and nothing is simulated."""
    tmp = tmp_path_factory.mktemp("view_failed")
    text = resources.bundled_scene("zhang2012_seam2").read_text(encoding="utf-8")
    text = text.replace("mitre = 2 ", "mitre = 3 ").replace("[-90.0, 0.0, 45.0]",
                                                            "[-90.0, 0.0, 75.0]")
    calib = resources.bundled_scene("zhang2012_seam2").parent / "zhang2012_calibration.csv"
    text = text.replace('"zhang2012_calibration.csv"', json.dumps(str(calib)))
    path = tmp / "seam3_at_seam2.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp / "out"
    res = pipeline.run(scene.load(str(path)), out, video=False, plots=False, progress=False)
    return res, out


def test_failed_plan_page_shows_the_motion_up_to_the_failure(failed_plan_run):
    res, out = failed_plan_run
    f = res.report["failure"]
    assert res.report["failed_checks"] == ["reach"] and f["segment"] == "weld_arc1"
    d = read_view_data(out / "pass.html")
    a = d["arrays"]
    _, traj = _table(out / "trajectory.csv")
    # the frames are the samples planned up to the failure, the planned joints as qpos
    assert a["t"][-1] == pytest.approx(traj[-1, 0], abs=1e-4) and a["t"][-1] < f["time_s"]
    model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    names = _table(out / "trajectory.csv")[0][1:]
    cols = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in names]
    stride = d["frames"]["stride"]
    np.testing.assert_allclose(a["qpos"][:, cols], traj[::stride, 1:][:len(a["qpos"])],
                               atol=1e-6)
    reach = next(c for c in d["checks"] if c["name"] == "reach")
    assert reach["passed"] is False and reach["spans"] == [[f["time_s"], f["time_s"]]]
    assert not d["passed"] and d["failed_checks"] == ["reach"]


def test_failed_plan_page_in_the_browser(failed_plan_run, browser_page):
    """The page of a failed plan opens without errors, draws the cell, and its reach check
    turns red at the failure's time, not before (a second page in the module's browser)."""
    res, out = failed_plan_run
    f = res.report["failure"]
    errors = []
    page = browser_page["browser"].new_page(viewport=VIEWPORT)
    try:
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file://")
                   else r.abort())
        page.goto((out / "pass.html").resolve().as_uri())
        page.wait_for_selector("body[data-ready='1']", state="attached", timeout=120_000)
        v = "window.dualweldView"
        before = {s["name"]: s for s in page.evaluate(f"{v}.statusAt({f['time_s'] - 1.0})")}
        at = {s["name"]: s for s in page.evaluate(f"{v}.statusAt({f['time_s']})")}
        assert before["reach"]["failing"] is False and at["reach"]["failing"] is True
        assert [s[2] for s in page.evaluate(f"{v}.failSpans()")].count("reach") == 1
        page.evaluate(f"{v}.setTime({f['time_s']})")
        png = page.screenshot()
        (browser_page["art"] / "failed_plan_at_failure.png").write_bytes(png)
        x, y, w, h = (int(round(c)) for c in page.evaluate(f"{v}.canvasRect()"))
        flat = _png(png)[y:y + h, x:x + w].reshape(-1, 3)
    finally:
        page.close()
    assert not errors, errors
    assert len(np.unique(flat // 8, axis=0)) > 100 and flat.std(axis=0).mean() > 20
