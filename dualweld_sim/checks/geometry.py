"""Per-sample geometry from MuJoCo: torch tip and axis, work frame, clearances between groups.

Geoms are grouped by the body they hang on: ``r1`` / ``r2`` (arm links), ``torch``, ``gripper``,
``pipe``, ``world`` (floor). Clearances come from ``mj_collision`` with the collision geoms'
margin (50 mm in the cell model): pairs farther apart than that are reported at the margin.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

#: pair categories checked for clearance, first match wins: name -> (group set A, group set B).
#: A ``self_*`` category needs both geoms in A. Only categories whose groups exist in a model
#: are checked (see :func:`model_categories`).
CATEGORIES: dict[str, tuple[frozenset[str], frozenset[str]]] = {
    "torch_pipe": (frozenset({"torch"}), frozenset({"pipe"})),
    "torch_workpiece": (frozenset({"torch"}), frozenset({"workpiece"})),
    "robot_robot": (frozenset({"r1", "torch"}), frozenset({"r2", "gripper"})),
    "robot_pipe": (frozenset({"r1", "r2"}), frozenset({"pipe"})),
    "robot_positioner": (frozenset({"fdv8", "torch"}), frozenset({"positioner", "workpiece"})),
    "workpiece_positioner": (frozenset({"workpiece"}), frozenset({"positioner"})),
    "robot_floor": (frozenset({"r1", "r2", "torch", "gripper", "pipe", "fdv8", "workpiece"}),
                    frozenset({"world"})),
    "self_r1": (frozenset({"r1", "torch"}), frozenset({"r1", "torch"})),
    "self_r2": (frozenset({"r2", "gripper"}), frozenset({"r2", "gripper"})),
    "self_fdv8": (frozenset({"fdv8", "torch"}), frozenset({"fdv8", "torch"})),
}
#: geom group pairs that touch by design (the grip), never collisions. The part on its
#: positioner table is excluded in the model (a contact exclude); the rest of the positioner
#: against the part is a collision (``workpiece_positioner``)
ALLOWED = {frozenset({"gripper", "pipe"})}
#: body-name prefixes ("<prefix>/...") that are groups, and bodies that are groups by name
GROUP_PREFIXES = ("r1", "r2", "fdv8", "positioner")
GROUP_BODIES = ("torch", "gripper", "pipe", "workpiece")


def geom_groups(model: mujoco.MjModel) -> list[str]:
    """Group name of every geom (by the name of the first enclosing body that decides it)."""
    out = []
    for g in range(model.ngeom):
        b = model.geom_bodyid[g]
        group = "world"
        while b > 0:  # climb to the first body whose name decides the group
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or ""
            prefix = name.split("/", 1)[0] if "/" in name else None
            if prefix in GROUP_PREFIXES:
                group = prefix
                break
            if name in GROUP_BODIES:
                group = name
                break
            b = model.body_parentid[b]
        out.append(group)
    return out


def model_categories(groups: list[str]) -> list[str]:
    """The clearance categories that apply to a model with these geom groups."""
    present = set(groups)
    return [c for c, (A, B) in CATEGORIES.items()
            if (c.removeprefix("self_") in present if c.startswith("self_")
                else A & present and B & present)]


def geom_label(model: mujoco.MjModel, g: int) -> str:
    """A geom's name, or ``body:<body name>#<geom id>`` for an unnamed geom."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
    if name:
        return name
    body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g])) or "world"
    return f"body:{body}#{g}"


def clearance_margin(model: mujoco.MjModel) -> float:
    """Distance (m) within which mj_collision reports pairs: the model's numeric
    ``clearance_margin`` (the geoms' gap, see cells/zhang2012/model.py), else the largest margin+gap."""
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "clearance_margin")
    if i >= 0:
        return float(model.numeric_data[model.numeric_adr[i]])
    return float(np.max(model.geom_margin + model.geom_gap)) if model.ngeom else 0.0


def pair_category(ga: str, gb: str) -> str | None:
    """The clearance category of a geom-group pair (None if allowed or not checked)."""
    if frozenset({ga, gb}) in ALLOWED:
        return None
    for name, (A, B) in CATEGORIES.items():
        if name.startswith("self_"):
            if ga in A and gb in A:
                return name
        elif (ga in A and gb in B) or (ga in B and gb in A):
            return name
    return None


@dataclass(frozen=True)
class SampleGeometry:
    """Per sample (N,): torch tip position and axis in world, work frame pose, clearances (m)."""

    tip: np.ndarray             # (N, 3)
    axis: np.ndarray            # (N, 3) torch z axis (wire direction)
    T_u: np.ndarray             # (N, 4, 4) work_frame in world
    clearance: dict[str, np.ndarray]   # category -> (N,) min distance (m), capped at the margin
    closest: dict[str, list[tuple[str, str]]]  # category -> (N,) closest geom names


def category_matrix(model: mujoco.MjModel) -> tuple[np.ndarray, list[str]]:
    """(ngeom, ngeom) index into the model's categories (-1: not a checked pair, or a category
    the model does not have), and that list (:func:`model_categories`)."""
    groups = geom_groups(model)
    cats = model_categories(groups)
    uniq = sorted(set(groups))
    by_pair = {(a, b): pair_category(a, b) for a in uniq for b in uniq}
    gidx = np.array([uniq.index(g) for g in groups], dtype=int)
    small = np.array([[cats.index(by_pair[(a, b)]) if by_pair[(a, b)] in cats else -1
                       for b in uniq] for a in uniq], dtype=int).reshape(len(uniq), len(uniq))
    return small[gidx[:, None], gidx[None, :]], cats


