"""Benchmarks (not tests): each case after a warm-up over repeated runs; median / min / max.

    python scripts/bench.py [--json] [--quick]

Figures are also given as ratios against a baseline measured in the same run, so they hold on
a noisy machine. roboticstoolbox-python is used as the IK/FK peer when it is installed
(benchmark-only: pip install roboticstoolbox-python); without it those ratios are null.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
os.environ.setdefault("MUJOCO_GL", "egl")

from dualweld_sim import robots  # noqa: E402


def timeit(fn, repeat: int = 7, warmup: int = 2) -> dict:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(ts), "min_s": min(ts), "max_s": max(ts)}


def bench_ik_fk(n: int = 10_000) -> dict:
    arm = robots.get("zhang2012_arm")
    rng = np.random.default_rng(0)
    q = rng.uniform(arm.limits.lower, arm.limits.upper, size=(n, 6))
    T = arm.fk(q)
    out = {"ik_all_branches": timeit(lambda: arm.ik_branches(T)),
           "fk": timeit(lambda: arm.fk(q))}
    out["ik_us_per_pose"] = out["ik_all_branches"]["median_s"] / n * 1e6
    out["fk_us_per_pose"] = out["fk"]["median_s"] / n * 1e6
    out["ik_speedup_vs_peer"] = None
    out["fk_speedup_vs_peer"] = None
    try:
        import roboticstoolbox as rtb  # benchmark-only peer
        from spatialmath import SE3

        links = [rtb.RevoluteMDH(alpha=r.alpha, a=r.a, d=r.d) for r in arm.chain.rows]
        peer = rtb.DHRobot(links, name="zhang2012_mdh")
        m = 200
        poses = [SE3(T[i], check=False) for i in range(m)]

        def peer_ik():
            for P in poses:
                peer.ikine_a(P) if hasattr(peer, "ikine_a") else peer.ik_LM(P)

        r = timeit(peer_ik, repeat=3, warmup=1)
        out["peer_ik_us_per_pose"] = r["median_s"] / m * 1e6
        out["ik_speedup_vs_peer"] = out["peer_ik_us_per_pose"] / out["ik_us_per_pose"]
        r = timeit(lambda: peer.fkine(q[:1000]), repeat=3, warmup=1)
        out["peer_fk_us_per_pose"] = r["median_s"] / 1000 * 1e6
        out["fk_speedup_vs_peer"] = out["peer_fk_us_per_pose"] / out["fk_us_per_pose"]
    except Exception as exc:  # the peer is optional; say why it is missing
        out["peer_error"] = f"{type(exc).__name__}: {exc}"
    return out


def bench_seam2(quick: bool) -> dict:
    import tempfile

    from dualweld_sim import pipeline, scene

    sc = scene.load()
    out: dict = {}
    with tempfile.TemporaryDirectory() as d:
        r = timeit(lambda: pipeline.run(sc, Path(d), video=False, progress=False), repeat=3,
                   warmup=1)
        out["seam2_run"] = r
        out["seam2_run_s"] = r["median_s"]
        if not quick:
            t0 = time.perf_counter()
            pipeline.run(sc, Path(d), video=True, progress=False)
            out["mp4_seam2_s"] = time.perf_counter() - t0 - r["median_s"]
    # bare mj_step loop of the same model for the same simulated time
    import mujoco

    _, model = pipeline.build_cell_model(sc)
    dat = mujoco.MjData(model)
    n_steps = int(round(75.0 / model.opt.timestep))

    def bare():
        mujoco.mj_resetData(model, dat)
        for _ in range(n_steps):
            mujoco.mj_step(model, dat)

    b = timeit(bare, repeat=3, warmup=1)
    out["bare_step_loop_s"] = b["median_s"]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="skip the MP4")
    args = ap.parse_args()
    res = bench_ik_fk()
    try:
        res.update(bench_seam2(args.quick))
    except Exception as exc:
        res["seam2_error"] = f"{type(exc).__name__}: {exc}"
    if args.json:
        print(json.dumps(res, indent=2, default=float))
    else:
        for k, v in res.items():
            print(f"{k:28s} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
