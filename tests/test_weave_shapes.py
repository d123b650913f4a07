"""Weave shapes (planning/weave.py: zigzag, sine, triangle, circle), their measurement from the
torch tip in the seam frame (checks/process.py), the weave planned in the two-robot cell for
random parameters, and a whole run measured from the SIMULATED tip with plots/weave.png."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from dualweld_sim import robots, scene as scene_mod
from dualweld_sim.cells.zhang2012.planner import plan_pass
from dualweld_sim.cells.zhang2012.planner.context import seam_model
from dualweld_sim.checks.evaluate import worst_joint
from dualweld_sim.checks.process import WeaveTrace, measure_weave
from dualweld_sim.planning.weave import SHAPES, Weave, WeaveSpec
from dualweld_sim.seams.base import resample_arclength

SCENES = Path(__file__).resolve().parents[1] / "scenes"
SHAPE = st.sampled_from(sorted(SHAPES))


@settings(max_examples=60, deadline=None)
@given(shape=SHAPE, A=st.floats(1e-4, 0.02), L=st.floats(5e-4, 0.2), fl=st.floats(0, 0.3),
       fc=st.floats(0, 0.2), fr=st.floats(0, 0.3))
def test_every_shape_is_periodic_bounded_and_centred_on_the_seam(shape, A, L, fl, fc, fr):
    w = Weave(shape, A, L, fl * L, fc * L, fr * L)
    s = np.linspace(0.0, 2 * L, 4001)
    x, y = w.offsets(s)
    assert np.all(np.abs(y) <= A * (1 + 1e-12))
    x0, y0 = w.offsets(np.array([0.0]))
    assert x0[0] == 0.0 and y0[0] == 0.0                      # starts on the seam point
    x1, y1 = w.offsets(s + L)
    assert np.allclose(x1, x, atol=1e-12 * L) and np.allclose(y1, y, atol=1e-12 * A)
    # the centre line is the seam: left and right mirror each other over a period
    a = w.sweep
    half = 2 * a + w.right + w.centre
    xl, yl = w.offsets(np.linspace(0, half, 501) + half)
    xr, yr = w.offsets(np.linspace(0, half, 501))
    if w.left == w.right:
        assert np.allclose(yl[1:-1], -yr[1:-1], atol=1e-12 * A)
    if shape in ("zigzag", "sine"):
        assert np.all(x == 0.0)
    elif shape == "triangle":   # out at twice the speed, back across: 0 <= x <= a
        assert np.all(x >= -1e-15) and np.all(x <= a * (1 + 1e-12))
        xm, _ = w.offsets(np.array([a + 0.5 * w.right, half + a + 0.5 * w.left]))
        assert np.allclose(xm, a)
    else:                       # on the circle of radius A centred A ahead of the seam point
        assert np.allclose((x - A) ** 2 + y ** 2, A ** 2, atol=1e-12 * A ** 2)


def _trace(w: Weave, v: float, dt: float, n_periods: int = 6, gain: float = 1.0
           ) -> WeaveTrace:
    t = np.arange(int(n_periods * w.wavelength / v / dt) + 1) * dt
    s = v * t
    x, y = w.offsets(s)
    return WeaveTrace(1, t, s, gain * y, np.zeros_like(s), x)


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_measurement_reads_the_scene_weave_and_catches_a_wrong_one(shape):
    spec = WeaveSpec(shape, 2e-3, 10e-3, None, 0.1, 0.05, 0.1)
    v, dt = 0.016, 0.01
    w = spec.at_speed(v)
    band = 1e-6
    m = measure_weave(_trace(w, v, dt), spec.amplitude, band, w.band_lengths(band))
    assert m.amplitude == pytest.approx(2e-3, rel=1e-3)
    assert m.wavelength == pytest.approx(10e-3, abs=v * dt)       # within a sample
    for got, goal in ((m.left, 0.1), (m.right, 0.1), (m.centre[m.centre > 0.025], 0.05)):
        assert len(got) >= 4 and np.abs(got - goal).max() <= dt * (1 + 1e-9)
    bigger = measure_weave(_trace(w, v, dt, gain=1.03), spec.amplitude, band)
    assert abs(bigger.amplitude / 2e-3 - 1) > 0.02            # 3 % too wide: seen
    longer = spec.at_speed(v * 1.03)                           # 3 % long wavelength: seen
    m2 = measure_weave(_trace(Weave(shape, 2e-3, 10.3e-3, 1.6e-3, 0.8e-3, 1.6e-3), v, dt),
                       spec.amplitude, band)
    assert abs(m2.wavelength / w.wavelength - 1) > 0.02
    assert longer.wavelength == pytest.approx(10e-3)           # (the wavelength is given)


def _scene(tmp_path, base: str, weave: str):
    p = tmp_path / "woven.toml"
    text = (SCENES / base).read_text().replace('calibration = "', f'calibration = "{SCENES}/')
    p.write_text(text + "\n" + weave)
    return scene_mod.load(p)


@settings(max_examples=4, deadline=None)
@given(shape=SHAPE, A=st.floats(0.5, 3.0), L=st.floats(6.0, 40.0), dl=st.floats(0.0, 0.1),
       dc=st.floats(0.0, 0.05), dr=st.floats(0.0, 0.1))
def test_random_weaves_keep_the_seam_at_the_centre_and_the_limits_or_say_why(
        tmp_path_factory, shape, A, L, dl, dc, dr):
    """Seam 1 woven at random (amplitude mm, wavelength mm, dwells s within the documented
    ranges): the planned tip, seen in the seam frame through both robots' forward kinematics,
    is the seam point plus exactly the weave's offsets; joint speeds are within the limits or
    the joint over them is named with its time; or planning stops naming the robot and cause."""
    weave = (f'[weave]\nshape = "{shape}"\namplitude_mm = {A}\nwavelength_mm = {L}\n'
             f'dwell_left_s = {dl}\ndwell_centre_s = {dc}\ndwell_right_s = {dr}\n')
    sc = _scene(tmp_path_factory.mktemp("w"), "zhang2012_seam1.toml", weave)
    arm = robots.get(sc.robot_model)
    try:
        plan = plan_pass(sc, arm)
    except Exception as exc:   # dwells that leave no room to sweep are refused as bad input
        assert "no time is left to sweep" in str(exc)
        return
    if plan.failure is not None:
        assert plan.failure.robot in ("r1", "r2") and plan.failure.cause in (
            "reach", "joint_range", "joint_speed", "singularity", "branch_jump")
        return
    w = plan.weld_index >= 0
    idx = plan.weld_index[w]
    T_tip = arm.fk(plan.q[w, :6]) @ sc.T_E1_T1
    T_u = sc.T_R1_R2 @ arm.fk(plan.q[w, 6:]) @ sc.T_E2_T2 @ sc.T_T2_u
    tip_u = np.einsum("nji,nj->ni", T_u[:, :3, :3], T_tip[:, :3, 3] - T_u[:, :3, 3])
    seam = seam_model(sc)
    i = 0
    spec = sc.weld.weave
    for k in sc.weld.arcs:
        g = next(g for g in plan.segments if g.name == f"weld_arc{k}")
        n = g.i1 - g.i0 + 1
        s = plan.seam_s[i:i + n]
        fr = resample_arclength(seam.arc(k), s_query=s)          # the seam itself
        m = (idx >= i) & (idx < i + n)
        d = np.einsum("nji,nj->ni", fr.rotations()[idx[m] - i], tip_u[m] - fr.p[idx[m] - i])
        x, y = spec.at_speed(sc.weld.speed).offsets(s[idx[m] - i])
        lat = plan.seam_lateral[idx[m]]
        lat_S = np.einsum("nji,nj->ni", fr.rotations()[idx[m] - i], lat)
        assert np.abs(d[:, 0] - x).max() < 1e-9                  # along the seam: the weave's x
        assert np.abs(d[:, 1:] - y[:, None] * lat_S[:, 1:]).max() < 1e-9  # across: its y
        i += n
    dt = sc.motion.dt
    v = np.abs(np.gradient(plan.q, dt, axis=0, edge_order=2)) / np.tile(arm.limits.max_speed, 2)
    names = tuple(f"r{1 + j // 6}/joint{1 + j % 6}" for j in range(12))
    detail = worst_joint(v, plan.t, names)
    j = int(np.argmax(v.max(axis=0)))
    assert f"worst: {names[j]} at" in detail
    assert ("over the limit" in detail) == bool(v.max() > 1.0)


@pytest.fixture(scope="module")
def woven_run(tmp_path_factory):
    """Seam 1 woven (circle), planned, simulated in MuJoCo and checked as a run does
    (pipeline.pass_data, checks.evaluate), plots/weave.png drawn: (checks, metrics, png)."""
    from dualweld_sim import cells, pipeline
    from dualweld_sim.checks.evaluate import evaluate
    from dualweld_sim.render.weave_plot import plot_weave

    tmp = tmp_path_factory.mktemp("run")
    sc = _scene(tmp, "zhang2012_seam1.toml",
                '[weave]\nshape = "circle"\namplitude_mm = 1.5\nwavelength_mm = 20.0\n'
                'dwell_left_s = 0.1\ndwell_centre_s = 0.05\ndwell_right_s = 0.1\n')
    kind = cells.get(sc.cell)
    cm = kind.build_model(sc)
    joints = kind.joints(sc)
    plan = kind.plan(sc, cm.model, lambda m: None)
    sim, q_sim, geo_p, geo_s = pipeline.simulate_pass(cm.model, joints.names, plan.t, plan.q,
                                                      {}, lambda m: None)
    pd = pipeline.pass_data(plan, joints, q_sim, geo_p, geo_s)
    checks, metrics = evaluate(pd, sc.limits, sim.contacts, sim.warnings, None)
    return {c.name: c for c in checks}, metrics, plot_weave(pd, tmp / "plots" / "weave.png")


def test_a_woven_run_measures_the_simulated_tip_and_plots_it(woven_run):
    checks, metrics, png = woven_run
    for name in ("weave_amplitude", "weave_wavelength", "weave_dwell"):
        assert checks[name].passed, checks[name]
    assert checks["weave_amplitude"].value <= 0.02
    assert checks["weave_dwell"].limit == pytest.approx(0.01)
    for arc in metrics["weave"]:
        assert arc["amplitude_mm"] == pytest.approx(1.5, rel=0.02)
        assert arc["wavelength_mm"] == pytest.approx(20.0, rel=0.02)
        assert arc["planned_amplitude_mm"] == pytest.approx(1.5, rel=1e-9)
        # the simulated tip is not the planned one: the amplitude read is its own
        assert arc["amplitude_mm"] != arc["planned_amplitude_mm"]
    assert "worst: r" in checks["joint_speed"].detail
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_positioner_cell_weaves_the_same_table():
    """[weave] in the robot + positioner cell: the weld targets are the helix points plus the
    weave's offsets, across the groove perpendicular to the tangent and the torch axis."""
    from dualweld_sim.cells.my2019_positioner.planner import _weld_targets, helix_of

    text = (SCENES / "my2019_fdv8_helix_slow.toml").read_text()
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "helix_woven.toml"
        p.write_text(text + '\n[weave]\nshape = "triangle"\namplitude_mm = 2.0\n'
                     'wavelength_mm = 8.0\ndwell_left_s = 0.1\n')
        sc = scene_mod.load(p)
    tg, tau, seam_p, seam_t, seam_n, process = _weld_targets(sc, sc.dt, sc.work_angle,
                                                             sc.travel_angle, None)
    helix = helix_of(sc)
    lat = process["seam_lateral"]
    xy = process["seam_weave"]
    centre = seam_p - xy[:, 1:2] * lat - xy[:, 0:1] * seam_t
    assert np.abs(centre - helix.position(tau)).max() < 1e-12       # the seam point, exactly
    assert np.abs(np.sum(lat * seam_t, axis=1)).max() < 1e-12
    assert np.abs(np.sum(lat * tg.F[:, :, 2], axis=1)).max() < 1e-12
    w = sc.weave.at_speed(float(np.linalg.norm(helix.velocity(0.0))))
    x, y = w.offsets(process["seam_s"])
    assert np.allclose(xy, np.stack([x, y], -1), atol=0) and np.abs(y).max() == 2e-3


@pytest.mark.parametrize("shape", ["zigzag", "sine", "triangle", "circle"])
def test_wavelength_measured_without_dwells_where_the_edge_falls_between_samples(shape):
    """No dwell: a triangle's (or zigzag's) vertex is hit only between samples, so the sampled
    peak stays below the set amplitude; the wavelength is still measured (within 0.1%) from the
    crossings of half the amplitude, at the steady speed."""
    from dualweld_sim.checks.process import WeaveTrace, measure_weave
    from dualweld_sim.planning.weave import WeaveSpec

    v, dt, L, A = 0.016, 0.01, 0.012, 0.002
    t = np.arange(0.0, 6.0, dt)
    s = v * t
    x, y = WeaveSpec(shape=shape, amplitude=A, wavelength=L, frequency=None).at_speed(v).offsets(s)
    tr = WeaveTrace(1, t, s, y, np.zeros_like(y), x)
    m = measure_weave(tr, A, 1e-6)
    assert abs(m.wavelength - L) / L < 1e-3, (shape, m.wavelength)
    assert m.amplitude <= A + 1e-12
