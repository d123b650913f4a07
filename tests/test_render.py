"""Tests of dualweld_sim.render: MP4 rendering (tiny, offscreen) and the matplotlib plots."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses  # noqa: E402

import imageio.v2 as imageio  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from dualweld_sim.errors import InputError  # noqa: E402
from dualweld_sim.render import (BeadPath, Frames, Overlay, VideoSettings,  # noqa: E402
                                 default_progress, extract_frames, plot_joints, plot_series,
                                 plot_tool_paths, render_pass)
from dualweld_sim.render.video import (LINE_BELOW_PX, _Bead, _pixel_length,  # noqa: E402
                                        _simplify_polyline, make_renderer)

ARM_XML = """
<mujoco model="tiny_cell">
  <visual><global offwidth="64" offheight="48"/></visual>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    <geom type="plane" size="1 1 0.01" rgba="0.25 0.25 0.3 1"/>
    <camera name="weld_cam" pos="0.3 -0.9 0.7" xyaxes="1 0 0 0 0.6 0.8"/>
    <body name="table" pos="0.35 0 0.05">
      <joint name="turn" type="hinge" axis="0 0 1"/>
      <geom type="box" size="0.12 0.12 0.05" rgba="0.4 0.4 0.45 1"/>
      <site name="work_frame" pos="0 0 0.05"/>
    </body>
    <body name="link1" pos="-0.2 0 0.05">
      <joint name="j1" type="hinge" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 0.2 0 0.2" size="0.02" rgba="0.2 0.4 0.8 1"/>
      <body name="link2" pos="0.2 0 0.2">
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.015" rgba="0.9 0.9 0.2 1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

W, H, F = 160, 120, 10
SMALL = VideoSettings(width=W, height=H, fps=10, quality=5, bead_radius=0.012)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(ARM_XML)


def _traj(model, n=F):
    t = np.arange(n) / 10.0
    q = np.zeros((n, model.nq))
    q[:, 1] = np.linspace(0.0, 0.6, n)
    q[:, 2] = np.linspace(0.0, -0.4, n)
    return t, q


def _umask() -> int:
    from dualweld_sim.report.atomic import _UMASK

    assert _UMASK == int(next(line.split()[1] for line in open("/proc/self/status")
                              if line.startswith("Umask:")), 8)
    return _UMASK


def _seam(k=40):
    s = np.linspace(-0.1, 0.1, k)
    return np.stack([s, 0.05 * np.sin(20 * s), np.zeros(k)], axis=1)


def _read(path):
    with imageio.get_reader(path, format="FFMPEG") as r:
        return [np.asarray(f) for f in r]


def test_render_pass_writes_mp4(model, tmp_path):
    t, q = _traj(model)
    out = tmp_path / "pass.mp4"
    seen = []
    stats = render_pass(model, Frames(t, q), out,
                        bead=BeadPath(_seam(), count=np.linspace(0, 40, F)), settings=SMALL,
                        overlay=Overlay([[f"t = {x:.1f} s", "ok"] for x in t], ok=[True] * F),
                        progress=lambda i, n: seen.append((i, n)))
    assert out.is_file() and out.stat().st_size > 0
    frames = _read(out)
    assert len(frames) == F
    assert frames[0].shape == (H, W, 3)
    assert stats.frames == F and stats.seconds > 0 and stats.fps > 0
    assert seen[-1] == (F, F) and len(seen) == F
    # the model's offscreen buffer was enlarged to fit the frame
    assert model.vis.global_.offwidth >= W and model.vis.global_.offheight >= H
    assert [p.name for p in tmp_path.iterdir()] == ["pass.mp4"]

    stills = extract_frames(out, [0.0, 0.5, 99.0], tmp_path / "stills")
    assert len(stills) == 3 and all(p.is_file() and p.stat().st_size > 0 for p in stills)
    assert imageio.imread(stills[0]).shape == (H, W, 3)
    assert stills[2].name.endswith(f"f{F - 1:05d}.png")  # clamped to the last frame
    # readable like any file the user creates (mkstemp's 0600 would hide them from others)
    mode = 0o666 & ~_umask()
    assert all(p.stat().st_mode & 0o777 == mode for p in (out, *stills))


