"""``kind = "search"``: the placement search of a cell (for now the two-robot cell's,
``cells/zhang2012/placement``), its candidates scored on Dask workers by the planned checks, the
best placements verified by full runs, the best written as ``best.toml``.

Two optimizers on the same budget (``[sweep] cases`` candidates), chosen by
``[search] optimizer``:

- ``"random"``: place_seam.py's random search plus refinement: half the budget drawn at random
  over the box, the other half in four rounds of Gaussian refinement around the five best
  (scale 1, 1/2, 1/4, 1/8);
- ``"tpe"``: optuna's TPE sampler (multivariate, seeded), asked and told in fixed batches.

Both are deterministic for a seed whatever the number of workers: candidates go out in batches
of a fixed size (``batch``) and results are taken in candidate order. ``stop_passing = K``
stops after the first batch that brings the candidates passing the planned checks to K. Then the
``verify`` best passing candidates (rounded to 0.01 mm / deg as written) are run in full, each a
case under ``cases/<id>/`` like a sweep's; if none passes, the next ones, up to three rounds.
"""
from __future__ import annotations

import collections
import dataclasses
import hashlib
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from . import cases as cases_mod
from . import engine, results, scenetoml
from .spec import SweepSpec

#: the placement search of each cell kind that has one (module with Search, SearchOptions,
#: Candidate, candidate_values)
PLACEMENT = {"zhang2012": "dualweld_sim.cells.zhang2012.placement"}
OPTIMIZERS = ("random", "tpe")
_OWN_KEYS = {"optimizer": str, "verify": int, "stop_passing": int, "batch": int,
             "from_scene": bool}
REFINE_ROUNDS = 4
ELITE = 5


def supports(cell: str) -> bool:
    """Whether scenes of this cell kind can be searched (for the hint of a failing run)."""
    return cell in PLACEMENT


def hint(scene_path: Path | str, cell: str) -> str | None:
    """One line suggesting the search command for a failing scene, or None."""
    if not supports(cell):
        return None
    name = Path(scene_path).stem
    return (f"  hint: search a placement for it: dualweld sweep --search {scene_path} "
            f"--out search_{name}")


def default_spec(scene: str, out: Path) -> SweepSpec:
    """The search of ``--search SCENE``: up to 200 candidates, seed 7, the defaults of
    [search] but ``stop_passing = 1`` (stop at the first placement a full run passes)."""
    p = Path(scene)
    return SweepSpec(path=Path.cwd() / "search.toml", scene=str(p.resolve()) if p.is_file()
                     else scene, kind="search", cases=200, seed=7, timeout_s=600.0,
                     plots=False, search={"stop_passing": 1})


def _module(cell: str):
    import importlib

    if cell not in PLACEMENT:
        raise InputError(f"a placement search is not built for cell {cell!r} (cells with one: "
                         f"{', '.join(PLACEMENT)})")
    return importlib.import_module(PLACEMENT[cell])


def _options(spec: SweepSpec, mod, base_data: dict) -> tuple[Any, dict]:
    fields = {f.name: f for f in dataclasses.fields(mod.SearchOptions)}
    opts, own = {}, {"optimizer": "tpe", "verify": 2, "stop_passing": 0, "batch": 8,
                     "from_scene": True}
    for k, v in spec.search.items():
        if k in _OWN_KEYS:
            if not isinstance(v, _OWN_KEYS[k]) or (isinstance(v, bool) and _OWN_KEYS[k] is not bool):
                raise InputError(f"{spec.path.name}: [search] {k}: expected a "
                                 f"{_OWN_KEYS[k].__name__}, got {v!r}")
            own[k] = v
        elif k in fields:
            opts[k] = tuple(v) if isinstance(v, list) else v
        else:
            raise InputError(f"{spec.path.name}: [search] {k}: unknown key (keys: "
                             f"{', '.join(sorted(set(fields) | set(_OWN_KEYS)))})")
    if own["optimizer"] not in OPTIMIZERS:
        raise InputError(f"{spec.path.name}: [search] optimizer: {own['optimizer']!r} is not "
                         f"one of {', '.join(OPTIMIZERS)}")
    if own["batch"] < 1 or own["verify"] < 0:
        raise InputError(f"{spec.path.name}: [search] batch >= 1 and verify >= 0")
    if "guided" not in opts and scenetoml.get(base_data, "workpiece.type") == "bent_pipe":
        opts["guided"] = False   # the mitre's 150 deg outside angle: see docs/zhang2012.md
    try:
        return mod.SearchOptions(**opts), own
    except TypeError as exc:
        raise InputError(f"{spec.path.name}: [search]: {exc}") from None


