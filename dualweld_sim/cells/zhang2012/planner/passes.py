"""Multi-pass welding in the two-robot cell: each ``[[passes]]`` entry planned as its own pass
(``plan_pass`` on the scene with the pass's seam offset, angles, weave and schedule), the passes
strung into one trajectory with an air move between them.

Between pass a and pass b the trajectory goes straight (one jerk-limited joint-space move of
both robots, ``joint_path``) from a's last retract to b's first approach, named
``<b>_move_to_start``, if that move keeps the clearance at every sample (the probe of the
single-pass moves, ``MoveProbe.path_ok``); else through the home all passes share (the
first pass's, ``shared_home``): a's ``return_home`` and b's ``move_to_start`` (with their r1
retreats), as the single-pass planner probed them. Every segment of pass p is named ``<p>_<segment>`` and carries the pass
(``Segment.pass_name``). Joints (N, 12) rad; times s.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from ....planning.passes import PassLayout
from ....planning.plan import Plan, PlanFailure, Segment
from ....planning.weave import lateral_in_seam_frame
from ....robots.arm import Arm
from ....scenefile.passes import PassSpec, pass_schedules
from ....seams.base import resample_arclength
from ..scene import ZhangScene as Scene
from .clearance import MoveProbe, joint_path
from .context import pass_context, seam_model

Clearance = Callable[[np.ndarray], float]
#: plans one pass scene; the second argument is r1's reference pose (6,) rad or None
PlanOne = Callable[[Scene, "np.ndarray | None"], Plan]


def pass_scene(scene: Scene, p: PassSpec) -> Scene:
    """The single-pass scene of pass ``p``: the seam offset, [weld]'s angles plus the pass's
    shifts, the pass's weave (the scene's unless it gives one) and schedule."""
    w = scene.weld
    speed = p.schedule.seam.speed if p.schedule.seam.speed is not None else w.speed
    weld = replace(w, work_angle=w.work_angle + p.work_shift,
                   travel_angle=w.travel_angle + p.travel_shift,
                   weave=p.weave if p.weave_given else w.weave, speed=speed,
                   offset=(p.lateral, p.vertical))
    return replace(scene, weld=weld, schedule=p.schedule, passes=())


def shared_home(sc: Scene, first: Plan) -> Scene:
    """Pass scene ``sc`` with the first pass's home (``first.q[0]``: the scene's home, or where
    the first pass starts) for the robots the scene gives none: its tracks are then chosen and
    its moves from and back to home probed against the same home, and a pass's return home
    meets the next one's move to start there."""
    q0 = first.q[0]
    home = {r: (sc.home.get(r) if sc.home.get(r) is not None else q0[6 * i:6 * i + 6].copy())
            for i, r in enumerate(("r1", "r2"))}
    return replace(sc, home=home)


def _core(plan: Plan) -> tuple[int, int]:
    """Indices (into plan.segments) of the first approach and the last retract: the pass
    itself, without the moves from and back to home."""
    names = [s.name for s in plan.segments]
    first = next(i for i, n in enumerate(names) if n.startswith("approach_arc"))
    last = max(i for i, n in enumerate(names) if n.startswith("retract_arc"))
    return first, last


class _Joined:
    """Samples (rows of q, weld index) of the joined passes, segments sharing boundary rows."""

    def __init__(self, dt: float, q0: np.ndarray):
        self.dt = dt
        self.q = [q0[None]]
        self.w = [np.array([-1])]
        self.segments: list[Segment] = []
        self.n = 1

    @property
    def last(self) -> np.ndarray:
        return self.q[-1][-1]

    def add(self, name: str, pass_name: str, q: np.ndarray, w: np.ndarray,
            welding: bool, dwell: bool) -> None:
        """Append a segment whose first row is the current last row."""
        i0 = self.n - 1
        if w[0] >= 0:
            self.w[-1] = self.w[-1].copy()
            self.w[-1][-1] = w[0]
        self.q.append(q[1:])
        self.w.append(w[1:])
        self.n += len(q) - 1
        self.segments.append(Segment(name, i0, self.n - 1, i0 * self.dt, (self.n - 1) * self.dt,
                                     welding, dwell, pass_name))

    def take(self, plan: Plan, lo: int, hi: int, p: str, w_off: int) -> None:
        """Append plan's segments lo..hi (inclusive), renamed ``<p>_<name>``, the weld index
        shifted by w_off seam samples."""
        for s in plan.segments[lo:hi + 1]:
            w = plan.weld_index[s.i0:s.i1 + 1].copy()
            w[w >= 0] += w_off
            self.add(f"{p}_{s.name}", p, plan.q[s.i0:s.i1 + 1], w, s.welding, s.dwell)

    def move(self, name: str, p: str, target: np.ndarray, ctx) -> None:
        path = joint_path(self.last, target, ctx)
        if path is not None:
            self.add(name, p, path, np.full(len(path), -1), False, False)


