"""The MP4 and the joint plots of a planned pass, the same for every cell kind."""
from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from ..planning.plan import Plan


def plot_plan_joints(plan: Plan, joints, plots_dir: Path, title: str = "planned") -> None:
    """Joint position, speed and acceleration of each robot against its limits (one figure
    set per robot, file names prefixed with the robot); ``joints`` a cells.JointSet."""
    from .plots import plot_joints

    for robot in joints.robots():
        cols = joints.columns(robot)
        role = joints.roles.get(robot)
        plot_joints(plan.t, plan.q[:, cols], [joints.names[k] for k in cols],
                    joints.lower[cols], joints.upper[cols], joints.max_speed[cols], plots_dir,
                    prefix=robot, title=f"{robot} ({role}), {title}" if role else
                    f"{robot}, {title}", amax=joints.max_accel[cols],
                    segments=plan.segment_spans())


def render_plan_video(path: Path, model: mujoco.MjModel, plan: Plan, qpos_sim: np.ndarray,
                      failing: set[str], scene_name: str, output, progress: bool) -> None:
    """Render the simulated pass (``qpos_sim`` (N, nq) at the plan's samples) to ``path``: the
    bead laid along the seam in ``work_frame`` as welding reaches it, an overlay with the time,
    the segment and the failing checks; ``output`` the scene's OutputSpec (size, rate)."""
    from .pass_inputs import BeadPath, Frames, Overlay
    from .video import VideoSettings, default_progress, render_pass

    fps = output.fps
    times = np.arange(0.0, plan.t[-1] + 1e-9, 1.0 / fps)
    rows = np.clip(np.searchsorted(plan.t, times), 0, len(plan.t) - 1)
    # bead: seam points laid so far (welding samples up to this time)
    w = plan.weld_index
    laid = np.maximum.accumulate(np.where(w >= 0, w + 1, 0))
    seg_of = np.full(len(plan.t), "", dtype=object)
    for s in plan.segments:
        seg_of[s.i0:s.i1 + 1] = s.name
    status = ("checks: all passing" if not failing else
              "checks failing: " + ", ".join(sorted(failing))[:80])
    overlay = [[f"{scene_name}   t = {times[f]:6.2f} s   {seg_of[i]}", status]
               for f, i in enumerate(rows)]
    settings = VideoSettings(width=output.width, height=output.height, fps=fps)
    cb = default_progress(len(times)) if progress else None
    render_pass(model, Frames(times, qpos_sim[rows]), path,
                bead=BeadPath(plan.seam_p, normals=plan.seam_n, count=laid[rows],
                              site="work_frame"),
                overlay=Overlay(overlay, ok=[not failing] * len(rows)), settings=settings,
                progress=cb)
