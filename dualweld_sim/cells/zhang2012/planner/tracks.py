"""Branch choice: r1's torch branch at the spot and r2's track per weld arc, the combination of
r2's tracks chosen as a whole (``choose_tracks``). Joints in rad, speeds as ratios of the limit.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ....robots.arm import Arm
from .clearance import Clearance, track_clearance
from .context import PassContext

#: a per-sample joint step above this many times the speed limit means a branch jump
BRANCH_JUMP_FACTOR = 4.0
#: speed ratios of r2's arc-1 start branches within this relative tolerance tie (the wrist-flip
#: pair theta4 + pi, -theta5, theta6 + pi has the same joint speeds: equal up to rounding)
RATIO_RTOL = 1e-6
#: joint-motion lengths (weighted rad) are compared in steps of this, so rounding cannot decide
LENGTH_QUANTUM = 1e-6
#: at most this many joint-space moves are probed when choosing r2's branches
MAX_MOVE_PROBES = 32

MoveCheck = Callable[[str, np.ndarray, np.ndarray], bool]


def _margin(arm: Arm, q: np.ndarray) -> float:
    """Smallest distance to a joint limit as a fraction of that joint's range."""
    lo, hi = arm.limits.lower, arm.limits.upper
    return float(np.min(np.minimum(q - lo, hi - q) / (hi - lo)))


def _track_score(arm: Arm, res, dt: float) -> tuple[bool, float]:
    """(usable, worst speed ratio) of a tracked joint path sampled every dt."""
    if not np.all(res.ok):
        return False, np.inf
    v = np.abs(np.diff(res.q, axis=0)) / dt / arm.limits.max_speed
    ratio = float(v.max()) if len(v) else 0.0
    return ratio <= BRANCH_JUMP_FACTOR, ratio


def _same_geometry(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether joint paths a and b (K, n) rad differ by whole turns only, sample for sample
    (2 pi twins: every link in the same place, so the same clearance)."""
    if a.shape != b.shape:
        return False
    d = a - b
    return bool(np.abs(d - 2.0 * np.pi * np.rint(d / (2.0 * np.pi))).max() < 1e-9)


class _TwinClearance:
    """Clearance of joint paths, computed once per class of 2 pi twins: a path that is another
    one's twin (:func:`_same_geometry`) reuses its answer (an arm with +-360 deg joints has
    up to 64 twins of every track)."""

    def __init__(self, measure: Callable[[np.ndarray], float]):
        self.measure = measure
        self.known: list[tuple[np.ndarray, float]] = []

    def __call__(self, q: np.ndarray) -> float:
        for ref, value in self.known:
            if _same_geometry(ref, q):
                return value
        value = float(self.measure(q))
        self.known.append((q, value))
        return value


def _distinct_modulo_turns(q: np.ndarray) -> list[np.ndarray]:
    """The rows of q (k, n) that are not 2 pi twins of an earlier row (same geometry)."""
    out: list[np.ndarray] = []
    for row in q:
        if not any(_same_geometry(row[None], o[None]) for o in out):
            out.append(row)
    return out


@dataclass(frozen=True)
class R1Branch:
    """r1's chosen approach: joints (n_app, 6) rad from lifted to the weld pose, and whether
    it keeps the clearance to r2 at arc 1's start."""

    q: np.ndarray
    clear: bool


def choose_r1_branch(ctx: PassContext, arm: Arm, clearance: Clearance | None,
                     arm2: Arm | None = None, q_ref: np.ndarray | None = None
                     ) -> R1Branch | None:
    """r1's usable branch from the weld pose up to lifted that clears r2 at arc 1's start in one
    of r2's configurations there (which one r2 takes is chosen later, against r1's), then the
    farthest from joint limits (with ``q_ref`` (6,) rad, e.g. the previous weld pass's lifted
    pose: the nearest to it, then the farthest from limits); None if no branch is usable.
    ``arm`` is r1, ``arm2`` r2 (default the same arm)."""
    r2_first = (arm if arm2 is None else arm2).ik(ctx.arcs[0].targets[0])
    # r2's twins stand where r2 stands: one guess per configuration in space
    q2_guesses = _distinct_modulo_turns(r2_first) if len(r2_first) else [np.zeros(6)]
    best = None
    starts = arm.ik(ctx.T_weld1)
    many = arm.track(ctx.T_app[::-1], starts) if len(starts) else None  # weld pose -> lifted
    clear_of = _TwinClearance(lambda q: any(
        track_clearance(clearance, q, q2) >= ctx.min_clearance for q2 in q2_guesses))
    for c in range(len(starts)):
        res = many.row(c)
        usable, _ = _track_score(arm, res, ctx.dt)
        if usable:
            clear = bool(clear_of(res.q)) if clearance is not None else True
            score = (clear, _margin(arm, res.q)) if q_ref is None else \
                (clear, -round(float(np.sum(arm.weights * np.abs(res.q[-1] - q_ref))), 6),
                 _margin(arm, res.q))
            if best is None or score > best[0]:
                best = (score, res.q[::-1])
    return None if best is None else R1Branch(best[1], best[0][0])


