"""``dualweld sweep`` on a real Dask cluster started as it is deployed: ``dask scheduler`` plus
two ``dask worker`` processes on localhost (random ports, one thread each), joined by address.

A small Monte Carlo sweep of a cheap seam-2 variant (arc 1 only, 60 mm/s: a 15 s pass) runs
through ``--scheduler``; single cases rerun from ``cases/<id>/scene.toml`` with ``dualweld run``
give their rows exactly; an interrupted sweep resumes from the cases written; a worker killed
mid-sweep loses no row, and every one of these gives the same results.csv to the byte.
"""
from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DASK = Path(sys.executable).parent / "dask"
SWEEP = """\
[sweep]
scene = "zhang2012_seam2"
kind = "monte_carlo"
cases = 4
seed = 3
timeout_s = 300

[set]
"seam.arcs" = [1]
"weld.speed_mm_s" = 60.0

[vary]
"weld.spot_mm" = { sigma = [2.0, 2.0, 2.0] }
"robots.T_R1_R2_xyz_mm" = { sigma = [0.5, 0.5, 0.5] }
"""


def _env(**extra: str) -> dict[str, str]:
    from dualweld_sim.sweep.worker import ONE_THREAD_ENV

    env = {**os.environ, **ONE_THREAD_ENV, "PYTHONPATH": str(ROOT), **extra}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    env.update(extra)
    return env


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args: list[str], log: Path) -> subprocess.Popen:
    fh = open(log, "wb")
    return subprocess.Popen(args, stdout=fh, stderr=subprocess.STDOUT, env=_env(), cwd=ROOT,
                            start_new_session=True)


def _stop(p: subprocess.Popen, sig: int = signal.SIGTERM) -> None:
    if p.poll() is None:
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:
            return
    try:
        p.wait(15)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(15)


class Cluster:
    def __init__(self, tmp: Path):
        assert DASK.is_file(), f"the dask command is missing next to {sys.executable}"
        self.tmp = tmp
        port = _port()
        self.address = f"tcp://127.0.0.1:{port}"
        self.scheduler = _start([str(DASK), "scheduler", "--host", "127.0.0.1", "--port",
                                 str(port), "--no-dashboard"], tmp / "scheduler.log")
        self.workers = [self.add_worker(k) for k in range(2)]
        self.wait_for(2)

    def add_worker(self, k: int) -> subprocess.Popen:
        return _start([str(DASK), "worker", self.address, "--nthreads", "1", "--nworkers", "1",
                       "--no-dashboard", "--name", f"w{k}"], self.tmp / f"worker{k}.log")

    def client(self):
        from distributed import Client

        return Client(self.address, timeout="60s")

    def wait_for(self, n: int) -> None:
        with self.client() as c:
            c.wait_for_workers(n, timeout=120)

    def close(self) -> None:
        for p in [*self.workers, self.scheduler]:
            _stop(p)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("dask"))
    try:
        yield c
    finally:
        c.close()


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("sweepfile") / "mc.toml"
    p.write_text(SWEEP, encoding="utf-8")
    return p


