"""A run's outputs change all at once or not at all, and never outside DIR (issue 18, items 1-6).

``view(DIR)`` is what a reader of DIR sees: every file reachable from DIR's entries (links
followed, dangling ones absent), without the tool's hidden ``.dualweld`` folder. Each test of a
reproduction (items 1-6) fails on the code before the generation switch; the kill test injects
SIGKILL (and EIO) with strace at every rename / unlink / fsync / symlink of a commit.
"""
from __future__ import annotations

import errno
import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from dualweld_sim.errors import InputError
from dualweld_sim.report import atomic, generation
from dualweld_sim.report.atomic import StagedOutput

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SCENES = REPO / "scenes"
SEAM1 = str(SCENES / "zhang2012_seam1.toml")
SEAM2 = str(SCENES / "zhang2012_seam2.toml")
OUT_NAMES = ["model.xml", "pass.html", "plan.json", "program/rapid/T_ROB1.mod", "program/rapid/T_ROB2.mod",
             "report.json", "report.md", "seam.csv", "sim.csv", "trajectory.csv"]


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ, MUJOCO_GL="egl", **extra)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _run_cmd(out: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "dualweld_sim.cli", "run", *args, "--out", str(out),
            "--no-video", "--no-plots"]


def _dualweld(out: Path, *args: str, prefix: tuple[str, ...] = (), **env: str
              ) -> subprocess.CompletedProcess:
    return subprocess.run([*prefix, *_run_cmd(out, *args)], env=_env(**env), cwd=out.parent,
                          capture_output=True, text=True, timeout=300)


def _main(capsys, out: Path, *args: str) -> tuple[int, str]:
    """``dualweld run ... --out out --no-video --no-plots`` in this process: (exit code, stderr)."""
    from dualweld_sim.cli import main

    code = main(["run", *args, "--out", str(out), "--no-video", "--no-plots"])
    return code, capsys.readouterr().err


def view(d: Path) -> dict[str, bytes]:
    """What a reader of d sees: relative path -> bytes, links followed, the tool's .dualweld*
    names at the top left out."""
    seen: dict[str, bytes] = {}

    def walk(p: Path, rel: str) -> None:
        for c in sorted(p.iterdir()):
            if rel == "" and c.name.startswith(".dualweld"):   # the tool's (either layout)
                continue
            if c.is_dir():
                walk(c, f"{rel}{c.name}/")
            elif c.is_file():
                seen[rel + c.name] = c.read_bytes()

    walk(d, "")
    return seen


def tree(d: Path) -> dict[str, tuple[str, bytes | str]]:
    """Every entry under d without following a link: (kind, bytes or link text)."""
    out: dict[str, tuple[str, bytes | str]] = {}
    for p in sorted(d.rglob("*")):
        rel = p.relative_to(d).as_posix()
        if p.is_symlink():
            out[rel] = ("link", os.readlink(p))
        elif p.is_dir():
            out[rel] = ("dir", b"")
        else:
            out[rel] = ("file", p.read_bytes())
    return out


def leftovers(d: Path) -> list[str]:
    """What a finished commit should not leave: generations other than the current one,
    current.new-* links, and the tool's links that dangle."""
    tool = d / ".dualweld"
    if not tool.is_dir():                       # the layout before the generations
        return sorted(p.name for p in d.iterdir()
                      if p.name.startswith(".") and p.name != ".dualweld.manifest")
    cur = os.readlink(tool / "current") if (tool / "current").is_symlink() else None
    extra = [p.name for p in tool.iterdir() if p.name not in ("lock", "current", cur)]
    dangling = [p.name for p in d.iterdir() if p.is_symlink() and not p.exists()]
    return sorted(extra + dangling)


def make_generation(out: Path, files: dict[str, str]) -> list[Path]:
    with StagedOutput(out) as st:
        for name, text in files.items():
            st.path(name).write_text(text)
        return st.commit()


A = {"report.json": "A report", "trajectory.csv": "A traj", "plots/tool_paths.png": "A tp",
     "plots/r1_velocity.png": "A r1", "pass.mp4": "A video"}