def test_bead_and_overlay_change_pixels(model, tmp_path):
    # two frames at the same pose: bead 0 points laid vs all laid; then the same with text
    t = np.array([0.0, 0.1])
    q = np.zeros((2, model.nq))
    seam = _seam()
    out = tmp_path / "bead.mp4"
    render_pass(model, Frames(t, q), out, bead=BeadPath(seam, count=np.array([0, len(seam)])),
                settings=SMALL)
    f0, f1 = _read(out)
    assert np.abs(f0.astype(int) - f1.astype(int)).sum(axis=2).astype(bool).sum() > 50

    out2 = tmp_path / "text.mp4"
    render_pass(model, Frames(t, q), out2,
                overlay=Overlay([[], ["CHECK FAILED", "clearance"]], ok=[True, False]),
                settings=SMALL)
    g0, g1 = _read(out2)
    diff = np.abs(g0.astype(int) - g1.astype(int)).sum(axis=2) > 30
    assert diff.sum() > 50
    assert diff[: H // 2].sum() > 0.9 * diff.sum()  # the text box is at the top left


def test_free_camera_and_moving_part(model, tmp_path):
    t, q = _traj(model, 3)
    q[:, 0] = [0.0, 0.5, 1.0]  # the table (and the bead on it) turns
    out = tmp_path / "free.mp4"
    st = render_pass(model, Frames(t, q), out, bead=BeadPath(_seam()),
                     settings=dataclasses.replace(SMALL, camera=None, lookat=(0.2, 0, 0.1)))
    assert st.frames == 3 and len(_read(out)) == 3


def test_bad_camera_raises_clearly_and_leaves_nothing(model, tmp_path):
    t, q = _traj(model, 3)
    out = tmp_path / "bad.mp4"
    with pytest.raises(InputError, match="no_such_cam"):
        render_pass(model, Frames(t, q), out,
                    settings=dataclasses.replace(SMALL, camera="no_such_cam"))
    with pytest.raises(InputError, match="qpos"):
        render_pass(model, Frames(t, q[:, :2]), out, settings=SMALL)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_failure_mid_render_removes_temp_file(model, tmp_path, exc):
    t, q = _traj(model, 6)
    out = tmp_path / "partial.mp4"
    out.write_bytes(b"old")

    def boom(i, n):
        if i == 3:
            raise exc("stop")

    with pytest.raises(exc):
        render_pass(model, Frames(t, q), out, settings=SMALL, progress=boom)
    assert [p.name for p in tmp_path.iterdir()] == ["partial.mp4"]
    assert out.read_bytes() == b"old"  # the previous file is untouched


def test_bead_decimation_never_overflows(model):
    pts = np.cumsum(np.random.default_rng(0).normal(size=(500, 3)) * 0.01, axis=0)
    bead = _Bead(model, "work_frame", pts, np.array([500.0]), 0.004, (1, 0, 0, 1))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 20)
    mujoco.mjv_updateScene(model, data, mujoco.MjvOption(), None, mujoco.MjvCamera(),
                           mujoco.mjtCatBit.mjCAT_ALL, scene)
    added = bead.add_to_scene(data, scene, 0, 480)
    assert 0 < added <= 20 and scene.ngeom <= scene.maxgeom


def test_simplify_polyline_and_partial_bead(model):
    line = np.stack([np.linspace(0, 1, 101), np.zeros(101), np.zeros(101)], axis=1)
    assert list(_simplify_polyline(line, 1e-6)) == [0, 100]
    bead = _Bead(model, "work_frame", line, np.array([50.5]), 0.004, (1, 0, 0, 1))
    poly = bead.local_polyline(50.5)
    np.testing.assert_allclose(poly[0], line[0])
    np.testing.assert_allclose(poly[-1], [0.495, 0, 0])
    assert len(bead.local_polyline(0)) == 0 and len(bead.local_polyline(1)) == 1