# ----------------------------------------------------------------------------- worker side
_SEARCHES: dict[str, Any] = {}


def _search_for(text: str, opts_json: str, cell: str):
    key = hashlib.sha256((text + opts_json).encode()).hexdigest()
    if key not in _SEARCHES:
        import tempfile

        from .. import scene

        mod = _module(cell)
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "scene.toml"
            p.write_text(text, encoding="utf-8")
            sc = scene.load(p)
        _SEARCHES.clear()
        _SEARCHES[key] = mod.Search(sc, mod.SearchOptions(**json.loads(opts_json)))
    return _SEARCHES[key]


def score(text: str, opts_json: str, cell: str, cand: tuple) -> dict:
    """Score one candidate (spot m x3, yaw, roll, grip rad, flip, start, slide m) on a worker."""
    from ..seams.blas_threads import single_blas_thread
    from .worker import _one_thread

    _one_thread()
    import logging

    logging.getLogger("dualweld_sim").setLevel(logging.ERROR)
    try:
        with single_blas_thread():
            s = _search_for(text, opts_json, cell)
            mod = _module(cell)
            r = s.evaluate(_candidate(mod, cand))
        return {"score": float(r.score), "stage": r.stage,
                "clearance_mm": float(r.clearance) * 1e3, "others_mm": float(r.others) * 1e3,
                "speed": float(r.speed), "accel": float(r.accel),
                "margin_deg": math.degrees(r.margin), "closest": r.closest, "detail": r.detail,
                "passes_planned": bool(s.passes(r))}
    except Exception as exc:  # noqa: BLE001 - the row carries it
        return {"error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:400],
                "score": -10.0, "stage": "error", "passes_planned": False}


def _candidate(mod, t: tuple):
    return mod.Candidate(spot=np.array(t[:3], float), yaw=t[3], roll=t[4], grip=t[5],
                         flip=int(t[6]), start=t[7], slide=t[8])


def _tuple(c) -> tuple:
    return (*(float(x) for x in c.spot), float(c.yaw), float(c.roll), float(c.grip),
            int(c.flip), float(c.start), float(c.slide))


# ----------------------------------------------------------------------------- optimizers
@dataclasses.dataclass
class _Batch:
    """Candidates in flight: their first index, the candidates, the round's tag, the
    optimizer's own record (optuna's trials) and the futures ({future: key})."""

    base: int
    cands: list[tuple]
    tag: str
    meta: Any
    keys: list[str]
    futs: dict


