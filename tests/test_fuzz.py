"""A fast subset of scripts/fuzz_inputs.py: every generated input is accepted or refused cleanly
(exit 2, one line naming a file), never an internal error, a traceback, a hang or a blow-up."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("fuzz_inputs", ROOT / "scripts" / "fuzz_inputs.py")
fuzz_inputs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzz_inputs)


@pytest.mark.parametrize("kind,n", [("calibration", 50), ("scenes", 8), ("meshes", 8),
                                    ("scans", 6)])
def test_fuzz_subset(kind, n):
    out = fuzz_inputs.fuzz([kind], n, seed=3, time_limit=60.0, say=lambda s: None)
    c = out["results"][kind]
    assert sum(c.values()) == n
    assert c["MISBEHAVED"] == 0, out["misbehaved"][kind]
    assert c["refused"] > 0          # the generator does produce bad inputs


def test_fuzz_urdf_subset():
    out = fuzz_inputs.fuzz(["urdfs"], 50, seed=1, time_limit=60.0, say=lambda s: None)
    assert out["results"]["urdfs"]["MISBEHAVED"] == 0, out["misbehaved"]["urdfs"]