B = {"report.json": "B report", "trajectory.csv": "B traj", "plots/seam_deviation.png": "B sd",
     "sim.csv": "B sim"}


def as_view(files: dict[str, str]) -> dict[str, bytes]:
    return {k: v.encode() for k, v in sorted(files.items())}


@pytest.fixture(scope="module")
def refs(tmp_path_factory) -> dict[str, dict[str, bytes]]:
    """view() of a plain run of seams 2 and 1 (--no-video --no-plots), run at once; seam 2
    also writes --junit DIR/checks.xml (kept apart, under "seam2 junit")."""
    root = tmp_path_factory.mktemp("refs")
    procs = {}
    for key, scene in (("seam2", SEAM2), ("seam1", SEAM1)):
        out = root / key
        junit = ("--junit", str(out / "checks.xml")) if key == "seam2" else ()
        procs[key] = (out, subprocess.Popen(_run_cmd(out, scene, *junit), env=_env(), cwd=root,
                                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                            text=True))
    result = {}
    for key, (out, p) in procs.items():
        so, se = p.communicate(timeout=300)
        assert p.returncode == 0, se
        result[key] = view(out)
    result["seam2 junit"] = {"checks.xml": result["seam2"].pop("checks.xml"),
                             "link": os.readlink(procs["seam2"][0] / "checks.xml").encode()
                             if (procs["seam2"][0] / "checks.xml").is_symlink() else b""}
    assert sorted(result["seam2"]) == OUT_NAMES == sorted(result["seam1"])
    return result


def same_run(v: dict[str, bytes], ref: dict[str, bytes]) -> bool:
    """v is a complete run equal to ref (report.md holds the run's timings: compared by its
    first line and its checks table only)."""
    if sorted(v) != sorted(ref):
        return False
    for name in ref:
        if name == "report.md":
            if v[name].split(b"\n")[0] != ref[name].split(b"\n")[0]:
                return False
        elif v[name] != ref[name]:
            return False
    return True


# --- the generation switch itself -----------------------------------------------------------

def test_commit_switches_to_the_new_set_and_drops_names_it_lacks(tmp_path):
    out = tmp_path / "out"
    make_generation(out, A)
    (out / "notes.txt").write_text("mine")
    (out / "plots_mine").mkdir()
    written = make_generation(out, B)
    assert sorted(p.relative_to(out).as_posix() for p in written) == sorted(B)
    assert view(out) == {**as_view(B), "notes.txt": b"mine"}
    assert leftovers(out) == []
    assert sorted(p.name for p in out.iterdir()) == [
        ".dualweld", "notes.txt", "plots", "plots_mine", "report.json", "sim.csv",
        "trajectory.csv"]
    assert os.readlink(out / "plots") == ".dualweld/current/plots"
    manifest = json.loads((out / atomic.MANIFEST).read_text())
    assert manifest["files"] == sorted(B)


def test_a_second_run_waits_on_the_lock_then_refuses(tmp_path):
    out = tmp_path / "out"
    with StagedOutput(out) as first:
        first.path("report.json").write_text("first")
        t0 = time.monotonic()
        with pytest.raises(InputError, match=r"another dualweld run is writing into it .*"
                                             r"waited 0 s; nothing written"):
            StagedOutput(out, lock_wait_s=0.3)
        assert 0.3 <= time.monotonic() - t0 < 3.0
        first.commit()
    assert view(out) == {"report.json": b"first"}
    assert leftovers(out) == []


# --- item 1: writing and deleting outside DIR through a symlinked subfolder ------------------

def test_symlinked_output_subfolder_is_refused_and_never_followed(tmp_path, capsys):
    out = tmp_path / "out"
    make_generation(out, A)
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "tool_paths.png").write_text("precious")
    (victim / "r1_velocity.png").write_text("precious too")
    if (out / "plots").is_symlink():
        (out / "plots").unlink()
    else:                                                     # the layout before the switch
        shutil.rmtree(out / "plots")
    (out / "plots").symlink_to("../victim")
    before = tree(out)
    code, err = _main(capsys, out, SEAM1)
    assert code == 2, err
    assert err.strip().splitlines()[-1] == (
        f"dualweld: error: --out {out}: {out}/plots is in the way: not a link this tool made "
        "(your file, or an older dualweld's output); move it away or pick another --out")
    assert "planned" not in err                               # refused before any work
    assert sorted(p.name for p in victim.iterdir()) == ["r1_velocity.png", "tool_paths.png"]
    assert (victim / "tool_paths.png").read_text() == "precious"
    assert tree(out) == before                                # nothing written