def _scene_at(model, distance: float):
    """A scene seen by a free camera ``distance`` m from the work frame (fovy 45 deg)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE,
                                                      "work_frame")]
    cam.distance, cam.azimuth, cam.elevation = distance, 90.0, -90.0  # looking straight down
    scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 200)
    mujoco.mjv_updateScene(model, data, mujoco.MjvOption(), None, cam,
                           mujoco.mjtCatBit.mjCAT_ALL, scene)
    return data, scene


def test_far_bead_segments_are_lines_of_the_tube_width_on_its_crest(model):
    """Seen from 20 m at 480 px, an 8 mm bead is 0.23 px across: lines of that width, lifted
    by the radius along the surface normal; from 0.3 m (12 px) capsules on the points."""
    pts = _seam()
    nrm = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    bead = _Bead(model, "work_frame", pts, np.array([len(pts)]), 0.004, (1, 0, 0, 1),
                 normals=nrm)
    data, scene = _scene_at(model, 20.0)
    base = scene.ngeom
    n = bead.add_to_scene(data, scene, 0, 480)
    geoms = [scene.geoms[base + j] for j in range(n)]
    assert n == len(bead.keep) - 1
    assert all(g.type == mujoco.mjtGeom.mjGEOM_LINE for g in geoms)
    cam = scene.camera[0]
    px = 2 * np.linalg.norm(np.asarray(cam.pos) - geoms[0].pos) * np.tan(np.deg2rad(22.5)) / 480
    assert geoms[0].size[0] == pytest.approx(2 * 0.004 / px, rel=0.02)
    z_site = data.site_xpos[bead.site_id][2]
    for g in geoms:  # the line runs from pos along the geom's z axis, on the crest
        assert g.pos[2] == pytest.approx(z_site + 0.004, abs=1e-6)  # float32
    data, scene = _scene_at(model, 0.3)
    base = scene.ngeom
    n = bead.add_to_scene(data, scene, 0, 480)
    assert LINE_BELOW_PX < 2 * 0.004 / (2 * 0.3 * np.tan(np.deg2rad(22.5)) / 480)
    assert all(scene.geoms[base + j].type == mujoco.mjtGeom.mjGEOM_CAPSULE for j in range(n))


def test_bead_tolerance_is_half_a_pixel_at_the_nearest_point(model):
    """The chord tolerance follows the camera: half a pixel, never finer than 0.1 radius nor
    coarser than the radius; the simplified polyline stays within it."""
    s = dataclasses.replace(SMALL, camera=None, distance=1.0, azimuth=90.0, elevation=-90.0)
    s = dataclasses.replace(s, lookat=(0.35, 0.0, 0.15))
    renderer = make_renderer(model, s)
    try:
        data = mujoco.MjData(model)
        from dualweld_sim.render.video import _resolve_camera

        cam = _resolve_camera(model, s)
        pts = _seam(400)
        bead = _Bead(model, "work_frame", pts, np.array([400.0]), s.bead_radius, (1, 0, 0, 1))
        q = np.zeros((3, model.nq))
        px = _pixel_length(model, data, renderer, cam, q, bead)
        nearest = np.linalg.norm(bead.world_points(data) - renderer.scene.camera[0].pos,
                                 axis=1).min()
        assert px == pytest.approx(2 * nearest * np.tan(np.deg2rad(22.5)) / H, rel=1e-6)
        for tol, want in ((0.5 * px, 0.5 * px), (1e-9, 0.1 * s.bead_radius), (1.0, s.bead_radius)):
            bead.simplify(tol)
            assert bead.tol == pytest.approx(min(max(want, 0.1 * s.bead_radius), s.bead_radius))
            kept = pts[bead.keep]
            seg = np.linalg.norm(np.diff(kept, axis=0), axis=1)
            assert len(bead.keep) >= 2 and np.all(seg > 0)
            # every dropped point lies within tol of the polyline of kept points
            for i in range(len(pts)):
                j = min(np.searchsorted(bead.keep, i, side="right") - 1, len(bead.keep) - 2)
                a, b = kept[j], kept[j + 1]
                u = np.clip((pts[i] - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
                assert np.linalg.norm(pts[i] - (a + u * (b - a))) <= bead.tol + 1e-12
    finally:
        renderer.close()


def test_a_given_renderer_is_reused_and_left_open(model, tmp_path):
    t, q = _traj(model, 4)
    r = make_renderer(model, SMALL)
    try:
        for name in ("a.mp4", "b.mp4"):
            render_pass(model, Frames(t, q), tmp_path / name, bead=BeadPath(_seam()),
                        settings=SMALL, renderer=r)
        a, b = _read(tmp_path / "a.mp4"), _read(tmp_path / "b.mp4")
        assert len(a) == len(b) == 4 and all(np.array_equal(x, y) for x, y in zip(a, b))
        r.update_scene(mujoco.MjData(model))  # still open
        with pytest.raises(InputError, match="renderer given"):
            render_pass(model, Frames(t, q), tmp_path / "c.mp4",
                        settings=dataclasses.replace(SMALL, width=W - 2), renderer=r)
    finally:
        r.close()


def test_bad_bead_normals_are_refused(model, tmp_path):
    t, q = _traj(model, 2)
    pts = _seam()
    with pytest.raises(InputError, match="bead_normals"):
        render_pass(model, Frames(t, q), tmp_path / "x.mp4",
                    bead=BeadPath(pts, normals=np.ones_like(pts)), settings=SMALL)
    with pytest.raises(InputError, match="without bead_points"):
        render_pass(model, Frames(t, q), tmp_path / "x.mp4",
                    bead=BeadPath(None, normals=np.ones((3, 3))), settings=SMALL)


def test_input_groups_check_themselves_and_against_the_pass(model, tmp_path):
    t, q = _traj(model, 4)
    with pytest.raises(InputError, match="with F = 4 rows"):
        Frames(t, q[:3])
    with pytest.raises(InputError, match="non-decreasing"):
        Frames(t[::-1], q)
    with pytest.raises(InputError, match="finite"):
        Frames(t, np.full_like(q, np.nan))
    fr = Frames(list(t), q.tolist())
    assert len(fr) == 4 and fr.qpos.shape == (4, model.nq) and fr.qpos.dtype == float
    assert fr.median_spacing() == pytest.approx(0.1) and Frames([0.0], q[:1]).median_spacing() == 0
    seam = _seam()
    with pytest.raises(InputError, match=r"bead_count must lie in \[0, 40\]"):
        BeadPath(seam, count=[0, 41, 2, 3])
    with pytest.raises(InputError, match=r"bead_points must be a finite \(K, 3\)"):
        BeadPath(seam[:, :2])
    path = BeadPath(seam)
    assert path.site == "work_frame" and list(path.counts(3)) == [40.0, 40.0, 40.0]
    with pytest.raises(InputError, match=r"bead_count must be a finite \(4,\) array"):
        render_pass(model, fr, tmp_path / "x.mp4", bead=BeadPath(seam, count=[1, 2, 3]),
                    settings=SMALL)
    with pytest.raises(InputError, match="bead site 'nowhere'"):
        render_pass(model, fr, tmp_path / "x.mp4", bead=BeadPath(seam, site="nowhere"),
                    settings=SMALL)
    ov = Overlay(["a\nb", None, ["c", "", "d\ne"], ("f",)], ok=np.array([1, 0, 1, 1]))
    assert ov.lines == (("a", "b"), (), ("c", "", "d", "e"), ("f",))
    assert ov.frame(1) == ((), False) and ov.frame(2)[1] is True
    assert Overlay(ok=[True] * 4).frame(3) == ((), True)
    with pytest.raises(InputError, match="overlay has 2 entries for 4 frames"):
        render_pass(model, fr, tmp_path / "x.mp4", overlay=Overlay([[], []]), settings=SMALL)
    with pytest.raises(InputError, match="overlay_ok has 3 entries for 4 frames"):
        render_pass(model, fr, tmp_path / "x.mp4", overlay=Overlay(ok=[True] * 3),
                    settings=SMALL)
    assert list(tmp_path.iterdir()) == []  # refused before any file is made


def test_default_progress_non_tty(capsys):
    cb = default_progress(20)
    for i in range(1, 21):
        cb(i, 20)
    err = capsys.readouterr().err.strip().splitlines()
    assert 5 <= len(err) <= 11 and "100%" in err[-1]


def test_plots_write_pngs(tmp_path):
    t = np.linspace(0, 4, 81)
    q = np.stack([0.3 * np.sin(t + k) for k in range(6)], axis=1)
    names = [f"J{k + 1}" for k in range(6)]
    lim = np.full(6, np.pi / 2)
    paths = plot_joints(t, q, names, -lim, lim, np.full(6, 1.0), tmp_path, "arm1", "Arm 1",
                        amax=np.full(6, 2.0),
                        segments=[("approach", 0, 1), ("weld arc 1", 1, 3), ("retract", 3, 4)])
    assert [p.name for p in paths] == ["arm1_displacement.png", "arm1_velocity.png",
                                       "arm1_acceleration.png"]
    p2 = plot_tool_paths({"arm 1": np.c_[t, np.sin(t), 0 * t] * 0.1,
                          "arm 2": np.c_[t, np.cos(t), t] * 0.1}, tmp_path / "paths.png", "paths")
    p3 = plot_series(t, {"position": 1e-6 + t * 1e-4, "zero": 0 * t}, tmp_path / "err.png",
                     "error (m)", "path error", logy=True, limit=2e-4)
    for p in [*paths, p2, p3]:
        assert p.is_file() and p.stat().st_size > 1000
        assert p.stat().st_mode & 0o777 == 0o666 & ~_umask()
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(x.name for x in tmp_path.iterdir()) == sorted(
        [p.name for p in paths] + ["paths.png", "err.png"])


# --------------------------------------------------------------------------------------------
# the pass overlay: status at the time, arc and speed, robot labels; the preview size


def test_overlay_status_is_what_has_failed_by_then():
    from dualweld_sim.render.pass_video import status_lines

    times = np.array([0.0, 1.0, 4.99, 5.0, 9.0, 20.0])
    got = status_lines(times, {"collisions": 5.0, "joint_speed": 9.0})
    assert [ok for _, ok in got] == [True, True, True, False, False, False]
    assert got[0][0] == "checks: all passing so far"
    assert got[3][0] == "failing so far: collisions (5.0 s)"
    assert got[5][0] == "failing so far: collisions (5.0 s), joint_speed (9.0 s)"
    # no worst time: failing from the start
    assert not status_lines(np.array([0.0]), {"mujoco_warnings": None})[0][1]
    assert all(ok for _, ok in status_lines(times, {}))


def test_weld_speed_at_each_sample():
    from types import SimpleNamespace

    from dualweld_sim.render.pass_video import weld_speed_at

    # 0.01 s samples; welding 0.5..1.5 s at 16 mm/s and 3..3.5 s at 8 mm/s
    t = np.round(np.arange(0.0, 4.0, 0.01), 10)
    w = np.full(t.size, -1)
    a, b = (t >= 0.5) & (t <= 1.5), (t >= 3.0) & (t <= 3.5)
    w[a] = np.arange(a.sum())
    w[b] = a.sum() + np.arange(b.sum())
    s1 = 0.016 * (t[a] - 0.5)
    s2 = 0.008 * (t[b] - 3.0)
    p = np.r_[np.c_[s1, 0 * s1, 0 * s1], np.c_[0.1 + 0 * s2, s2, 0 * s2]]
    plan = SimpleNamespace(weld_index=w, seam_p=p, seam_time=np.r_[t[a], t[b]])
    v = weld_speed_at(plan)
    np.testing.assert_allclose(v[a], 0.016, rtol=1e-6)
    np.testing.assert_allclose(v[b], 0.008, rtol=1e-6)
    assert np.all(v[w < 0] == 0.0)
    # woven (a zigzag of 2 mm across, 4 mm wavelength): the speed is the centre line's
    # (Plan.seam_s, restarting at each arc), not the woven point's
    y = np.r_[0.002 * np.sin(2 * np.pi * s1 / 0.004), 0.002 * np.sin(2 * np.pi * s2 / 0.004)]
    woven = SimpleNamespace(weld_index=w, seam_p=p + np.c_[0 * y, y, 0 * y],
                            seam_time=np.r_[t[a], t[b]], seam_s=np.r_[s1, s2])
    v = weld_speed_at(woven)
    np.testing.assert_allclose(v[a], 0.016, rtol=1e-6)
    np.testing.assert_allclose(v[b], 0.008, rtol=1e-6)
    plain = weld_speed_at(SimpleNamespace(weld_index=w, seam_p=woven.seam_p,
                                          seam_time=woven.seam_time))
    assert plain[a].max() > 0.03   # the woven point moves much faster than the travel


PROJECT_XML = """
<mujoco>
  <visual><global offwidth="160" offheight="120"/><headlight ambient="1 1 1"/></visual>
  <worldbody>
    <camera name="weld_cam" pos="0.3 -0.9 0.7" xyaxes="1 0 0 0 0.6 0.8"/>
    <geom type="sphere" pos="0.45 0.1 0.2" size="0.03" rgba="1 0 0 1"/>
  </worldbody>