class _Evaluator:
    """Scores batches of candidates on the cluster, ``DEPTH`` batches in flight, each batch's
    results taken in candidate order once all of it is in: what is asked next depends only on
    the batches before, never on which worker finished first."""

    DEPTH = 2

    def __init__(self, c, text: str, opts, cell: str, budget: int,
                 stop: Callable[[], bool] = lambda: False,
                 on_batch: Callable[[], None] = lambda: None):
        self.c, self.text, self.cell = c, text, cell
        self.opts_json = json.dumps(dataclasses.asdict(opts))
        self.budget, self.stop, self.on_batch = budget, stop, on_batch
        self.asked = 0
        self.pending: collections.deque[_Batch] = collections.deque()
        self.cands: list[tuple] = []
        self.res: list[dict] = []
        self.tags: list[str] = []
        self.prog = engine.Progress(budget, label="search")
        self.t0 = time.perf_counter()
        self.first_pass_s: float | None = None

    @property
    def left(self) -> int:
        """Candidates that may still be asked."""
        return self.budget - self.asked

    def submit(self, cands: list[tuple], tag: str, meta: Any = None) -> None:
        cands = cands[:self.left]
        keys = [f"cand-{self.asked + i}-{hashlib.sha1(repr(c).encode()).hexdigest()[:8]}"
                for i, c in enumerate(cands)]
        futs = engine.submit(self.c, score, [(k, (self.text, self.opts_json, self.cell, c))
                                             for k, c in zip(keys, cands)])
        self.pending.append(_Batch(self.asked, cands, tag, meta, keys, futs))
        self.asked += len(cands)

    def collect(self) -> tuple[_Batch, list[dict]]:
        """The oldest batch in flight, waited for: (batch, its results in candidate order)."""
        b = self.pending.popleft()
        out: dict[str, dict] = {}

        def on(key: str, r: dict) -> None:
            out[key] = r
            if r.get("passes_planned") and self.first_pass_s is None:
                self.first_pass_s = time.perf_counter() - self.t0

        engine.collect(self.c, b.futs, on, self.prog,
                       failed=lambda r: not r.get("passes_planned"))
        rs = [out[k] for k in b.keys]
        for r in rs:
            r.setdefault("score", -10.0)
            r.setdefault("stage", "error")
            r.setdefault("passes_planned", False)
        self.cands += b.cands
        self.res += rs
        self.tags += [b.tag] * len(b.cands)
        return b, rs

    def cancel(self) -> None:
        """Drop the batches still in flight (the search stopped)."""
        for b in self.pending:
            self.c.cancel(list(b.futs))
        self.pending.clear()

    def drive(self, propose: Callable[[], tuple | None],
              tell: Callable[[_Batch, list[dict]], None]) -> None:
        """Keep ``DEPTH`` batches in flight: ``propose()`` gives the next (candidates, tag,
        meta), or None when it needs every batch in flight told first; ``tell`` gets each
        batch's results; stops when the budget is asked and told, or ``stop()`` says so."""
        while True:
            while len(self.pending) < self.DEPTH and self.left > 0:
                nxt = propose()
                if nxt is None or not nxt[0]:
                    break
                self.submit(*nxt)
            if not self.pending:
                return
            b, rs = self.collect()
            tell(b, rs)
            self.on_batch()
            if self.stop():
                self.cancel()
                return