def test_a_staged_name_taken_by_a_foreign_link_rolls_back(tmp_path):
    """The same at commit (a name the checks before work do not know): refused, rolled back."""
    out = tmp_path / "out"
    make_generation(out, A)
    victim = tmp_path / "victim"
    victim.mkdir()
    (out / "extra").symlink_to(victim)
    before = tree(out)
    with pytest.raises(InputError, match=r"extra is in the way"):
        make_generation(out, {**B, "extra/x.png": "B x", "zzz.csv": "B z"})
    assert tree(out) == before and list(victim.iterdir()) == []


# --- item 2: two PID namespaces ---------------------------------------------------------------

HOLDER = """
import sys, types
from pathlib import Path
sys.modules["numpy"] = types.ModuleType("numpy")   # errors.py imports it for type hints only
from dualweld_sim.report.atomic import StagedOutput
with StagedOutput(Path(sys.argv[1])) as st:
    for n in ("report.json", "trajectory.csv", "sim.csv", "seam.csv", "model.xml"):
        st.path(n).write_text("holder " + n)
    print("ready", flush=True)
    sys.stdin.readline()
    st.commit()
"""


@pytest.mark.skipif(shutil.which("unshare") is None or os.geteuid() != 0,
                    reason="needs unshare (util-linux) and root for PID namespaces")