def _sweep(args: list[str], **env: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dualweld_sim.cli", "sweep", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env(**env), cwd=ROOT, start_new_session=True)


def _rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def first(cluster, sweep_file, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("first") / "out"
    p = _sweep([str(sweep_file), "--out", str(out), "--scheduler", cluster.address])
    so, se = p.communicate(timeout=600)
    assert p.returncode in (0, 1), se
    assert "4/4 done" in se and "remaining" in se, se
    return out


def test_sweep_through_the_scheduler_address(first):
    rows = _rows(first)
    assert [r["case"] for r in rows] == ["0", "1", "2", "3"]
    assert all(r["error"] == "" and r["passed"] in ("true", "false") for r in rows), rows
    assert len({r["id"] for r in rows}) == 4
    for r in rows:
        d = first / "cases" / r["id"]
        rep = json.loads((d / "report.json").read_text())
        assert rep["passed"] == (r["passed"] == "true")
        res = json.loads((d / "result.json").read_text())
        assert res["worker"].startswith("tcp://127.0.0.1:")   # ran on the cluster's workers
        # the scene written is the case: its drawn spot is the row's
        import tomllib

        sc = tomllib.loads((d / "scene.toml").read_text())
        assert [repr(x) for x in sc["weld"]["spot_mm"]] == [r[f"weld.spot_mm[{i}]"]
                                                            for i in range(3)]
        assert "calibration" not in sc["robots"]    # the base frame is a pose that varies
    spots = {r["weld.spot_mm[0]"] for r in rows}
    assert len(spots) == 4                          # four different draws
    assert (first / "summary.md").read_text().count("pass rate") == 1
    for png in ("pass_rate", "min_clearance", "deviation", "pass_map"):
        assert (first / "plots" / f"{png}.png").stat().st_size > 1000


def test_single_cases_rerun_give_their_rows(first, tmp_path):
    rows = _rows(first)
    for r in rows[:2]:
        out = tmp_path / r["id"]
        p = subprocess.run([sys.executable, "-m", "dualweld_sim.cli", "run",
                            str(first / "cases" / r["id"] / "scene.toml"), "--out", str(out)],
                           capture_output=True, text=True, env=_env(), cwd=tmp_path,
                           timeout=300)
        assert p.returncode == (0 if r["passed"] == "true" else 1), p.stderr
        assert not (out / "pass.mp4").exists()      # the case scene has video off
        rep = json.loads((out / "report.json").read_text())
        assert ";".join(rep["failed_checks"]) == r["failed_checks"]
        for k, v in rep["metrics"].items():
            want = json.dumps(v, sort_keys=True, separators=(",", ":")) \
                if isinstance(v, (list, dict)) else v if isinstance(v, str) else repr(v)
            assert r[k] == want, (k, r[k], want)


def test_interrupted_sweep_resumes(cluster, sweep_file, first, tmp_path):
    out = tmp_path / "out"
    p = _sweep([str(sweep_file), "--out", str(out)], DASK_SCHEDULER_ADDRESS=cluster.address)
    t0 = time.monotonic()
    while not list(out.glob("cases/*/result.json")) and time.monotonic() - t0 < 300:
        assert p.poll() is None, p.communicate()
        time.sleep(0.2)
    os.killpg(p.pid, signal.SIGINT)
    so, se = p.communicate(timeout=120)
    kept = len(list(out.glob("cases/*/result.json")))
    assert 1 <= kept, se
    assert len(list(out.glob("cases/*/scene.toml"))) == 4   # every case written before it runs
    p = _sweep([str(sweep_file), "--out", str(out)], DASK_SCHEDULER_ADDRESS=cluster.address)
    so, se = p.communicate(timeout=600)
    assert p.returncode in (0, 1), se
    assert f"{kept} cases already done" in se, se
    assert (out / "results.csv").read_bytes() == (first / "results.csv").read_bytes()


def test_killed_worker_loses_no_row(cluster, sweep_file, first, tmp_path):
    out = tmp_path / "out"
    p = _sweep([str(sweep_file), "--out", str(out), "--scheduler", cluster.address])
    victim = cluster.workers[1]
    with cluster.client() as c:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 300:   # wait until both workers run a case
            busy = [w for w, ts in c.processing().items() if ts]
            if len(busy) == 2:
                break
            assert p.poll() is None, p.communicate()
            time.sleep(0.1)
        assert len(busy) == 2
        time.sleep(1.0)
        os.killpg(victim.pid, signal.SIGKILL)    # the nanny and its worker, mid-case
        victim.wait(30)
    so, se = p.communicate(timeout=600)
    assert p.returncode in (0, 1), se
    rows = _rows(out)
    assert len(rows) == 4 and all(r["error"] == "" for r in rows), rows
    assert (out / "results.csv").read_bytes() == (first / "results.csv").read_bytes()
    cluster.workers[1] = cluster.add_worker(2)   # back to two for what runs after
