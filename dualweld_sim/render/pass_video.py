"""The MP4 and the joint plots of a planned pass, the same for every cell kind."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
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


def weld_speed_at(plan: Plan) -> np.ndarray:
    """(N,) travel speed along the seam (m/s) at each sample of the plan: the step from its
    seam sample to the next (the previous one at a piece's end), along the seam's centre line
    when the plan weaves (``Plan.seam_s``); 0 when not welding."""
    w = plan.weld_index
    p, ts = np.asarray(plan.seam_p, dtype=float), np.asarray(plan.seam_time, dtype=float)
    v = np.zeros(len(w))
    if len(p) < 2:
        return v
    dts = np.diff(ts)
    s_c = getattr(plan, "seam_s", None)
    if s_c is not None:  # a weave: the travel along the seam's centre line, not the woven tip's
        ds = np.diff(np.asarray(s_c, dtype=float))
        step = np.abs(ds) / np.maximum(dts, 1e-12)
        jump = (dts > 5.0 * np.median(dts)) | (ds < 0.0)  # the next arc starts again at s = 0
    else:
        step = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.maximum(dts, 1e-12)
        jump = dts > 5.0 * np.median(dts)  # the next seam sample is on another piece
    seg = np.empty(len(p))
    seg[:-1] = np.where(jump, np.r_[step[:1], step[:-1]], step)  # at a jump: the step before
    seg[-1] = step[-1]
    on = w >= 0
    v[on] = seg[w[on]]
    return v


def status_lines(times: np.ndarray, failing: Mapping[str, float | None]) -> list[tuple[str, bool]]:
    """Per frame time (s): the check status so far and whether all pass so far. A failing
    check counts from its worst time on (for collisions the first contact; None: from the
    start), so a frame shows only what has gone wrong by then."""
    out = []
    for t in times:
        now = sorted((n for n, at in failing.items() if at is None or at <= t + 1e-9),
                     key=lambda n: (failing[n] or 0.0, n))
        if not now:
            out.append(("checks: all passing so far", True))
        else:
            text = "failing so far: " + ", ".join(
                f"{n} ({failing[n] or 0.0:.1f} s)" for n in now)
            out.append((text if len(text) <= 90 else text[:87] + "...", False))
    return out


def robot_labels(model: mujoco.MjModel, robots: Sequence[str]) -> list[tuple[str, str]]:
    """(label, body) per robot: "R1" etc. (a longer name as it is) on the body its last
    joint moves (the wrist of an arm, near the torch or the gripper the camera watches; the
    table of a positioner)."""
    out = []
    for r in robots:
        bodies = [int(model.jnt_bodyid[j]) for j in range(model.njnt)
                  if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or ""
                      ).startswith(f"{r}/")]
        if bodies:
            out.append((r.upper() if len(r) <= 3 else r,
                        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, bodies[-1])))
    return out


def video_size(width: int, height: int, fps: int, preview: bool) -> tuple[int, int, int]:
    """(width, height, fps) of the MP4: the scene's, or for a preview scaled down to at most
    PREVIEW_WIDTH pixels wide (even sizes, the aspect kept) at most PREVIEW_FPS frames/s."""
    if not preview:
        return width, height, fps
    scale = min(PREVIEW_WIDTH / width, 1.0)
    return (max(2, int(round(width * scale / 2)) * 2), max(2, int(round(height * scale / 2)) * 2),
            min(fps, PREVIEW_FPS))


def render_plan_video(path: Path, model: mujoco.MjModel, plan: Plan, qpos_sim: np.ndarray,
                      failing: Mapping[str, float | None], scene_name: str, output,
                      progress: bool, robots: Sequence[str] = (),
                      preview: bool = False) -> None:
    """Render the simulated pass (``qpos_sim`` (N, nq) at the plan's samples) to ``path``: the
    bead laid along the seam in ``work_frame`` as welding reaches it, an overlay with the time,
    the segment, arc on/off with the weld speed (mm/s), the checks failing so far (``failing``:
    name -> worst time (s), see :func:`status_lines`), an ARC ON badge and the robots' names
    (``robots``) on them; ``output`` the scene's OutputSpec (size, rate). ``preview``: a
    quarter of the size (at most 480x270) at 10 frames/s, for iterating on a scene."""
    from .pass_inputs import Frames, Overlay
    from .video import VideoSettings, default_progress, render_pass

    width, height, fps = video_size(output.width, output.height, output.fps, preview)
    times = np.arange(0.0, plan.t[-1] + 1e-9, 1.0 / fps)
    rows = np.clip(np.searchsorted(plan.t, times), 0, len(plan.t) - 1)
    # bead: seam points laid so far (welding samples up to this time)
    w = plan.weld_index
    laid = np.maximum.accumulate(np.where(w >= 0, w + 1, 0))
    seg_of = np.full(len(plan.t), "", dtype=object)
    for s in plan.segments:
        seg_of[s.i0:s.i1 + 1] = s.name
    speed = weld_speed_at(plan) * 1e3
    status = status_lines(times, failing)
    pass_of = pass_label_at(plan)
    overlay = []
    for f, i in enumerate(rows):
        arc = (f"arc ON   weld speed {speed[i]:5.1f} mm/s" if w[i] >= 0 else
               "arc off  (air move)") + pass_of[i]
        overlay.append([f"{scene_name}   t = {times[f]:6.2f} s   {seg_of[i]}", arc,
                        status[f][0]])
    settings = VideoSettings(width=width, height=height, fps=fps)
    cb = default_progress(len(times)) if progress else None
    render_pass(model, Frames(times, qpos_sim[rows]), path,
                bead=plan_beads(plan, laid[rows]),
                overlay=Overlay(overlay, ok=[ok for _, ok in status],
                                labels=robot_labels(model, robots),
                                badge=["ARC ON" if w[i] >= 0 else None for i in rows]),
                settings=settings, progress=cb)


def pass_label_at(plan: Plan) -> list[str]:
    """(N,) the overlay's pass label at each sample: "   pass fill1 (2/3)" in a multi-pass
    plan (the pass of the sample's segment), "" otherwise."""
    out = [""] * len(plan.t)
    if plan.passes is None:
        return out
    names = list(plan.passes.names)
    for s in plan.segments:
        if s.pass_name in names:
            label = f"   pass {s.pass_name} ({names.index(s.pass_name) + 1}/{len(names)})"
            out[s.i0:s.i1 + 1] = [label] * (s.i1 + 1 - s.i0)
    return out


def plan_beads(plan: Plan, laid: np.ndarray):
    """The bead(s) of the MP4 for ``laid`` (F,) seam samples laid per frame: one along the
    plan's seam, or with passes one per pass (its seam samples, its colour,
    ``planning.passes.pass_rgba``), so the layers show."""
    from ..planning.passes import pass_rgba
    from .pass_inputs import BeadPath

    if plan.passes is None:
        return BeadPath(plan.seam_p, normals=plan.seam_n, count=laid, site="work_frame")
    beads = []
    for k in range(len(plan.passes.names)):
        idx = np.flatnonzero(plan.passes.pass_of == k)
        if not len(idx):
            continue
        a, b = int(idx[0]), int(idx[-1]) + 1
        beads.append(BeadPath(plan.seam_p[a:b], normals=plan.seam_n[a:b],
                              count=np.clip(laid - a, 0, b - a).astype(float),
                              site="work_frame", rgba=pass_rgba(k)))
    return beads


#: ``--preview``: frame width (px, at most) and rate (frames/s)
PREVIEW_WIDTH = 480
PREVIEW_FPS = 10