def test_runs_in_two_pid_namespaces_do_not_remove_each_others_outputs(tmp_path):
    out = tmp_path / "out"
    ns = ("unshare", "-pf", "--kill-child", "--mount-proc")
    holder = subprocess.Popen([*ns, sys.executable, "-c", HOLDER, str(out)], env=_env(),
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ready"
        # another namespace, where the holder's pid does not exist
        r = _dualweld(out, SEAM2, prefix=("unshare", "-pf", "--mount-proc", "sh", "-c",
                                          'true; true; exec "$@"', "sh"))
        holder.stdin.write("go\n")
        holder.stdin.flush()
        assert holder.wait(timeout=60) == 0
    finally:
        holder.kill()
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines()[-1] == (
        f"dualweld: error: --out {out}: another dualweld run is writing into it (it holds "
        f"{out}/.dualweld/lock); wait for it to finish or pick another --out")
    assert view(out) == {n: f"holder {n}".encode() for n in sorted(
        ("report.json", "trajectory.csv", "sim.csv", "seam.csv", "model.xml"))}
    assert leftovers(out) == []


# --- item 3: SIGKILL (and EIO) at every rename, unlink, fsync and symlink of a commit --------

CHILD = """
import os, sys, types
from pathlib import Path
sys.modules["numpy"] = types.ModuleType("numpy")   # errors.py imports it for type hints only:
                                                   # a stub keeps each child at ~0.1 s
from dualweld_sim.report.atomic import StagedOutput
out, label = Path(sys.argv[1]), sys.argv[2]
with StagedOutput(out) as st:
    for n in sys.argv[3:]:
        st.path(n).write_text(label + " " + n)
    os.chdir("/")                       # marks the start of the commit in strace's log
    st.commit()
"""
KILL_SET = "rename,renameat,renameat2,unlink,unlinkat,rmdir,fsync,fdatasync,symlink,symlinkat"
_SYSCALL = re.compile(r"^(?:\[pid\s+\d+\] |\d+\s+)?(\w+)\(")


def _child(out: Path, label: str, names: list[str], strace: tuple[str, ...] = ()
           ) -> subprocess.CompletedProcess:
    return subprocess.run([*strace, sys.executable, "-c", CHILD, str(out), label, *names],
                          env=_env(), capture_output=True, text=True, timeout=60)


def _files(label: str, names: list[str]) -> dict[str, bytes]:
    return {n: f"{label} {n}".encode() for n in sorted(names)}


@pytest.mark.skipif(shutil.which("strace") is None,
                    reason="needs strace (Debian: apt-get install -y strace) to inject faults")
def test_kill_or_fault_at_every_step_of_a_commit_leaves_old_or_new(tmp_path):
    old_names = ["report.json", "trajectory.csv", "plots/a.png", "plots/b.png", "pass.mp4"]
    new_names = ["report.json", "trajectory.csv", "plots/a.png", "sim.csv"]
    old, new = _files("old", old_names), _files("new", new_names)
    template = tmp_path / "template"
    assert _child(template, "old", old_names).returncode == 0
    assert view(template) == old

    # where the commit's calls are: trace one clean commit
    probe = tmp_path / "probe"
    shutil.copytree(template, probe, symlinks=True)
    log = tmp_path / "trace.txt"
    r = _child(probe, "new", new_names,
               ("strace", "-f", "-qq", "-o", str(log), "-e", f"trace=chdir,{KILL_SET}"))
    assert r.returncode == 0, r.stderr
    assert view(probe) == new
    calls = [m.group(1) for line in log.read_text().splitlines()
             if (m := _SYSCALL.match(line))]
    start = len(calls) - calls[::-1].index("chdir")
    counts: dict[str, int] = {}
    points = []                                     # (syscall, its n-th call) in the commit
    for k, name in enumerate(calls):
        if name == "chdir":
            continue
        counts[name] = counts.get(name, 0) + 1
        if k >= start:
            points.append((name, counts[name]))
    kinds = {n for n, _ in points}
    assert kinds & {"rename", "renameat", "renameat2"} and len(points) >= 5, points

    outcomes = {"kill": {"old": 0, "new": 0}, "eio": {"old": 0, "new": 0}}
    for mode, action in (("kill", "signal=SIGKILL"), ("eio", "error=EIO")):
        for k, (name, nth) in enumerate(points):
            out = tmp_path / f"{mode}{k}"
            shutil.copytree(template, out, symlinks=True)
            r = _child(out, "new", new_names,
                       ("strace", "-f", "-qq", "-o", os.devnull,
                        "-e", f"inject={name}:{action}:when={nth}"))
            v = view(out)
            assert v in (old, new), (mode, name, nth, sorted(v))
            which = "old" if v == old else "new"
            outcomes[mode][which] += 1
            if mode == "kill":
                assert r.returncode in (-9, 137), (name, nth, r.returncode, r.stderr)
            else:                                   # exit 0 exactly when the new set is in
                assert (r.returncode == 0) == (which == "new"), (name, nth, r.stderr)
            make_generation(out, {n: f"again {n}" for n in new_names})   # the next run
            assert view(out) == _files("again", new_names) and leftovers(out) == []
    print(f"\ncommit points {len(points)} ({sorted(kinds)}): {points}; outcomes {outcomes}")
    assert outcomes["kill"]["old"] > 0 and outcomes["kill"]["new"] > 0
    assert {"fsync", "symlinkat", "renameat", "unlinkat"} <= kinds and len(points) >= 20


# --- item 4: concurrent runs on a slow file system -------------------------------------------

def test_a_run_that_finds_the_lock_held_waits_and_then_commits(tmp_path):
    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], env=_env(),
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ready"
        t0 = time.monotonic()
        threading.Timer(0.5, lambda: (holder.stdin.write("go\n"), holder.stdin.flush())).start()
        with StagedOutput(out, lock_wait_s=30) as st:      # waits for the holder's commit
            waited = time.monotonic() - t0
            assert view(out)["report.json"] == b"holder report.json"
            st.path("report.json").write_text("second")
            st.commit()
        assert holder.wait(timeout=30) == 0
    finally:
        holder.kill()
    assert waited >= 0.5
    assert view(out) == {"report.json": b"second"} and leftovers(out) == []


@pytest.mark.skipif(shutil.which("strace") is None,
                    reason="needs strace (Debian: apt-get install -y strace) to slow renames")
