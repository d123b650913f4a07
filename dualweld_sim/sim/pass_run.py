"""Simulate a planned pass and measure the geometry of the planned and simulated joints, as a
run does (``pipeline.run``) and as ``program check`` does for a program read back."""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from ..checks.geometry import SampleGeometry, evaluate_samples, geom_groups, pair_category
from .simulate import joint_qpos_index, simulate


def _concat(parts: list[SampleGeometry]) -> SampleGeometry:
    """One SampleGeometry of consecutive chunks' (each evaluated at every sample)."""
    if len(parts) == 1:
        return parts[0]
    return SampleGeometry(
        tip=np.concatenate([p.tip for p in parts]),
        axis=np.concatenate([p.axis for p in parts]),
        T_u=np.concatenate([p.T_u for p in parts]),
        clearance={c: np.concatenate([p.clearance[c] for p in parts])
                   for c in parts[0].clearance},
        closest={c: [x for p in parts for x in p.closest[c]] for c in parts[0].closest})


def simulate_pass(model: mujoco.MjModel, names: list[str], t: np.ndarray, q: np.ndarray,
                  timings: dict[str, float], say) -> tuple:
    """Simulate a planned pass (collisions by clearance category) and measure the geometry of
    the planned and the simulated joints: (SimResult, q_sim (N, n), geometry planned,
    geometry simulated). Adds ``sim_s`` (the simulation) and ``geometry_s`` (the geometry's
    wall time after the simulation) to ``timings``.

    The planned joints' geometry is measured in a worker thread while the simulation runs
    (``mujoco.rollout`` and MuJoCo's collision calls drop the GIL), the simulated joints' in
    chunks on every thread afterwards; each thread has its own MjData and every sample is
    evaluated on its own, so the figures do not depend on the threads."""
    groups = geom_groups(model)

    def is_collision(g1: int, g2: int) -> bool:
        return pair_category(groups[g1], groups[g2]) is not None

    from ..threads import max_threads

    qidx = joint_qpos_index(model, names)
    n_thr = max_threads(2)
    with ThreadPoolExecutor(max_workers=n_thr) as pool:
        t0 = time.perf_counter()
        geo_plan = pool.submit(evaluate_samples, model, qidx, q) if n_thr > 1 else None
        sim = simulate(model, names, t, q, collision_filter=is_collision)
        timings["sim_s"] = time.perf_counter() - t0
        say(f"simulated {t[-1]:.1f} s in {timings['sim_s']:.2f} s "
            f"({sim.steps} steps of {model.opt.timestep * 1e3:.1f} ms)")
        t0 = time.perf_counter()
        q_sim = sim.qpos[:, qidx]
        edges = np.linspace(0, len(q_sim), n_thr + 1).round().astype(int)
        chunks = [q_sim[a:b] for a, b in zip(edges[:-1], edges[1:]) if b > a] or [q_sim]
        geo_sim = _concat(list(pool.map(lambda qq: evaluate_samples(model, qidx, qq),
                                        chunks)))
        geo_p = geo_plan.result() if geo_plan is not None else evaluate_samples(model, qidx, q)
        timings["geometry_s"] = time.perf_counter() - t0
    return sim, q_sim, geo_p, geo_sim
