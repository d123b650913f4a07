"""The plots' units and legibility, read back from the matplotlib figures each plot saves.

Each test replaces ``plots._save`` with a recorder that draws the figure and takes down what
its axes show (data limits, the drawn data, titles, text boxes), so the numbers on the axes
are checked against the SI inputs: mm from m, deg from rad, lines broken where nothing was
welded, segment names whole and apart, accelerations on a readable axis.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.text import Text

from dualweld_sim import cells
from dualweld_sim.render import plots


def _snapshot(fig) -> dict:
    """What ``fig`` shows when it is saved: per visible axes its title, limits and lines (the
    data, 2-D or 3-D), and the window extents (pixels) of every visible text."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    axes = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        lines = []
        for ln in ax.get_lines():
            if not ln.get_visible():
                continue
            if hasattr(ln, "get_data_3d"):
                lines.append(tuple(np.array(v, dtype=float) for v in ln.get_data_3d()))
            else:
                lines.append(tuple(np.array(v, dtype=float) for v in ln.get_data()))
        entry = {"title": ax.get_title(), "xlim": ax.get_xlim(), "ylim": ax.get_ylim(),
                 "ylabel": ax.get_ylabel(), "lines": lines, "extent": ax.get_window_extent()}
        if hasattr(ax, "get_zlim"):
            entry["zlim"] = ax.get_zlim()
            entry["xlabel"], entry["zlabel"] = ax.get_xlabel(), ax.get_zlabel()
        axes.append(entry)
    texts = [(t.get_text(), t.get_window_extent(renderer), t)
             for t in fig.findobj(Text) if t.get_visible() and t.get_text()]
    # what is drawn besides legends: the title, and per axes its title, labels and the tick
    # labels in view (findobj also finds the labels of ticks outside the view)
    drawn = [fig._suptitle] if fig._suptitle is not None else []
    for ax in fig.axes:
        if ax.get_visible():
            drawn += [ax.title, ax.xaxis.label, ax.yaxis.label]
            (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
            drawn += [lb for lb in ax.get_xticklabels()
                      if lb.get_visible() and x0 <= lb.get_position()[0] <= x1]
            drawn += [lb for lb in ax.get_yticklabels()
                      if lb.get_visible() and y0 <= lb.get_position()[1] <= y1]
    labels = [(t.get_text(), t.get_window_extent(renderer)) for t in drawn if t.get_text()]
    return {"axes": axes, "texts": texts, "labels": labels, "bbox": fig.bbox}


@pytest.fixture
def saved(monkeypatch):
    """name -> snapshot of every figure the plot functions save (nothing is written)."""
    got: dict[str, dict] = {}

    def record(fig, out_path, dpi=110):
        got[out_path.name] = _snapshot(fig)
        return out_path

    monkeypatch.setattr(plots, "_save", record)
    return got


class _Out:
    def __init__(self, root):
        self.root = root

    def path(self, name):
        return self.root / name


def _two_weld_pass():
    """A synthetic two-arm pass: 0.1 s samples, welding in [3, 24] s and [37, 58] s (seam
    samples 0..210 and 211..421), nothing welded between. The work frame sits at
    (0.8, 0.1, 0.4) m in R1 and the torch tip 0.2 mm above each seam point."""
    t = np.round(np.arange(0.0, 61.0, 0.1), 10)
    weld = np.full(t.size, -1)
    w1 = (t >= 3.0) & (t <= 24.0)
    w2 = (t >= 37.0) & (t <= 58.0)
    weld[w1] = np.arange(w1.sum())
    weld[w2] = w1.sum() + np.arange(w2.sum())
    m = int(w1.sum() + w2.sum())
    s = np.linspace(0.0, 2 * np.pi, m)
    seam_p = np.c_[0.05 * np.cos(s), 0.05 * np.sin(s), np.zeros(m)]
    seam_n = np.tile([0.0, 0.0, 1.0], (m, 1))
    seam_t = np.c_[-np.sin(s), np.cos(s), np.zeros(m)]
    T_u = np.tile(np.eye(4), (t.size, 1, 1))
    T_u[:, :3, 3] = [0.8, 0.1, 0.4]
    tip = np.tile([0.8, 0.1, 0.45], (t.size, 1))
    on = weld >= 0
    tip[on] = seam_p[weld[on]] + T_u[on, :3, 3] + [0.0, 0.0, 0.2e-3]
    geo = SimpleNamespace(tip=tip, T_u=T_u, axis=np.tile([0.0, 0.0, -1.0], (t.size, 1)))
    pd = SimpleNamespace(t=t, weld_index=weld, seam_p=seam_p, seam_n=seam_n, seam_t=seam_t,
                         T_S_T1=np.eye(4), geo_plan=geo, geo_sim=geo)
    task = SimpleNamespace(limits=SimpleNamespace(max_seam_deviation=0.5e-3))
    return task, pd, tip, T_u


def test_tool_paths_are_plotted_in_mm(saved, tmp_path):
    """The two-arm cell's tool paths (m inside) show millimetres: the drawn x, y, z equal the
    torch tip and the work frame origin times 1000, and the axis limits hold them."""
    task, pd, tip, T_u = _two_weld_pass()
    cells.get("zhang2012").plots(task, None, pd, None, _Out(tmp_path))
    snap = saved["tool_paths.png"]["axes"][0]
    assert snap["xlabel"] == "x (mm)" and snap["zlabel"] == "z (mm)"
    torch, frame = snap["lines"][0], snap["lines"][1]
    for k in range(3):
        np.testing.assert_allclose(torch[k], tip[:, k] * 1e3, rtol=1e-12)
        np.testing.assert_allclose(frame[k], T_u[:, k, 3] * 1e3, rtol=1e-12)
    lo, hi = snap["xlim"]
    assert lo <= 750.0 and hi >= 850.0 and hi - lo < 200.0  # x 750..850 mm, not 7.5e5
    assert snap["zlim"][0] <= 400.0 <= 450.0 <= snap["zlim"][1]


def test_seam_deviation_is_in_mm_and_breaks_between_welds(saved, tmp_path):
    """seam_deviation.png: 0.2 mm at every welding sample, and no line drawn across the
    24-37 s air move (a NaN separates the two welds)."""
    task, pd, _, _ = _two_weld_pass()
    cells.get("zhang2012").plots(task, None, pd, None, _Out(tmp_path))
    ax = saved["seam_deviation.png"]["axes"][0]
    assert ax["ylabel"] == "deviation (mm)"
    x, y = ax["lines"][0]
    ok = np.isfinite(x) & np.isfinite(y)
    np.testing.assert_allclose(y[ok], 0.2, rtol=1e-6)
    assert ok.sum() == (pd.weld_index >= 0).sum()
    # every drawn piece lies within one weld: consecutive finite points are 0.1 s apart
    pieces = np.split(x, np.flatnonzero(~np.isfinite(x)))
    spans = [(p[np.isfinite(p)].min(), p[np.isfinite(p)].max()) for p in pieces
             if np.isfinite(p).any()]
    assert spans == [(pytest.approx(3.0), pytest.approx(24.0)),
                     (pytest.approx(37.0), pytest.approx(58.0))]
    limit = [ln for ln in ax["lines"][1:] if np.allclose(ln[1], 0.5)]
    assert limit, "the 0.5 mm limit line"


def test_break_at_gaps():
    t = np.array([0.0, 1.0, 2.0, 3.0, 20.0, 21.0, 22.0])
    tb, yb = plots.break_at_gaps(t, t * 2)
    np.testing.assert_array_equal(np.isnan(tb), [0, 0, 0, 0, 1, 0, 0, 0])
    np.testing.assert_array_equal(tb[~np.isnan(tb)], t)
    np.testing.assert_array_equal(yb[~np.isnan(yb)], t * 2)
    tu, yu = plots.break_at_gaps(t[:4], t[:4])
    np.testing.assert_array_equal(tu, t[:4])


def _joint_case():
    """Six joints over 10 s (rad): q_j = a_j sin(w t), limits +-pi, speeds 2 rad/s, and
    accelerations 50 rad/s^2, far above the peak a_j w^2."""
    t = np.linspace(0.0, 10.0, 1001)
    a = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    w = 1.0
    q = a * np.sin(w * t)[:, None]
    qd = a * w * np.cos(w * t)[:, None]
    qdd = -a * w * w * np.sin(w * t)[:, None]
    segs = [("approach_arc1", 0.0, 1.5), ("weld_arc1", 1.5, 4.0), ("retract_arc1", 4.0, 4.4),
            ("return_before_arc2", 4.4, 5.0), ("approach_arc2", 5.0, 5.3),
            ("weld_arc2", 5.3, 9.5), ("retract_arc2", 9.5, 9.99), ("return_home", 9.99, 10.0)]
    return t, a, w, q, qd, qdd, segs


def test_joint_plots_show_degrees_against_the_limits(saved, tmp_path):
    t, a, w, q, qd, qdd, segs = _joint_case()
    n = 6
    plots.plot_joints(t, q, [f"r1/joint{k + 1}" for k in range(n)], np.full(n, -np.pi),
                      np.full(n, np.pi), np.full(n, 2.0), tmp_path, "r1", "r1",
                      amax=np.full(n, 50.0), qd=qd, qdd=qdd, segments=segs)
    disp = saved["r1_displacement.png"]["axes"]
    vel = saved["r1_velocity.png"]["axes"]
    for j in range(n):
        curve = disp[j]["lines"][0]
        np.testing.assert_allclose(curve[1], np.rad2deg(q[:, j]), rtol=1e-12)
        lims = sorted(ln[1][0] for ln in disp[j]["lines"][1:3])
        assert lims == [pytest.approx(-180.0), pytest.approx(180.0)]
        assert disp[j]["ylim"][0] <= -180.0 and disp[j]["ylim"][1] >= 180.0
        assert disp[j]["ylabel"] == "angle (deg)"
        np.testing.assert_allclose(vel[j]["lines"][0][1], np.rad2deg(qd[:, j]), rtol=1e-12)
        assert vel[j]["ylabel"] == "velocity (deg/s)"


def test_accelerations_far_below_the_limit_are_zoomed_and_give_the_ratio(saved, tmp_path):
    """Peaks of 0.2-1.2 % of the limit: the axis fits the curve (it spans at most 2.5x the
    peak-to-peak range, instead of +-50 rad/s^2) and the title says the peak's percentage."""
    t, a, w, q, qd, qdd, segs = _joint_case()
    n = 6
    plots.plot_joints(t, q, [f"r1/joint{k + 1}" for k in range(n)], np.full(n, -np.pi),
                      np.full(n, np.pi), np.full(n, 2.0), tmp_path, "r1", "r1",
                      amax=np.full(n, 50.0), qd=qd, qdd=qdd, segments=segs)
    acc = saved["r1_acceleration.png"]["axes"]
    for j in range(n):
        y = acc[j]["lines"][0][1]
        np.testing.assert_allclose(y, np.rad2deg(qdd[:, j]), rtol=1e-12)
        y0, y1 = acc[j]["ylim"]
        assert y0 <= y.min() and y1 >= y.max()
        assert (y1 - y0) <= 2.5 * (y.max() - y.min())
        ratio = 100 * a[j] * w * w / 50.0
        assert f"peak {ratio:.2g} % of limit" in acc[j]["title"]
    # the velocities reach 5-30 % of 2 rad/s: zoomed too, ratio given
    vel = saved["r1_velocity.png"]["axes"]
    assert "peak 30 % of limit" in vel[5]["title"]


def test_segment_names_are_whole_apart_and_inside_the_figure(saved, tmp_path):
    t, a, w, q, qd, qdd, segs = _joint_case()
    n = 6
    plots.plot_joints(t, q, [f"r1/joint{k + 1}" for k in range(n)], np.full(n, -np.pi),
                      np.full(n, np.pi), np.full(n, 2.0), tmp_path, "r1", "r1",
                      amax=np.full(n, 50.0), segments=segs)
    for name in ("r1_displacement.png", "r1_velocity.png", "r1_acceleration.png"):
        snap = saved[name]
        names = {s for s, _, _ in segs}
        boxes = [(txt, ext) for txt, ext, _ in snap["texts"] if txt in names]
        assert sorted(txt for txt, _ in boxes) == sorted(names)  # each once, whole
        fig_box = snap["bbox"]
        for txt, ext in boxes:
            assert fig_box.x0 <= ext.x0 and ext.x1 <= fig_box.x1, txt
            assert fig_box.y0 <= ext.y0 and ext.y1 <= fig_box.y1, txt
        for i in range(len(boxes)):
            for k in range(i + 1, len(boxes)):
                assert not boxes[i][1].overlaps(boxes[k][1]), (boxes[i][0], boxes[k][0])
        # and apart from every other text (titles, tick labels)
        others = snap["labels"]
        for txt, ext in boxes:
            for o, oext in others:
                assert not ext.overlaps(oext), (txt, o)


def test_a_one_joint_figure_keeps_its_title_and_names_inside(saved, tmp_path):
    t, a, w, q, qd, qdd, segs = _joint_case()
    plots.plot_joints(t, q[:, :1], ["positioner/joint1"], [-np.pi], [np.pi], [2.0], tmp_path,
                      "positioner", "positioner (positioner rotation), planned", amax=[50.0],
                      segments=segs)
    for name in ("positioner_displacement.png", "positioner_acceleration.png"):
        snap = saved[name]
        box = snap["bbox"]
        for txt, ext in snap["labels"] + [(t_, e) for t_, e, _ in snap["texts"]
                                          if t_ in {s for s, _, _ in segs}]:
            assert box.x0 <= ext.x0 and ext.x1 <= box.x1 + 0.5, txt


def test_positioner_plots_units(saved, tmp_path):
    """The robot + positioner cell: the desired path in mm (m inside), the path error in m,
    the downhand deviation in degrees (rad inside)."""
    task, pd, _, _ = _two_weld_pass()
    m = len(pd.seam_p)
    seam_p = pd.seam_p + [1.0, 0.0, 0.2]
    pd.seam_p = seam_p
    tau = np.linspace(0.0, 1.0, m)
    plan = SimpleNamespace(seam_p=seam_p, detail=SimpleNamespace(seam_tau=tau))
    # the torch tip 0.2 mm off the seam, tilted 1 degree from the seam normal
    geo = pd.geo_sim
    on = pd.weld_index >= 0
    geo.tip[on] = seam_p[pd.weld_index[on]] + geo.T_u[on, :3, 3] + [0.0, 0.0, 0.2e-3]
    tilt = np.deg2rad(1.0)
    pd.seam_n = np.tile([np.sin(tilt), 0.0, np.cos(tilt)], (m, 1))
    pd.T_S_T1 = np.diag([1.0, -1.0, -1.0, 1.0])
    task = SimpleNamespace(seam=None, paper_kp=1.0, paper_dt=1e-3,
                           limits=SimpleNamespace(max_planned_seam_deviation=1e-3,
                                                  max_downhand_deviation=np.deg2rad(2.0)))
    cells.get("my2019_positioner").plots(task, plan, pd, SimpleNamespace(plot_data=None),
                                         _Out(tmp_path))
    path = saved["desired_path.png"]["axes"][0]
    for k in range(3):
        np.testing.assert_allclose(path["lines"][0][k], seam_p[:, k] * 1e3, rtol=1e-12)
    assert path["xlim"][0] <= 950.0 and path["xlim"][1] >= 1050.0
    err = saved["path_error.png"]["axes"][0]
    assert err["ylabel"] == "path error (m)"
    np.testing.assert_allclose(err["lines"][0][1], 0.2e-3, rtol=1e-6)
    down = saved["downhand_deviation.png"]["axes"][0]
    assert down["ylabel"] == "deviation (deg)"
    y = down["lines"][0][1]
    np.testing.assert_allclose(y[np.isfinite(y)], 1.0, rtol=1e-6)