def test_concurrent_runs_with_slow_renames_end_with_one_whole_run(tmp_path, refs):
    """Two runs of seam 2 into one DIR, told apart by their --junit names in it. Run a is on a
    slow file system (each rename 1 s, each fsync 2 s: its commit holds the lock ~25 s, long
    enough for b's whole run even on a loaded machine); run
    b starts once a has planned, so b's work ends while a commits: b waits for the lock (or, if
    a already holds it when b starts, refuses with exit 2). DIR ends as one whole run's set."""
    out = tmp_path / "out"
    slow = ("strace", "-f", "-qq", "--seccomp-bpf", "-o", os.devnull,
            "-e", "trace=rename,renameat,renameat2,fsync",      # only these stop: the delays
            "-e", "inject=rename,renameat,renameat2:delay_enter=1000000",
            "-e", "inject=fsync:delay_enter=2000000")
    procs, errs = [], []
    for k, prefix in (("a", slow), ("b", ())):
        err = tmp_path / f"{k}.err"
        with open(err, "w") as fe:
            procs.append(subprocess.Popen(
                [*prefix, *_run_cmd(out, SEAM2, "--junit", str(out / f"{k}.xml"))], env=_env(),
                cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=fe))
        errs.append(err)
        t0 = time.monotonic()
        while k == "a" and "planned" not in err.read_text():
            assert procs[0].poll() is None and time.monotonic() - t0 < 120, err.read_text()
            time.sleep(0.02)
    codes = [p.wait(timeout=300) for p in procs]
    stderr = [e.read_text() for e in errs]
    waited = ["waiting for another dualweld run" in se for se in stderr]
    print(f"\nexit codes {codes}; waited on the lock {waited}")
    assert codes[0] == 0 and codes[1] in (0, 2), stderr
    if codes[1] == 2:
        assert "another dualweld run is writing into it" in stderr[1].strip().splitlines()[-1]
    v = view(out)
    junits = sorted(n for n in v if n in ("a.xml", "b.xml"))
    assert junits == (["b.xml"] if codes[1] == 0 else ["a.xml"]), sorted(v)   # the last, whole
    assert b"testcase" in v.pop(junits[0]) and same_run(v, refs["seam2"]), sorted(v)
    assert leftovers(out) == []
    assert waited == [False, True] or codes[1] == 2            # the runs did overlap


# --- item 5: a commit that fails half-way rolls back; exit 2 means nothing written ----------

@pytest.mark.parametrize("what", ["plots is a file", "report.json is a folder"])
def test_output_name_taken_is_refused_before_any_work(tmp_path, capsys, what):
    out = tmp_path / "out"
    make_generation(out, A)
    name = what.split()[0]
    target = out / name
    target.unlink()
    if what.endswith("file"):
        target.write_text("mine")
    else:
        target.mkdir()
        (target / "keep.txt").write_text("mine")
    before = tree(out)
    code, err = _main(capsys, out, SEAM2)
    assert code == 2, err
    assert f"{out}/{name} is in the way" in err and "planned" not in err
    assert tree(out) == before


def test_failed_link_or_switch_rolls_back(tmp_path, monkeypatch):
    """ENOSPC (an inode limit) at the new links or at the switch: DIR keeps the old set."""
    out = tmp_path / "out"
    make_generation(out, A)
    before = tree(out)
    real_symlink = os.symlink
    for victim in ("sim.csv", "current.new-"):
        def symlink(src, dst, *a, **kw):
            if str(dst).startswith(victim):
                raise OSError(errno.ENOSPC, "No space left on device")
            return real_symlink(src, dst, *a, **kw)

        monkeypatch.setattr(generation.os, "symlink", symlink)
        with pytest.raises(OSError, match="No space"):
            make_generation(out, B)
        assert tree(out) == before, victim
    monkeypatch.undo()
    make_generation(out, B)
    assert view(out) == as_view(B) and leftovers(out) == []