</mujoco>
"""


def test_project_lands_on_the_rendered_point():
    """video.project (used for the robot labels) against MuJoCo's own rendering: a red
    sphere's pixel centroid."""
    from dualweld_sim.render.video import _pose, project

    m = mujoco.MjModel.from_xml_string(PROJECT_XML)
    d = mujoco.MjData(m)
    r = make_renderer(m, SMALL)
    try:
        _pose(m, d, d.qpos)
        r.update_scene(d, camera="weld_cam")
        img = r.render().astype(int)
        cam = mujoco.mjv_averageCamera(r.scene.camera[0], r.scene.camera[1])
        px = project(cam, np.array([[0.45, 0.1, 0.2]]), W, H)[0]
    finally:
        r.close()
    red = (img[..., 0] > 120) & (img[..., 1] < 60) & (img[..., 2] < 60)
    ys, xs = np.nonzero(red)
    assert red.sum() > 5
    assert abs(xs.mean() + 0.5 - px[0]) < 1.0 and abs(ys.mean() + 0.5 - px[1]) < 1.0


def test_robot_labels_and_badge_are_drawn(model, tmp_path):
    """A label on a body and the ARC ON badge change the frame where they are drawn."""
    t, q = _traj(model, 2)
    base = render_pass(model, Frames(t, q), tmp_path / "a.mp4", settings=SMALL,
                       overlay=Overlay([None, None]))
    assert base.frames == 2
    render_pass(model, Frames(t, q), tmp_path / "b.mp4", settings=SMALL,
                overlay=Overlay([None, None], labels=[("R1", "link2")],
                                badge=[None, "ARC ON"]))
    a, b = _read(tmp_path / "a.mp4"), _read(tmp_path / "b.mp4")
    diff = [np.abs(x.astype(int) - y.astype(int)).max(axis=2) > 60 for x, y in zip(a, b)]
    top_right = (slice(0, H // 5), slice(W // 2, W))
    assert not diff[0][top_right].any() and diff[1][top_right].any()  # the badge, frame 2
    assert diff[0].any()  # the label, frame 1
    with pytest.raises(InputError, match="nope"):
        render_pass(model, Frames(t, q), tmp_path / "c.mp4", settings=SMALL,
                    overlay=Overlay([None, None], labels=[("R9", "nope")]))


def test_preview_size():
    from dualweld_sim.render.pass_video import video_size

    assert video_size(960, 540, 30, False) == (960, 540, 30)
    assert video_size(960, 540, 30, True) == (480, 270, 10)
    assert video_size(1280, 720, 24, True) == (480, 270, 10)
    assert video_size(320, 180, 5, True) == (320, 180, 5)
