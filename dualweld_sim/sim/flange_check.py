"""Is the MuJoCo model the robot the planner plans for? Its flange site against the robot's own
forward kinematics, over several configurations.

A cell builds its model from generated MJCF files; the planner uses the robot's kinematic model
(``robots.get``). If the two differ (a scene naming a robot whose MJCF the cell does not build),
every simulated number would be of another robot: a run must stop, never pass silently.
"""
from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from .simulate import joint_qpos_index

#: position (m) and angle (rad) by which the model's flange may differ from the robot's FK
FLANGE_TOL_M = 1e-9
FLANGE_TOL_RAD = 1e-6  # URDF origins carry rpy rounded to ~1e-8 rad


class ModelMismatch(RuntimeError):
    """The MuJoCo model's flange is not where the robot's forward kinematics puts it (an
    internal error: the cell was not built from the robot it plans for)."""


def flange_error(model: mujoco.MjModel, joints: list[str], site: str,
                 fk: Callable[[np.ndarray], np.ndarray], T_world_base: np.ndarray,
                 q: np.ndarray) -> tuple[float, float]:
    """Largest position (m) and rotation angle (rad) between the model's ``site`` (world frame)
    and ``T_world_base @ fk(q_k)`` over the rows of ``q`` (K, n) rad, in ``joints`` order."""
    data = mujoco.MjData(model)
    qidx = joint_qpos_index(model, joints)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise ModelMismatch(f"the model has no site {site!r}")
    dp = da = 0.0
    for qk in np.atleast_2d(q):
        data.qpos[qidx] = qk
        mujoco.mj_kinematics(model, data)
        T = T_world_base @ fk(qk)
        dp = max(dp, float(np.linalg.norm(data.site_xpos[sid] - T[:3, 3])))
        R = data.site_xmat[sid].reshape(3, 3).T @ T[:3, :3]
        da = max(da, float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
    return dp, da


def check_flange(model: mujoco.MjModel, joints: list[str], site: str,
                 fk: Callable[[np.ndarray], np.ndarray], T_world_base: np.ndarray,
                 lower: np.ndarray, upper: np.ndarray, robot: str, samples: int = 8) -> None:
    """Raise ModelMismatch unless the flange agrees with ``fk`` within FLANGE_TOL_* at the
    zero pose and ``samples`` seeded random configurations within [lower, upper] (rad)."""
    rng = np.random.default_rng(0)
    q = np.vstack([np.clip(np.zeros(len(joints)), lower, upper),
                   rng.uniform(lower, upper, size=(samples, len(joints)))])
    dp, da = flange_error(model, joints, site, fk, T_world_base, q)
    if dp > FLANGE_TOL_M or da > FLANGE_TOL_RAD:
        raise ModelMismatch(f"{robot}: the MuJoCo model's flange ({site}) is {dp * 1e3:.3g} mm "
                            f"and {np.rad2deg(da):.3g} deg from the robot's forward kinematics: "
                            "the cell is not built from this robot (its simulation would be of "
                            "another arm)")
