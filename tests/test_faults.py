"""Faults and determinism: the same scene gives byte-identical outputs in fresh processes, a run
killed mid-way (SIGTERM while simulating, SIGINT while writing) leaves the previous outputs
untouched (same bytes, same inodes) and nothing partial behind, a failed run replaces the whole
output set, and a signal during the final moves is held until the set is complete."""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dualweld_sim.errors import Terminated
from dualweld_sim.report import generation
from dualweld_sim.report.atomic import MANIFEST, StagedOutput, handle_signals

HERE = Path(__file__).resolve().parent
SCENES = HERE.parent / "scenes"
REPO = HERE.parent


def _cmd(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "dualweld_sim.cli", "run", "--out", str(out), "--no-video",
            *extra]


def _env(seed: str) -> dict[str, str]:
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONHASHSEED=seed)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def snapshot(d: Path) -> dict[str, tuple[bytes, int]]:
    """Every entry under d (hidden ones too, the tool's links followed): relative path ->
    (bytes, inode); dirs -> b''."""
    out = {}

    def walk(p: Path, rel: str) -> None:
        for c in sorted(p.iterdir()):
            if c.is_dir():
                out[rel + c.name] = (b"", c.stat().st_ino)
                walk(c, f"{rel}{c.name}/")
            else:
                out[rel + c.name] = (c.read_bytes(), c.stat().st_ino)

    walk(d, "")
    return out


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Seam 2 run twice at once in fresh processes: other hash seeds, working folders and
    output paths (so nothing may depend on them)."""
    root = tmp_path_factory.mktemp("determinism")
    runs = []
    for seed, sub in (("1", "a"), ("2", "bb/cc")):
        out = root / sub / "out"
        out.parent.mkdir(parents=True)
        p = subprocess.Popen(_cmd(out), cwd=out.parent, env=_env(seed),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        runs.append((p, out))
    results = []
    for p, out in runs:
        so, se = p.communicate(timeout=600)
        results.append((p.returncode, so, se, out))
    return results


def test_same_scene_gives_byte_identical_outputs(two_runs):
    (c1, _, e1, a), (c2, _, e2, b) = two_runs
    assert c1 == 0 and c2 == 0, (e1, e2)
    for name in ("report.json", "trajectory.csv", "sim.csv", "seam.csv", "model.xml"):
        ba, bb = (a / name).read_bytes(), (b / name).read_bytes()
        assert len(ba) > 1000 and ba == bb, name
    traj = (a / "trajectory.csv").read_text().splitlines()
    assert len(traj) > 1000 and traj[0].startswith("t,")


def test_outputs_name_no_paths_and_no_times(two_runs):
    for _, _, _, out in two_runs:
        for name in ("report.json", "trajectory.csv"):
            text = (out / name).read_text()
            assert str(out.parent) not in text and str(REPO) not in text
            assert os.sep + "tmp" not in text
            assert not re.search(r"\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}", text)
        rep = json.loads((out / "report.json").read_text())
        assert rep["passed"] is True
        manifest = json.loads((out / MANIFEST).read_text())["files"]
        assert "report.json" in manifest and "plots/tool_paths.png" in manifest
        current = out / ".dualweld" / "current"
        assert sorted(manifest) == sorted(
            p.relative_to(current).as_posix() for p in current.rglob("*")
            if p.is_file() and p.name != generation.MANIFEST_NAME)


def _start_and_wait(out: Path, until, *scene: str) -> tuple[subprocess.Popen, Path, Path]:
    """Start a run (default: seam 2) into out (stdout, stderr to files) and poll
    until(err_text)."""
    so, se = out.parent / "stdout.txt", out.parent / "stderr.txt"
    with open(so, "w") as fo, open(se, "w") as fe:
        p = subprocess.Popen(_cmd(out, *scene), cwd=out.parent, env=_env("3"), stdout=fo,
                             stderr=fe)
    t0 = time.monotonic()
    while not until(se.read_text()):
        assert p.poll() is None, "the run ended before it could be killed"
        assert time.monotonic() - t0 < 300
        time.sleep(0.005)
    return p, so, se


def _finish(p: subprocess.Popen, so: Path, se: Path) -> tuple[str, str]:
    p.wait(timeout=120)
    return so.read_text(), se.read_text()


def _copy_previous(two_runs, dst: Path) -> dict[str, tuple[bytes, int]]:
    shutil.copytree(two_runs[0][3], dst, symlinks=True)   # the tool's links stay links
    return snapshot(dst)


def _generations(out: Path) -> list[Path]:
    """The generation folders in out other than the current one (a run's new or a leftover)."""
    tool = out / ".dualweld"
    current = os.readlink(tool / "current") if (tool / "current").is_symlink() else None
    return [g for g in tool.glob("gen-*") if g.name != current]


def test_sigterm_while_simulating_leaves_previous_outputs(two_runs, tmp_path):
    out = tmp_path / "out"
    before = _copy_previous(two_runs, out)
    assert "report.md" in before and "plots/r1_velocity.png" in before

    def planned(err: str) -> bool:  # planning done (stderr says so): now simulating
        return "\nplanned " in "\n" + err

    # seam 2 welded at 1 mm/s: ~5 s of simulation (seam 2 itself simulates in ~0.5 s)
    text = (SCENES / "zhang2012_seam2.toml").read_text(encoding="utf-8")
    slow = tmp_path / "slow.toml"
    slow.write_text(text.replace("speed_mm_s = 16.0", "speed_mm_s = 1.0").replace(
        '"zhang2012_calibration.csv"', f'"{SCENES / "zhang2012_calibration.csv"}"'),
        encoding="utf-8")
    assert "speed_mm_s = 1.0" in slow.read_text(encoding="utf-8")
    p, fo, fe = _start_and_wait(out, planned, str(slow))
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    so, se = _finish(p, fo, fe)
    assert p.returncode == 143, se
    assert se.strip().splitlines()[-1] == ("dualweld: terminated (SIGTERM); outputs left as "
                                           "they were")
    assert "Traceback" not in se and "simulated" not in se     # it really stopped mid-way
    assert snapshot(out) == before                             # same bytes, same inodes


@pytest.mark.parametrize("sig, code, last", [
    (signal.SIGINT, 130, "dualweld: interrupted (SIGINT); outputs left as they were"),
    (signal.SIGTERM, 143, "dualweld: terminated (SIGTERM); outputs left as they were")],
    ids=["SIGINT", "SIGTERM"])
def test_signal_while_writing_outputs_leaves_previous_outputs(two_runs, tmp_path, sig, code,
                                                              last):
    out = tmp_path / "out"
    before = _copy_previous(two_runs, out)

    def writing(err: str) -> bool:  # the new generation holds a file: outputs being written
        return any(f.is_file() for s in _generations(out) for f in s.rglob("*"))

    p, fo, fe = _start_and_wait(out, writing)
    p.send_signal(sig)
    so, se = _finish(p, fo, fe)
    assert p.returncode == code, se
    assert se.strip().splitlines()[-1] == last
    assert "Traceback" not in se and "outputs in" not in so
    assert snapshot(out) == before                             # same bytes, same inodes
    assert not _generations(out)


def test_failed_run_replaces_the_whole_output_set(two_runs, tmp_path, capsys):
    """A run that fails to plan writes only its report and model: the previous run's
    trajectory, tables and plots go, so DIR never pairs a new report with old results."""
    from dualweld_sim.cli import main

    out = tmp_path / "out"
    _copy_previous(two_runs, out)
    (out / "notes.txt").write_text("mine")                     # not ours: never touched
    text = (SCENES / "zhang2012_seam2.toml").read_text().replace(
        '"zhang2012_calibration.csv"', json.dumps(str(SCENES / "zhang2012_calibration.csv")))
    far = tmp_path / "far.toml"
    far.write_text(text.replace("spot_mm = [1000.0, 600.0, 300.0]",
                                "spot_mm = [4000.0, 0.0, 300.0]"))
    assert main(["run", str(far), "--out", str(out), "--no-video"]) == 1
    capsys.readouterr()
    left = sorted(p.name for p in out.iterdir() if p.exists())   # dangling links: gone too
    assert left == [".dualweld", "model.xml", "notes.txt", "report.json", "report.md"]
    assert sorted(p.name for p in out.iterdir()) == left
    assert json.loads((out / "report.json").read_text())["failure"]["cause"] == "reach"
    assert json.loads((out / MANIFEST).read_text())["files"] == ["model.xml", "report.json",
                                                                 "report.md"]
    assert not _generations(out)


# --- the staging folder itself ---------------------------------------------------------------

def test_signal_outside_commit_discards_the_stage(tmp_path):
    (tmp_path / "report.json").write_text("previous")
    with handle_signals(), pytest.raises(Terminated) as info:
        with StagedOutput(tmp_path) as st:
            st.path("report.json").write_text("new, half")
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)                                       # the handler raises here
            pytest.fail("SIGTERM did not interrupt")
    assert info.value.signum == signal.SIGTERM
    assert sorted(p.name for p in tmp_path.iterdir()) == [".dualweld", "report.json"]
    assert sorted(p.name for p in (tmp_path / ".dualweld").iterdir()) == ["lock"]
    assert (tmp_path / "report.json").read_text() == "previous"
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL   # handlers restored