def plan_passes(scene: Scene, arm: Arm, clearance: Clearance | None, arm2: Arm,
                plan_one: PlanOne) -> Plan:
    """The multi-pass plan of ``scene`` (``scene.passes`` non-empty): ``plan_one(pass scene,
    r1 reference)`` plans each pass (r1's branch nearest the previous pass's lifted pose); the first pass that fails is returned as the failure (segment and detail
    naming the pass)."""
    plans: list[Plan] = []
    scenes = [pass_scene(scene, p) for p in scene.passes]
    for k, p in enumerate(scene.passes):
        if k == 1:  # every later pass from and back to the first pass's home (shared_home)
            scenes[1:] = [shared_home(sc, plans[0]) for sc in scenes[1:]]
        # r1 keeps the previous pass's torch branch where it clears (its lifted pose)
        ref = None if k == 0 else plans[-1].q[plans[-1].segments[_core(plans[-1])[0]].i0, :6]
        plan = plan_one(scenes[k], ref)
        if plan.failure is not None:
            return _failed(plan, p.name)
        plans.append(plan)
    ctx = pass_context(scenes[0], arm, arm2)
    probe = MoveProbe(ctx, arm, clearance, plans[0].q[0, :6], plans[0].q[0, :6]) \
        if clearance is not None else None
    names = [p.name for p in scene.passes]
    j = _Joined(ctx.dt, plans[0].q[0])
    notes: list[str] = []
    w_off, w_off_prev, seam_time = 0, 0, []
    for k, (plan, name) in enumerate(zip(plans, names)):
        first, last = _core(plan)
        lo = 0 if k == 0 else first
        hi = len(plan.segments) - 1 if k == len(plans) - 1 else last
        if k > 0:
            _link(j, plans[k - 1], plan, names[k - 1], name, ctx, probe, w_off_prev, notes)
        t_shift = (j.n - 1 - plan.segments[lo].i0) * ctx.dt
        j.take(plan, lo, hi, name, w_off)
        seam_time.append(plan.seam_time + t_shift)
        w_off_prev = w_off
        w_off += len(plan.seam_p)
    t = np.arange(j.n) * ctx.dt
    q = np.concatenate(j.q)
    return Plan(t=t, q=q, segments=j.segments, weld_index=np.concatenate(j.w),
                seam_p=np.concatenate([p.seam_p for p in plans]),
                seam_t=np.concatenate([p.seam_t for p in plans]),
                seam_n=np.concatenate([p.seam_n for p in plans]),
                seam_time=np.concatenate(seam_time), T_S_T1=plans[0].T_S_T1,
                failure=None, notes=[f"{n}: {x}" for n, p in zip(names, plans) for x in p.notes]
                + notes, detail=plans[0].detail,
                passes=pass_layout(scene, scenes, plans))


def _link(j: _Joined, a: Plan, b: Plan, na: str, nb: str, ctx, probe: MoveProbe | None,
          w_off_a: int, notes: list[str]) -> None:
    """The air move from pass a's last retract (the current last row) to pass b's first
    approach: straight if it clears, else through the homes (module docstring)."""
    first_b, last_a = _core(b)[0], _core(a)[1]
    target = b.q[b.segments[first_b].i0]
    if probe is None or probe.path_ok(j.last, target):
        j.move(f"{nb}_move_to_start", nb, target, ctx)
        return
    notes.append(f"the straight air move from pass {na} to pass {nb} does not keep the "
                 "clearance: through the home")
    j.take(a, last_a + 1, len(a.segments) - 1, na, w_off_a)
    assert np.allclose(j.last, b.q[0], atol=1e-12), "passes share the first pass's home"
    j.take(b, 0, first_b - 1, nb, 0)


def _failed(plan: Plan, name: str) -> Plan:
    """Pass ``name``'s failed plan, its segments and the failure naming the pass."""
    f = plan.failure
    return replace(plan, segments=[replace(s, name=f"{name}_{s.name}", pass_name=name)
                                   for s in plan.segments],
                   failure=PlanFailure(f.time, f"{name}_{f.segment}", f.cause, f.robot,
                                       f"pass {name}: {f.detail}"))


def pass_layout(scene: Scene, scenes: list[Scene], plans: list[Plan]) -> PassLayout:
    """The layers of the joined plan: per pass its offsets and angles, per seam sample its
    pass, the seam model's own point and frame at the sample's arc length and the weave."""
    seam = seam_model(scene)
    pass_of, P, T, N, Y = [], [], [], [], []
    offsets, angles, axis, lat = [], [], [], []
    for k, (sc, plan) in enumerate(zip(scenes, plans)):
        w = sc.weld
        T_S_T1 = plan.detail.torch_angles.T_S_T1()
        offsets.append(w.offset)
        angles.append((w.work_angle, w.travel_angle))
        axis.append(T_S_T1[:3, 2])
        lat.append(lateral_in_seam_frame(T_S_T1))
        for arc in plan.detail.arcs:
            nominal = resample_arclength(seam.arc(arc.k), s_query=arc.frames.s)
            P.append(nominal.p)
            T.append(nominal.t)
            N.append(nominal.n)
            Y.append(arc.weave if arc.weave is not None else np.zeros((len(arc.frames.s), 2)))
            pass_of.append(np.full(len(arc.frames.s), k))
    return PassLayout(names=tuple(p.name for p in scene.passes), offsets=np.array(offsets),
                      angles=np.array(angles), axis_S=np.array(axis), lateral_S=np.array(lat),
                      pass_of=np.concatenate(pass_of), seam_p=np.concatenate(P),
                      seam_t=np.concatenate(T), seam_n=np.concatenate(N), weave=np.concatenate(Y))


__all__ = ["pass_layout", "pass_scene", "pass_schedules", "plan_passes"]
