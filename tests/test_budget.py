"""Bounded cost (issue 18 item 7): scenes whose work would exceed [limits] budget_s / budget_gb
are refused by `scene check` and `run` alike (exit 2, naming the key and the estimate), before
any work; a signal during a long call in a worker thread takes effect promptly."""
from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import budget, scene
from dualweld_sim.cli import main
from dualweld_sim.errors import InputError, Terminated
from dualweld_sim.report import atomic

ROOT = Path(__file__).resolve().parents[1]
SEAM2 = ROOT / "scenes" / "zhang2012_seam2.toml"
SCAN = ROOT / "scenes" / "zhang2012_tee_scan.toml"


def _scene(tmp_path: Path, src: Path, subs: dict[str, str], extra: str = "") -> Path:
    text = src.read_text()
    for old, new in subs.items():
        assert old in text
        text = text.replace(old, new)
    for f in (ROOT / "scenes").glob("*.csv"):
        (tmp_path / f.name).write_bytes(f.read_bytes())
    (tmp_path / "models").symlink_to(ROOT / "models") if not (tmp_path / "models").exists() \
        else None
    p = tmp_path / "scenes" / src.name
    p.parent.mkdir(exist_ok=True)
    for f in (ROOT / "scenes").glob("*.csv"):
        (p.parent / f.name).write_bytes(f.read_bytes())
    p.write_text(text + extra)
    return p


def test_slow_weld_refused_naming_key_and_estimate(tmp_path, capsys):
    p = _scene(tmp_path, SEAM2, {"speed_mm_s = 16.0": "speed_mm_s = 0.1"})
    t = time.monotonic()
    assert main(["scene", "check", str(p)]) == 2
    assert time.monotonic() - t < 20
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "zhang2012_seam2.toml:" in err and "[weld] speed_mm_s = 0.1" in err
    assert "min" in err and "budget 10 min, 4.0 GB" in err and "budget_s / budget_gb" in err
    with pytest.raises(InputError, match="speed_mm_s"):
        scene.load(p)                    # run loads the scene the same way


def test_budget_can_be_raised(tmp_path):
    p = _scene(tmp_path, SEAM2, {"speed_mm_s = 16.0": "speed_mm_s = 0.1",
                                 "min_clearance_mm = 5.0": "min_clearance_mm = 5.0\n"
                                 "budget_s = 100000\nbudget_gb = 100"})
    sc = scene.load(p)
    assert sc.limits.budget_s == 100000 and sc.limits.budget_bytes == 100e9


def test_small_timestep_names_timestep(tmp_path):
    p = _scene(tmp_path, SEAM2, {"speed_mm_s = 16.0": "speed_mm_s = 1.6",
                                 "timestep_s = 0.002": "timestep_s = 1e-4"})
    with pytest.raises(InputError, match=r"\[sim\] timestep_s = 0.0001"):
        scene.load(p)


def test_bundled_scenes_within_budget():
    for p in sorted((ROOT / "scenes").glob("*.toml")):
        sc = scene.load(p)
        d, _, _, n = budget.weld_duration(sc)
        e = budget.pass_estimate(d, sc.motion.dt, sc.timestep, n, "k")
        assert 1.0 < e.seconds < 60.0 and e.bytes < 1e9, p.name


def test_large_scan_refused_before_reading(tmp_path, capsys):
    """250k rows (12 MB, under the 50 MB cap) smoothed: a dense 250k x 600 design matrix."""
    th = np.linspace(0, 2 * np.pi, 250_000, endpoint=False)
    rows = np.c_[75 * np.cos(th), 75 * np.sin(th), 150 + 10 * np.cos(2 * th)]
    csv = tmp_path / "big_scan.csv"
    np.savetxt(csv, rows, fmt="%.3f", delimiter=",", header="x_mm,y_mm,z_mm", comments="")
    p = _scene(tmp_path, SCAN, {"../models/workpieces/scan_seam.csv": str(csv)})
    t = time.monotonic()
    assert main(["scene", "check", str(p)]) == 2
    assert time.monotonic() - t < 20
    err = capsys.readouterr().err
    assert "[seam] csv = big_scan.csv" in err and "250001 rows, smoothed" in err


def test_count_faces(tmp_path):
    stl = tmp_path / "a.stl"
    stl.write_bytes(b"\0" * 80 + struct.pack("<I", 4_000_000_000) + b"\0" * 500)
    assert budget.count_faces(stl) == 10               # the file holds only 10 triangles
    obj = tmp_path / "a.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 1 2 3 4\n")
    assert budget.count_faces(obj) == 3
    ply = tmp_path / "a.ply"
    ply.write_text("ply\nformat ascii 1.0\nelement vertex 3\nelement face 7\nend_header\n")
    assert budget.count_faces(ply) == 7


def test_mesh_estimate_refuses_many_faces(tmp_path):
    stl = tmp_path / "huge.stl"
    n = 3_000_000
    with open(stl, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", n))
        f.truncate(84 + 50 * n)
    e = budget.mesh_estimate(stl, "[workpiece] parts = huge.stl")
    with pytest.raises(InputError, match=r"huge.stl \(3000000 faces\)"):
        budget.check([e], budget.Budget(), "s.toml")


def test_interruptible_signal_during_long_call():
    """SIGTERM while a worker sleeps in C (time.sleep releases the GIL like qhull does)."""
    done = threading.Event()
    threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGTERM)).start()
    t = time.monotonic()
    with atomic.handle_signals(), pytest.raises(Terminated):
        atomic.interruptible(lambda: (time.sleep(5.0), done.set()))
    assert time.monotonic() - t < 1.5
    assert not done.is_set()


def test_interruptible_passes_results_and_errors():
    with atomic.handle_signals():
        assert atomic.interruptible(lambda x: x * 2, 21) == 42
        with pytest.raises(ZeroDivisionError):
            atomic.interruptible(lambda: 1 / 0)


def test_swallowed_signal_still_ends_the_run():
    """A library that catches BaseException (trimesh's optional imports) cannot lose SIGTERM."""
    code = ("import os, signal, sys\n"
            "from dualweld_sim import cli, scene\n"
            "def swallow(path=None):\n"
            "    try:\n"
            "        os.kill(os.getpid(), signal.SIGTERM)\n"
            "        import time; time.sleep(0.2)\n"
            "    except BaseException:\n"
            "        pass\n"
            "import dualweld_sim.scene_command as sc\n"
            "sc.check = lambda args: (swallow(), 0)[1]\n"
            "sys.exit(cli.main(['scene', 'check', 'x']))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 143, r.stderr