def random_refine(ev: _Evaluator, search, seed: int, batch: int,
                  first: list[tuple] = ()) -> None:
    """place_seam.py's search on ``ev.budget``: ``first`` (the scene's own placement), then
    half the budget random, the rest in four refinement rounds around the five best so far."""
    rng = np.random.default_rng(seed)
    n_random = max(1, ev.budget // 2)
    draws = list(first) + [_tuple(search.random(rng)) for _ in range(n_random - len(first))]
    mod = sys.modules[type(search).__module__]
    state = {"queue": [(c, "random") for c in draws], "round": 0, "per": None}

    def propose():
        if not state["queue"]:
            k = state["round"]
            if k >= REFINE_ROUNDS or ev.pending:   # a round is drawn from all before it
                return None
            if state["per"] is None:
                state["per"] = max(1, ev.left // REFINE_ROUNDS)
            order = sorted(range(len(ev.res)), key=lambda i: -ev.res[i]["score"])[:ELITE]
            n = state["per"] if k < REFINE_ROUNDS - 1 else ev.left
            state["queue"] = [(_tuple(search.near(_candidate(mod, ev.cands[order[j % len(
                order)]]), rng, 1.0 / (2 ** k))), f"refine{k + 1}") for j in range(n)]
            state["round"] = k + 1
        take, state["queue"] = state["queue"][:batch], state["queue"][batch:]
        return [c for c, _ in take], take[0][1], None

    ev.drive(propose, lambda b, rs: None)


def tpe(ev: _Evaluator, search, seed: int, batch: int, first: list[tuple] = ()) -> None:
    """optuna's TPE sampler (multivariate, constant liar for the batches in flight), asked
    and told in batches of ``batch``; ``first`` (the scene's own placement) enqueued."""
    import logging

    import optuna

    optuna.logging.set_verbosity(logging.WARNING)
    a = search.args
    sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True,
                                         n_startup_trials=max(batch, ev.budget // 4))
    study = optuna.create_study(direction="maximize", sampler=sampler)
    g = math.radians(a.grip_range_deg)
    lo_s, hi_s = (x * 1e-3 for x in a.grip_slide_mm)
    for c in first:
        p = {"spot_x": c[0], "spot_y": c[1], "spot_z": c[2], "yaw": c[3], "roll": c[4]}
        p = {k: (min(max(v, float(search.lo[i])), float(search.hi[i])) if i < 3 else v)
             for i, (k, v) in enumerate(p.items())}
        p.update({k: v for k, v, on in (("grip", c[5], not a.fixed_grip),
                                        ("flip", c[6], a.flip),
                                        ("start", c[7], search.closed and a.vary_start),
                                        ("slide", c[8], hi_s > lo_s)) if on})
        study.enqueue_trial(p)

    def propose():
        trials, cands = [], []
        for _ in range(min(batch, ev.left)):
            t = study.ask()
            spot = [t.suggest_float(f"spot_{ax}", float(search.lo[i]), float(search.hi[i]))
                    for i, ax in enumerate("xyz")]
            yaw = t.suggest_float("yaw", -math.pi, math.pi)
            roll = t.suggest_float("roll", -math.pi, math.pi)
            grip = 0.0 if a.fixed_grip else t.suggest_float("grip", -g, g)
            flip = t.suggest_int("flip", 0, 1) if a.flip else 0
            start = t.suggest_float("start", 0.0, 1.0) if search.closed and a.vary_start else 0.0
            slide = t.suggest_float("slide", lo_s, hi_s) if hi_s > lo_s else 0.0
            trials.append(t)
            cands.append((*spot, yaw, roll, grip, flip, start, slide))
        return cands, "tpe", trials

    def tell(b: _Batch, rs: list[dict]) -> None:
        for t, r in zip(b.meta, rs):
            study.tell(t, r["score"])

    ev.drive(propose, tell)


# ----------------------------------------------------------------------------- the command
def _rows(ev: "_Evaluator", mod, search, verified: dict[int, dict],
          case_of: dict[int, cases_mod.Case]) -> list[dict[str, Any]]:
    """results.csv of a search: one row per candidate scored so far, in candidate order (the
    verified ones with their full run's row)."""
    rows = []
    for i, (cand, r) in enumerate(zip(ev.cands, ev.res)):
        vals = mod.candidate_values(search, _candidate(mod, cand))
        row: dict[str, Any] = {"case": i, "id": case_of[i].id if i in case_of else "",
                               "round": ev.tags[i], **results.value_columns(vals),
                               "stage": r["stage"], "score": r["score"],
                               "passes_planned": r["passes_planned"],
                               "planned_clearance_mm": r.get("clearance_mm", float("nan")),
                               "planned_speed_ratio": r.get("speed", float("nan")),
                               "planned_accel_ratio": r.get("accel", float("nan")),
                               "range_margin_deg": r.get("margin_deg", float("nan")),
                               "closest": r.get("closest", ""),
                               "detail": r.get("detail", "") or r.get("error", "")}
        if i in verified:
            full = results.row(i, case_of[i].id, {}, verified[i])
            row.update({k: v for k, v in full.items() if k not in ("case", "id")})
        rows.append(row)
    return rows


def run_search(spec: SweepSpec, out: Path, scheduler: str | None, workers: int | None) -> int:
    """Search, verify, write results.csv / summary.md / best.toml: exit 0 when a verified
    placement passes, 1 otherwise."""
    from .. import scene as scene_mod
    from .run import run_cases, write_atomic

    t0 = time.perf_counter()
    path, data = cases_mod.base_data(spec)
    text = scenetoml.dumps(data, header=f"dualweld sweep search of {spec.scene}")
    from ..scenefile.envelope import DEFAULT_CELL

    cell = str(scenetoml.get(data, "scene.cell") or DEFAULT_CELL)
    mod = _module(cell)
    opts, own = _options(spec, mod, data)
    cases_mod.check_scene_text(text, f"{spec.path.name}: the base scene")
    out.mkdir(parents=True, exist_ok=True)
    if spec.path.is_file():
        write_atomic(out / "sweep.toml", spec.path.read_text(encoding="utf-8"))
    import tempfile

    with tempfile.TemporaryDirectory() as d:   # the client's own Search draws the candidates
        p = Path(d) / "scene.toml"
        p.write_text(text, encoding="utf-8")
        search = mod.Search(scene_mod.load(p), opts)
    verified: dict[int, dict] = {}
    case_of: dict[int, cases_mod.Case] = {}
    state: dict[str, Any] = {"best": None, "target": own["stop_passing"]}

    def verify_round(c) -> bool:
        """Full runs of the ``verify`` best passing candidates not run yet (the rounded scene
        keys, each a case under cases/); True once one passes."""
        order = sorted(range(len(ev.res)), key=lambda i: -ev.res[i]["score"])
        todo = [i for i in order if ev.res[i]["passes_planned"] and i not in verified]
        todo = todo[:own["verify"]]
        if not todo:
            return False
        for i in todo:
            vals = mod.candidate_values(search, _candidate(mod, ev.cands[i]))
            case_of[i] = cases_mod._case(i, spec, data, vals)
        done = run_cases(c, out, [case_of[i] for i in todo], spec.timeout_s, label="verify",
                         priority=1)
        for i in todo:
            verified[i] = done[case_of[i].id]
        ok = [i for i in todo if verified[i].get("report", {}).get("passed")]
        if ok:
            state["best"] = ok[0]
            state["verified_s"] = time.perf_counter() - t0
        write_rows()
        return bool(ok)

    def stop() -> bool:
        """After each batch: with ``stop_passing`` K, once K candidates pass the planned
        checks, verify; stop when a full run passes, else search on for one more."""
        n = sum(r["passes_planned"] for r in ev.res)
        if own["verify"] == 0 or state["target"] <= 0 or n < state["target"]:
            return False
        if verify_round(ev.c):
            return True
        state["target"] = n + 1
        return False

    def write_rows() -> None:
        results.write_csv(out / "results.csv", _rows(ev, mod, search, verified, case_of))

    with engine.client(scheduler, workers) as c:
        nw = engine.n_workers(c)
        sys.stderr.write(f"search: {spec.cases} candidates for {spec.scene} ({own['optimizer']},"
                         f" seed {spec.seed}) on {nw} worker{'s' if nw != 1 else ''}\n")
        ev = _Evaluator(c, text, opts, cell, spec.cases, stop=stop, on_batch=write_rows)
        first = [_tuple(search.scene_candidate())] if own["from_scene"] else []
        (tpe if own["optimizer"] == "tpe" else random_refine)(ev, search, spec.seed,
                                                              own["batch"], first)
        t_search = time.perf_counter() - t0
        for _ in range(3):   # the search ended without a verified pass: the best not run yet
            if state["best"] is not None or own["verify"] == 0 or not any(
                    r["passes_planned"] and i not in verified for i, r in enumerate(ev.res)):
                break
            verify_round(c)
    passing = [i for i in range(len(ev.res)) if ev.res[i]["passes_planned"]]
    best = state["best"]
    t_total = time.perf_counter() - t0
    rows = _rows(ev, mod, search, verified, case_of)
    results.write_csv(out / "results.csv", rows)
    n_pass = len(passing)
    lines = [f"- base scene: `{spec.scene}`; optimizer {own['optimizer']}; seed {spec.seed}; "
             f"{len(ev.cands)} of {spec.cases} candidates"
             + (f" (stopped at a verified pass after {state['verified_s']:.0f} s)"
                if len(ev.cands) < spec.cases and best is not None else ""),
             f"- {n_pass} pass the planned checks; the first after "
             f"{ev.first_pass_s or float('nan'):.0f} s; search (with its full runs) "
             f"{t_search:.0f} s, in all {t_total:.0f} s on {nw} worker{'s' if nw != 1 else ''}",
             f"- verified by full runs: {len(verified)}, passed "
             f"{sum(1 for v in verified.values() if v.get('report', {}).get('passed'))}"]
    if best is not None:
        bd = json.loads(json.dumps(data))
        base_out = scenetoml.read(path).get("output")
        if base_out is not None:
            bd["output"] = base_out
        for k, v in mod.candidate_values(search, _candidate(mod, ev.cands[best])).items():
            scenetoml.put(bd, k, v)
        r = ev.res[best]
        write_atomic(out / "best.toml", scenetoml.dumps(bd, header=(
            f"placement found by dualweld sweep (search of {spec.scene}, {own['optimizer']}, "
            f"seed {spec.seed}): candidate {best}, score {r['score'] * 1e3:.2f}, planned "
            f"clearance {r['clearance_mm']:.1f} mm; verified by a full run (case "
            f"{case_of[best].id})")))
        m = verified[best]["report"]["metrics"]
        lines.append(f"- best: candidate {best} (case `{case_of[best].id}`), min clearance "
                     f"{m['min_clearance_mm']:.1f} mm, simulated deviation "
                     f"{m['max_seam_deviation_mm']:.3g} mm: `best.toml`")
    (out / "summary.md").write_text("# Placement search\n\n" + "\n".join(lines) + "\n",
                                    encoding="utf-8")
    sys.stdout.write("\n".join(ln[2:] for ln in lines) + "\n")
    return 0 if best is not None else 1