@dataclass(frozen=True)
class TrackOption:
    """One usable r2 track of a weld arc: joints (n, 6) rad, whether its clearance probe is
    below the limit, its worst joint speed ratio and its joint-range margin (fraction)."""

    q: np.ndarray
    blocked: bool
    ratio: float
    margin: float


def r2_track_options(ctx: PassContext, arm: Arm, clearance: Clearance | None,
                     q1_weld: np.ndarray | list[np.ndarray]) -> list[list[TrackOption]]:
    """Per weld arc, r2's tracks from every start configuration that are continuous, each
    probed against r1 holding the torch at q1_weld (6,) rad (or, per arc, along r1's weld
    joints q1_weld[n] (n_k, 6)); stops at the first arc with none (fewer lists than arcs)."""
    options: list[list[TrackOption]] = []
    for n, arc in enumerate(ctx.arcs):
        q1 = q1_weld[n] if isinstance(q1_weld, list) else q1_weld
        opts = []
        starts = arm.ik(arc.targets[0])
        many = arm.track(arc.targets, starts) if len(starts) else None
        gap = _TwinClearance(lambda q, q1=q1: track_clearance(clearance, q1, q))
        for c in range(len(starts)):
            res = many.row(c)
            usable, ratio = _track_score(arm, res, ctx.dt)
            if usable:
                blocked = clearance is not None and gap(res.q) < ctx.min_clearance
                opts.append(TrackOption(res.q, bool(blocked), ratio, _margin(arm, res.q)))
        if not opts:
            break
        options.append(opts)
    return options


def ratio_classes(ratios: list[float], rtol: float = RATIO_RTOL) -> list[int]:
    """Rank of each ratio after grouping ratios within ``rtol`` of the smallest of a group."""
    order = np.argsort(ratios, kind="stable")
    cls = [0] * len(ratios)
    rank, first = -1, None
    for i in order:
        r = ratios[i]
        if first is None or r > first * (1.0 + rtol) + 1e-15:
            rank, first = rank + 1, r
        cls[i] = rank
    return cls


@dataclass(frozen=True)
class TrackChoice:
    """r2's chosen option per arc, whether every joint-space move was accepted (True when
    nothing was probed, as without a clearance probe), how many moves were probed, and whether
    the choice needed ``alt_ok`` (a move made with r1 out of the way) for some move."""

    index: list[int]
    moves_clear: bool
    probed: int
    alt: bool = False


@dataclass
class _Frontier:
    """The open partial combinations of one search, cheapest first (ties: first pushed)."""

    heap: list = field(default_factory=list)
    count: int = 0

    def push(self, cost: tuple, path: tuple, edge: tuple | None) -> None:
        """Open ``path`` (option per arc so far; -1 last once back home) at ``cost``, reached
        by the joint-space move ``edge`` (None: no motion)."""
        heapq.heappush(self.heap, (cost, self.count, path, edge))
        self.count += 1

    def pop(self) -> tuple[tuple, tuple, tuple | None]:
        """(cost, path, edge) of the cheapest open combination, removed."""
        cost, _, path, edge = heapq.heappop(self.heap)
        return cost, path, edge