def test_signal_during_commit_is_held_until_the_set_is_complete(tmp_path, monkeypatch):
    fsync = os.fsync
    calls = []

    def fsync_and_signal(fd):
        calls.append(fd)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGTERM)                # arrives at the first fsync
            time.sleep(0.05)
        fsync(fd)

    monkeypatch.setattr(generation.os, "fsync", fsync_and_signal)
    with handle_signals(), pytest.raises(Terminated):
        with StagedOutput(tmp_path) as st:
            for name in ("a.csv", "b.csv", "plots/c.png"):
                st.path(name).write_text(name)
            st.commit()
    assert len(calls) > 5                                       # the commit went on
    for name in ("a.csv", "b.csv", "plots/c.png"):
        assert (tmp_path / name).read_text() == name
    assert not _generations(tmp_path)


def test_generation_of_a_sigkilled_run_is_removed_by_the_next(tmp_path):
    with StagedOutput(tmp_path) as st:
        st.path("report.json").write_text("{}")
        st.commit()
    stale = tmp_path / ".dualweld" / ("gen-" + "0" * 32)        # what a SIGKILLed run leaves
    stale.mkdir()
    (stale / "trajectory.csv").write_text("partial")
    lookalike = tmp_path / ".dualweld-999999-x2"                 # a user's, or an old version's
    lookalike.mkdir()
    with StagedOutput(tmp_path) as st:
        st.path("report.json").write_text("[]")
        st.commit()
    assert not stale.exists() and lookalike.exists() and not _generations(tmp_path)
    assert (tmp_path / "report.json").read_text() == "[]"


def test_output_folder_that_cannot_be_made_is_bad_input(tmp_path):
    from dualweld_sim.errors import InputError

    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match=r"cannot write outputs into .*file/out"):
        StagedOutput(f / "out")
