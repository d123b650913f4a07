"""``scene check`` refuses a saddle that does not lie on its meshes (as the helix must lie on its
tube), naming the dimension that disagrees and what the mesh measures."""
from __future__ import annotations

from pathlib import Path

import pytest

from dualweld_sim.cli import main

SCENES = Path(__file__).resolve().parent.parent / "scenes"


def _scene(tmp_path, name, old, new):
    text = (SCENES / name).read_text().replace('"../models/', f'"{SCENES.parent}/models/')
    assert text.count(old) == 1
    p = tmp_path / name
    p.write_text(text.replace(old, new))
    return p


@pytest.mark.parametrize("name, old, new, key, measured", [
    # the run then had the torch 18.6 mm inside the part, the cause never named
    ("fdv8_tee_saddle.toml", "branch_radius_mm = 75.0", "branch_radius_mm = 60.0",
     "branch_radius_mm", "75.0 mm"),
    ("zhang2012_tee_saddle.toml", "main_radius_mm = 150.0", "main_radius_mm = 170.0",
     "main_radius_mm", "150.0 mm"),
])
def test_saddle_radius_off_the_mesh_is_refused_naming_it(tmp_path, capsys, name, old, new, key,
                                                         measured):
    code = main(["scene", "check", str(_scene(tmp_path, name, old, new))])
    err = capsys.readouterr().err
    assert code == 2
    assert f"[seam] saddle {key}" in err and f"measures {measured}" in err
    assert "Traceback" not in err


def test_saddle_off_its_branch_place_is_refused(tmp_path, capsys):
    p = _scene(tmp_path, "fdv8_tee_saddle.toml", "branch_radius_mm = 75.0",
               "branch_radius_mm = 75.0\nbranch_offset_mm = 20.0")
    assert main(["scene", "check", str(p)]) == 2
    err = capsys.readouterr().err
    assert "[seam] saddle branch_offset_mm = 20 disagrees" in err
    assert "axis measures 0.0 mm off" in err