class _TrackSearch:
    """The lazy Dijkstra of ``choose_tracks`` over (arc 1 option, arc, option). A partial
    combination's cost is (blocked weld tracks, arc 1's ratio class, weighted joint motion in
    LENGTH_QUANTUM units, -arc 1's margin rounded); ``move_ok``'s answers are kept across runs."""

    def __init__(self, options: list[list[TrackOption]], weights: np.ndarray,
                 home2: np.ndarray | None, move_ok: MoveCheck | None, alt_ok: MoveCheck | None,
                 budget: int):
        self.options, self.weights, self.home2 = options, weights, home2
        self.move_ok, self.alt_ok, self.budget = move_ok, alt_ok, budget
        self.cls = ratio_classes([o.ratio for o in options[0]])
        self.n_arcs = len(options)
        self.plain: dict[tuple, bool] = {}
        self._starts: dict[int, np.ndarray] = {}

    def units(self, a: np.ndarray, b: np.ndarray) -> int:
        """Weighted joint motion a -> b (6,) rad in LENGTH_QUANTUM steps."""
        return round(float(np.sum(self.weights * np.abs(b - a))) / LENGTH_QUANTUM)

    def units_to(self, a: np.ndarray, k: int) -> list[int]:
        """:meth:`units` from a (6,) to the start of every option of arc k, in one numpy call
        (the same sums, row by row)."""
        if k not in self._starts:
            self._starts[k] = np.array([o.q[0] for o in self.options[k]])
        d = np.sum(self.weights * np.abs(self._starts[k] - a), axis=-1)
        return [round(float(v) / LENGTH_QUANTUM) for v in d]

    def move_ends(self, edge: tuple) -> tuple[str, np.ndarray, np.ndarray]:
        """(kind, r2 joints from, r2 joints to) of a move edge: ("start", c1), ("between", k,
        o0, o1) or ("home", c1 or -1, k, o0); home is arc 1's start without home2."""
        kind = edge[0]
        if kind == "start":
            return kind, self.home2, self.options[0][edge[1]].q[0]
        if kind == "between":
            _, k, o0, o1 = edge
            return kind, self.options[k][o0].q[-1], self.options[k + 1][o1].q[0]
        _, c1, k, o0 = edge
        b = self.home2 if self.home2 is not None else self.options[0][c1].q[0]
        return kind, self.options[k][o0].q[-1], b

    def seed(self) -> _Frontier:
        """A frontier holding arc 1's options, each reached from home2 if given."""
        frontier = _Frontier()
        for c1, o in enumerate(self.options[0]):
            edge = None
            d = 0
            if self.home2 is not None:
                d = self.units(self.home2, o.q[0])
                edge = ("start", c1) if d else None
            frontier.push((int(o.blocked), self.cls[c1], d, round(-o.margin, 9)), (c1,), edge)
        return frontier

    def expand(self, frontier: _Frontier, cost: tuple, path: tuple) -> None:
        """Open the successors of ``path``: each option of the next arc, or the move home."""
        k = len(path) - 1
        last = self.options[k][path[-1]].q[-1]
        if k + 1 < self.n_arcs:
            for o1, (opt, d) in enumerate(zip(self.options[k + 1], self.units_to(last, k + 1))):
                nxt = (cost[0] + int(opt.blocked), cost[1], cost[2] + d, cost[3])
                frontier.push(nxt, path + (o1,), ("between", k, path[-1], o1) if d else None)
        else:
            target = self.home2 if self.home2 is not None else self.options[0][path[0]].q[0]
            d = self.units(last, target)
            # the move home depends on arc 1's start only when that start is home
            key_c1 = path[0] if self.home2 is None else -1
            frontier.push((cost[0], cost[1], cost[2] + d, cost[3]), path + (-1,),
                          ("home", key_c1, k, path[-1]) if d else None)

    def probe(self, edge: tuple, cache: dict[tuple, bool], alt: bool) -> int:
        """Answer ``edge`` into ``cache`` (move_ok, reused across runs, then with ``alt``
        alt_ok where move_ok refuses); the number of checks made."""
        kind, a, b = self.move_ends(edge)
        made = 0
        if edge not in self.plain:
            self.plain[edge] = bool(self.move_ok(kind, a, b))
            made += 1
        cache[edge] = self.plain[edge]
        if alt and not cache[edge]:
            cache[edge] = bool(self.alt_ok(kind, a, b))
            made += 1
        return made

    def run(self, check: bool, alt: bool = False) -> tuple[list[int] | None, int]:
        """(the best combination whose moves pass, or ignoring the moves unless ``check``;
        None if none within ``budget`` checks) and the number of checks made."""
        cache: dict[tuple, bool] = {}
        probed = 0
        frontier = self.seed()
        done: set = set()
        while frontier.heap:
            cost, path, edge = frontier.pop()
            node = (path[0], len(path), path[-1])
            if node in done:
                continue
            if check and edge is not None:
                if edge not in cache:
                    if probed >= self.budget:
                        return None, probed
                    probed += self.probe(edge, cache, alt)
                if not cache[edge]:
                    continue
            done.add(node)
            if len(path) == self.n_arcs + 1:  # back home: the best combination
                return list(path[:-1]), probed
            self.expand(frontier, cost, path)
        return None, probed


def choose_tracks(options: list[list[TrackOption]], weights: np.ndarray,
                  home2: np.ndarray | None, move_ok: MoveCheck | None,
                  budget: int = MAX_MOVE_PROBES, alt_ok: MoveCheck | None = None
                  ) -> TrackChoice:
    """r2's track per arc: lexicographically the fewest weld tracks below the clearance, then
    arc 1's speed ratio (ties within RATIO_RTOL), then the least weighted joint motion of all
    the joint-space moves (to the start if ``home2`` is given, between the arcs, back home;
    home is arc 1's start otherwise), then arc 1's larger joint margin; among those, the best
    combination whose every move ``move_ok(kind, q2_from, q2_to)`` accepts ("start", "between",
    "home"). A lazy Dijkstra over (arc 1 option, arc, option): a move is probed only when the
    best partial plan so far ends with it; a refused move is dropped. If no combination passes
    within ``budget`` probed moves and ``alt_ok`` is given, the search is repeated accepting a
    move that ``move_ok`` or else ``alt_ok`` (the same move made another way, e.g. with r1 out of
    the way) accepts (``alt`` True; ``budget`` more probes; ``move_ok``'s answers are reused), so
    a combination whose plain moves all clear is always taken as without ``alt_ok``. If still
    none passes, the best ignoring the moves is returned (moves_clear False).
    """
    search = _TrackSearch(options, weights, home2, move_ok, alt_ok, budget)
    probed = 0
    if move_ok is not None:
        best, probed = search.run(True)
        if best is not None:
            return TrackChoice(best, True, probed)
        if alt_ok is not None:
            best, more = search.run(True, alt=True)
            probed += more
            if best is not None:
                return TrackChoice(best, True, probed, alt=True)
    best, _ = search.run(False)
    return TrackChoice(best, move_ok is None, probed)