def evaluate_samples(model: mujoco.MjModel, qidx: np.ndarray, q: np.ndarray,
                     every: int = 1) -> SampleGeometry:
    """Geometry at joint samples q (N, len(qidx)); clearance every ``every`` samples (else carried).

    Per sample only MuJoCo runs (``mj_kinematics``, ``mj_collision``) and its outputs are
    copied; the contacts of all samples are then reduced to per-category minima in numpy.
    """
    d = mujoco.MjData(model)
    tip_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "torch_tip")
    wf_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "work_frame")
    catm, cats = category_matrix(model)
    margin = clearance_margin(model)
    q = np.asarray(q, dtype=float)
    N = len(q)
    qidx = np.asarray(qidx)
    nq = model.nq
    whole = len(qidx) == nq and np.array_equal(qidx, np.arange(nq))
    site_pos = np.empty((N, model.nsite, 3))
    site_mat = np.empty((N, model.nsite, 9))
    evaluated = np.zeros(N, dtype=bool)
    if N:
        evaluated[::every] = True
        evaluated[-1] = True
    c_sample: list[np.ndarray] = []
    c_geom: list[np.ndarray] = []
    c_dist: list[np.ndarray] = []
    kinematics, collision = mujoco.mj_kinematics, mujoco.mj_collision
    qpos = d.qpos
    contact = d.contact
    for i in range(N):
        if whole:
            qpos[:] = q[i]
        else:
            qpos[qidx] = q[i]
        kinematics(model, d)
        site_pos[i] = d.site_xpos
        site_mat[i] = d.site_xmat
        if evaluated[i]:
            collision(model, d)
            n = d.ncon
            if n:
                contact = d.contact
                c_geom.append(contact.geom[:n].copy())
                c_dist.append(contact.dist[:n].copy())
                c_sample.append(np.full(n, i))
    tip = site_pos[:, tip_id].copy()
    axis = site_mat[:, tip_id, 2::3].copy()
    T_u = np.zeros((N, 4, 4))
    T_u[:, :3, :3] = site_mat[:, wf_id].reshape(N, 3, 3)
    T_u[:, :3, 3] = site_pos[:, wf_id]
    T_u[:, 3, 3] = 1.0

    # per evaluated sample and category: the smallest distance below the margin and its pair
    # (the first such contact among equal distances, in MuJoCo's contact order)
    ncat = len(cats)
    best = np.full((N, ncat), margin)
    pair = np.full((N, ncat, 2), -1)
    if c_dist:
        S = np.concatenate(c_sample)
        G = np.concatenate(c_geom)
        D = np.concatenate(c_dist)
        cat = catm[G[:, 0], G[:, 1]]
        keep = (cat >= 0) & (D < margin)
        S, G, D, cat = S[keep], G[keep], D[keep], cat[keep]
        key = S * ncat + cat
        order = np.lexsort((np.arange(len(D)), D, key))
        first = order[np.r_[True, key[order][1:] != key[order][:-1]]] if len(order) else order
        best[S[first], cat[first]] = D[first]
        pair[S[first], cat[first]] = G[first]
    # carry the last evaluated sample's values to the samples in between
    ev = np.flatnonzero(evaluated)
    src = ev[np.searchsorted(ev, np.arange(N), side="right") - 1] if N else ev
    best, pair = best[src], pair[src]
    labels = [geom_label(model, g) for g in range(model.ngeom)]
    none = ("", "")
    clear = {c: best[:, k].copy() for k, c in enumerate(cats)}
    closest: dict[str, list[tuple[str, str]]] = {}
    for k, c in enumerate(cats):
        p0, p1 = pair[:, k, 0].tolist(), pair[:, k, 1].tolist()
        closest[c] = [none if a < 0 else (labels[a], labels[b]) for a, b in zip(p0, p1)]
    return SampleGeometry(tip=tip, axis=axis, T_u=T_u, clearance=clear, closest=closest)


class ClearanceProbe:
    """Smallest clearance (m) over joint samples, for choosing collision-free IK branches."""

    def __init__(self, model: mujoco.MjModel, qidx: np.ndarray):
        self.model = model
        self.qidx = qidx
        self.data = mujoco.MjData(model)
        groups = geom_groups(model)
        n = model.ngeom
        self.counts = np.zeros((n, n), dtype=bool)
        for a in range(n):
            for b in range(n):
                self.counts[a, b] = pair_category(groups[a], groups[b]) is not None
        self.margin = clearance_margin(model)

    def __call__(self, q: np.ndarray) -> float:
        d = self.data
        best = self.margin
        for row in np.atleast_2d(q):
            d.qpos[self.qidx] = row
            mujoco.mj_kinematics(self.model, d)
            mujoco.mj_collision(self.model, d)
            if d.ncon:
                g1 = d.contact.geom1[: d.ncon]
                g2 = d.contact.geom2[: d.ncon]
                dist = d.contact.dist[: d.ncon][self.counts[g1, g2]]
                if dist.size:
                    best = min(best, float(dist.min()))
        return best