def test_immutable_previous_file_leaves_the_new_set_and_the_next_run_tidies(tmp_path):
    if shutil.which("chattr") is None:
        pytest.skip("needs chattr (e2fsprogs)")
    out = tmp_path / "out"
    make_generation(out, A)
    sim = (out / "trajectory.csv").resolve()                 # the file DIR shows
    if subprocess.run(["chattr", "+i", str(sim)], capture_output=True).returncode != 0:
        pytest.skip("this file system or user cannot make a file immutable")
    try:
        make_generation(out, B)                                 # the old set cannot be removed
        assert view(out) == as_view(B)
        assert len(leftovers(out)) == 1                         # the old generation, kept
    finally:
        subprocess.run(["chattr", "-i", str(sim)], check=True)
    make_generation(out, A)
    assert view(out) == as_view(A) and leftovers(out) == []


def test_junit_on_a_full_disk_is_exit_2_with_nothing_written(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    make_generation(out, A)
    before = tree(out)
    real_mkstemp = atomic.tempfile.mkstemp

    def full_mkstemp(*a, **kw):                         # the junit's temporary file: /dev/full
        fd, name = real_mkstemp(*a, **kw)
        if "checks.xml" in kw.get("prefix", ""):
            full = os.open("/dev/full", os.O_WRONLY)
            os.dup2(full, fd)
            os.close(full)
        return fd, name

    monkeypatch.setattr(atomic.tempfile, "mkstemp", full_mkstemp)
    junit = tmp_path / "ci" / "checks.xml"
    code, err = _main(capsys, out, SEAM2, "--junit", str(junit))
    assert code == 2, err
    assert "No space left on device" in err.strip().splitlines()[-1]
    assert tree(out) == before
    assert list(junit.parent.iterdir()) == []


# --- item 6: files the tool did not write are never deleted or clobbered ---------------------

def test_forged_records_and_lookalike_folders_are_never_touched(tmp_path):
    out = tmp_path / "out"
    make_generation(out, A)
    (out / "notes.txt").write_text("mine")
    lookalike = out / ".dualweld-999999-x"
    lookalike.mkdir()
    (lookalike / "data.csv").write_text("mine")
    outside = tmp_path / "outside.txt"
    outside.write_text("mine")
    (out / ".dualweld.manifest").write_text(json.dumps(["notes.txt", "../outside.txt"]))
    manifest = out / atomic.MANIFEST
    manifest.write_text(json.dumps({"generation": "x", "files": ["../../notes.txt"]}))
    (out / "mine.png").symlink_to(outside)                 # a link the tool did not make
    make_generation(out, B)
    assert view(out) == {**as_view(B), "notes.txt": b"mine", "mine.png": b"mine"}
    assert (lookalike / "data.csv").read_text() == "mine"
    assert json.loads((out / ".dualweld.manifest").read_text()) == ["notes.txt",
                                                                    "../outside.txt"]
    assert outside.read_text() == "mine" and os.readlink(out / "mine.png") == str(outside)


@pytest.mark.parametrize("junit", ["report.json", ".dualweld.manifest", ".dualweld/lock",
                                   "plots/checks.xml", ".dualweld/current/report.json"])
def test_junit_overlapping_the_outputs_or_the_tools_files_is_refused(tmp_path, capsys, junit):
    out = tmp_path / "out"
    make_generation(out, A)
    (out / ".dualweld.manifest").write_text("[]")
    before = tree(out)
    code, err = _main(capsys, out, SEAM2, "--junit", str(out / junit))
    assert code == 2, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"dualweld: error: --junit {out / junit}: "), last
    assert tree(out) == before


def test_junit_in_dir_is_committed_with_the_outputs(refs):
    """--junit DIR/checks.xml is one of the run's outputs: in the generation, linked from DIR."""
    j = refs["seam2 junit"]
    assert b"<testsuite" in j["checks.xml"] and b"testcase" in j["checks.xml"]
    assert j["link"] == b".dualweld/current/checks.xml"


def test_out_inside_the_tools_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    make_generation(out, A)
    before = tree(out)
    for inner in (out / ".dualweld" / "x", out / "plots"):
        code, err = _main(capsys, inner, SEAM2)
        assert code == 2, err
        assert "is inside a .dualweld folder" in err.strip().splitlines()[-1]
    assert tree(out) == before
