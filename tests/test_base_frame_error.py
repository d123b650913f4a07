"""A calibration error of Robot 2's base (``[robots] T_R1_R2_error_xyz_mm / _rpy_deg``): the
planner works with the calibrated T_R1_R2, the MuJoCo cell stands at the real base, so the
checks measure what the error does to the weld."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import pipeline, resources, scene
from dualweld_sim.errors import InputError


def _scene(tmp_path, extra: str):
    text = resources.bundled_scene("zhang2012_seam2").read_text(encoding="utf-8")
    calib = resources.bundled_scene("zhang2012_seam2").parent / "zhang2012_calibration.csv"
    text = text.replace('"zhang2012_calibration.csv"', f'"{calib}"')
    text = text.replace("[robots]\n", "[robots]\n" + extra + "\n", 1)
    p = tmp_path / "s2_err.toml"
    p.write_text(text, encoding="utf-8")
    return scene.load(str(p))


def test_a_translation_error_moves_the_seam_by_exactly_that_much(tmp_path):
    """R2 (and the pipe it holds) 0.5 mm off along x of R1: the planned joints, run in the
    real cell, put the torch tip 0.5 mm from the seam at every welding sample; downhand and the
    torch angle do not change (a pure translation), and the plan is the error-free one."""
    sc = _scene(tmp_path, "T_R1_R2_error_xyz_mm = [0.5, 0.0, 0.0]")
    ref = scene.load("zhang2012_seam2")
    np.testing.assert_allclose(sc.T_R1_R2, ref.T_R1_R2, atol=0)
    np.testing.assert_allclose(sc.T_R1_R2_true[:3, 3] - sc.T_R1_R2[:3, 3], [5e-4, 0, 0],
                               atol=1e-15)
    res = pipeline.run(sc, tmp_path / "out", video=False, plots=False, html=False,
                       progress=False)
    m = res.report["metrics"]
    assert m["max_planned_seam_deviation_mm"] == pytest.approx(0.5, abs=1e-6)
    assert m["max_seam_deviation_mm"] == pytest.approx(0.5, abs=0.005)
    assert m["max_downhand_deviation_deg"] < 1e-3
    assert "planned_seam_deviation" in res.report["failed_checks"]
    fr = res.report["frames"]
    np.testing.assert_allclose(np.array(fr["T_R1_R2_true"]), sc.T_R1_R2_true, atol=1e-15)
    # the planned joints are those of the scene without the error
    ref_traj = pipeline.run(ref, tmp_path / "ref", video=False, plots=False, html=False,
                            progress=False)
    a = np.loadtxt(tmp_path / "out" / "trajectory.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(tmp_path / "ref" / "trajectory.csv", delimiter=",", skiprows=1)
    assert ref_traj.report["passed"]
    np.testing.assert_array_equal(a, b)


def test_an_error_beyond_a_tolerance_is_refused(tmp_path):
    with pytest.raises(InputError, match="T_R1_R2_error_xyz_mm"):
        _scene(tmp_path, "T_R1_R2_error_xyz_mm = [80.0, 0.0, 0.0]")


def test_a_sweep_draws_an_error_key_the_scene_leaves_out_about_zero():
    """sweeps/seam2_calibration_error.toml: seam 2 sets no error, so the sigma draws are about
    zero (mean within 3 standard errors over 32 cases, spread near 0.5 mm), seeded."""
    from dualweld_sim.sweep import cases, spec

    sp = spec.read(Path(__file__).resolve().parents[1] / "sweeps" /
                   "seam2_calibration_error.toml")
    got = np.array([c.values["robots.T_R1_R2_error_xyz_mm"] for c in cases.resolve(sp)])
    assert got.shape == (32, 3)
    assert np.all(np.abs(got.mean(axis=0)) < 3 * 0.5 / np.sqrt(32))
    assert np.all((got.std(axis=0) > 0.3) & (got.std(axis=0) < 0.7))
    again = np.array([c.values["robots.T_R1_R2_error_xyz_mm"] for c in cases.resolve(sp)])
    np.testing.assert_array_equal(got, again)
