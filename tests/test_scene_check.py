"""``dualweld scene check``: every bundled scene validates and resolves to its seam and frames."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim.cli import main

REPO = Path(__file__).resolve().parents[1]
SCENES = sorted((REPO / "scenes").glob("*.toml"))


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_bundled_scene_checks(path, capsys):
    assert main(["scene", "check", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["scene"] and d["cell"] in ("zhang2012", "my2019_positioner")
    seam = d["seam"]
    lengths = [a["length_mm"] for a in seam["arcs"]] if "arcs" in seam else [seam["length_mm"]]
    assert all(v > 0 for v in lengths)
    for pose in d["frames"].values():
        if isinstance(pose, dict):
            R = np.asarray(pose["R"])
            assert np.allclose(R @ R.T, np.eye(3), atol=1e-5)


def test_helix_and_saddle_figures(capsys):
    """Figures of the two positioner scenes: eq. (14)'s helix is 2 turns at 0.4717 m/s
    (sqrt(0.02^2 + (0.3 pi / 2)^2)) over 8 s; the saddle is one closed loop."""
    main(["scene", "check", str(REPO / "scenes" / "my2019_fdv8_helix.toml"), "--json"])
    h = json.loads(capsys.readouterr().out)["seam"]
    assert h["turns"] == pytest.approx(2.0)
    assert h["speed_mm_s"] == pytest.approx(1e3 * np.hypot(0.02, 0.3 * np.pi / 2))
    assert h["length_mm"] == pytest.approx(h["speed_mm_s"] * 8.0)
    main(["scene", "check", str(REPO / "scenes" / "fdv8_tee_saddle.toml"), "--json"])
    s = json.loads(capsys.readouterr().out)
    assert s["seam"]["type"] == "saddle" and s["workpiece"]["type"] == "mesh"
    assert len(s["robots"]) == 2 and s["robots"][1]["joints"] == 2


def test_a_bad_scene_is_refused_by_check(tmp_path, capsys):
    import shutil

    shutil.copy(REPO / "scenes" / "zhang2012_calibration.csv", tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text((REPO / "scenes" / "zhang2012_seam2.toml").read_text()
                   .replace("\nspeed_mm_s", "\nsped_mm_s"))
    assert main(["scene", "check", str(bad)]) == 2
    assert 'did you mean "speed_mm_s"' in capsys.readouterr().err
