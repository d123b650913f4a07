"""Simulate a planned pass and measure the geometry of the planned and simulated joints, as a
run does (``pipeline.run``) and as ``program check`` does for a program read back."""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from ..checks.geometry import evaluate_samples, geom_groups, pair_category
from .simulate import joint_qpos_index, simulate


def simulate_pass(model: mujoco.MjModel, names: list[str], t: np.ndarray, q: np.ndarray,
                  timings: dict[str, float], say) -> tuple:
    """Simulate a planned pass (collisions by clearance category) and measure the geometry of
    the planned and the simulated joints: (SimResult, q_sim (N, n), geometry planned,
    geometry simulated). Adds ``sim_s`` and ``geometry_s`` to ``timings``."""
    groups = geom_groups(model)

    def is_collision(g1: int, g2: int) -> bool:
        return pair_category(groups[g1], groups[g2]) is not None

    t0 = time.perf_counter()
    sim = simulate(model, names, t, q, collision_filter=is_collision)
    timings["sim_s"] = time.perf_counter() - t0
    say(f"simulated {t[-1]:.1f} s in {timings['sim_s']:.2f} s "
        f"({sim.steps} steps of {model.opt.timestep * 1e3:.1f} ms)")
    t0 = time.perf_counter()
    qidx = joint_qpos_index(model, names)
    q_sim = sim.qpos[:, qidx]
    # planned and simulated joints in two threads (MuJoCo's collision calls drop the GIL):
    # 0.49 -> 0.30 s for seam 2 on 2 cores; each thread has its own MjData
    from ..threads import max_threads

    with ThreadPoolExecutor(max_workers=max_threads(2)) as pool:
        geo = tuple(pool.map(lambda qq: evaluate_samples(model, qidx, qq), (q, q_sim)))
    timings["geometry_s"] = time.perf_counter() - t0
    return sim, q_sim, geo[0], geo[1]


