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

import dataclasses
import hashlib
import json
import math
import sys
import time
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
_OWN_KEYS = {"optimizer": str, "verify": int, "stop_passing": int, "batch": int}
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
    """The search of ``--search SCENE``: 200 candidates, seed 7, the defaults of [search]."""
    p = Path(scene)
    return SweepSpec(path=Path.cwd() / "search.toml", scene=str(p.resolve()) if p.is_file()
                     else scene, kind="search", cases=200, seed=7, timeout_s=600.0,
                     plots=False, search={})


def _module(cell: str):
    import importlib

    if cell not in PLACEMENT:
        raise InputError(f"a placement search is not built for cell {cell!r} (cells with one: "
                         f"{', '.join(PLACEMENT)})")
    return importlib.import_module(PLACEMENT[cell])


def _options(spec: SweepSpec, mod, base_data: dict) -> tuple[Any, dict]:
    fields = {f.name: f for f in dataclasses.fields(mod.SearchOptions)}
    opts, own = {}, {"optimizer": "tpe", "verify": 2, "stop_passing": 0, "batch": 8}
    for k, v in spec.search.items():
        if k in _OWN_KEYS:
            if not isinstance(v, _OWN_KEYS[k]) or isinstance(v, bool):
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
class _Evaluator:
    """Scores batches of candidates on the cluster, in candidate order."""

    def __init__(self, c, text: str, opts, cell: str, budget: int, stop_passing: int):
        self.c, self.text, self.cell = c, text, cell
        self.opts_json = json.dumps(dataclasses.asdict(opts))
        self.budget, self.stop_passing = budget, stop_passing
        self.cands: list[tuple] = []
        self.res: list[dict] = []
        self.tags: list[str] = []
        self.prog = engine.Progress(budget, label="search")
        self.t0 = time.perf_counter()
        self.first_pass_s: float | None = None

    @property
    def left(self) -> int:
        return self.budget - len(self.cands)

    def stop(self) -> bool:
        n = sum(r["passes_planned"] for r in self.res)
        return self.left <= 0 or (self.stop_passing > 0 and n >= self.stop_passing)

    def run(self, cands: list[tuple], tag: str) -> list[dict]:
        cands = cands[:self.left]
        base = len(self.cands)
        out: dict[int, dict] = {}
        items = [(f"cand-{base + i}-{hashlib.sha1(repr(c).encode()).hexdigest()[:8]}",
                  (self.text, self.opts_json, self.cell, c)) for i, c in enumerate(cands)]
        index = {k: i for i, (k, _) in enumerate(items)}

        def on(key: str, r: dict) -> None:
            out[index[key]] = r
            if r.get("passes_planned") and self.first_pass_s is None:
                self.first_pass_s = time.perf_counter() - self.t0

        engine.run_tasks(self.c, score, items, on, self.prog,
                         failed=lambda r: not r.get("passes_planned"))
        rs = [out[i] for i in range(len(cands))]
        for r in rs:
            r.setdefault("score", -10.0)
            r.setdefault("stage", "error")
            r.setdefault("passes_planned", False)
        self.cands += cands
        self.res += rs
        self.tags += [tag] * len(cands)
        return rs


def random_refine(ev: _Evaluator, search, seed: int, batch: int) -> None:
    """place_seam.py's search on ``ev.budget``: half random, half four refinement rounds."""
    rng = np.random.default_rng(seed)
    n_random = max(1, ev.budget // 2)
    draws = [_tuple(search.random(rng)) for _ in range(n_random)]
    for i in range(0, len(draws), batch):
        ev.run(draws[i:i + batch], "random")
        if ev.stop():
            return
    per = max(1, (ev.budget - len(ev.cands)) // REFINE_ROUNDS)
    mod = sys.modules[type(search).__module__]
    for k in range(REFINE_ROUNDS):
        scale = 1.0 / (2 ** k)
        order = sorted(range(len(ev.res)), key=lambda i: -ev.res[i]["score"])[:ELITE]
        n = per if k < REFINE_ROUNDS - 1 else ev.left
        cands = [_tuple(search.near(_candidate(mod, ev.cands[order[j % len(order)]]), rng,
                                    scale)) for j in range(n)]
        for i in range(0, len(cands), batch):
            ev.run(cands[i:i + batch], f"refine{k + 1}")
            if ev.stop():
                return


def tpe(ev: _Evaluator, search, seed: int, batch: int) -> None:
    """optuna's TPE sampler (multivariate), in batches of ``batch`` asked, scored, told."""
    import logging

    import optuna

    optuna.logging.set_verbosity(logging.WARNING)
    a = search.args
    sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True,
                                         n_startup_trials=max(batch, ev.budget // 4))
    study = optuna.create_study(direction="maximize", sampler=sampler)
    g = math.radians(a.grip_range_deg)
    lo_s, hi_s = (x * 1e-3 for x in a.grip_slide_mm)
    while not ev.stop():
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
        for t, r in zip(trials, ev.run(cands, "tpe")):
            study.tell(t, r["score"])


# ----------------------------------------------------------------------------- the command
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
    with engine.client(scheduler, workers) as c:
        nw = engine.n_workers(c)
        sys.stderr.write(f"search: {spec.cases} candidates for {spec.scene} ({own['optimizer']},"
                         f" seed {spec.seed}) on {nw} worker{'s' if nw != 1 else ''}\n")
        ev = _Evaluator(c, text, opts, cell, spec.cases, own["stop_passing"])
        (tpe if own["optimizer"] == "tpe" else random_refine)(ev, search, spec.seed,
                                                              own["batch"])
        t_search = time.perf_counter() - t0
        order = sorted(range(len(ev.res)), key=lambda i: -ev.res[i]["score"])
        passing = [i for i in order if ev.res[i]["passes_planned"]]
        verified: dict[int, dict] = {}
        case_of: dict[int, cases_mod.Case] = {}
        best = None
        pool = passing   # nothing passing the planned checks: no full run would pass
        for rnd in range(3):
            batch = [i for i in pool if i not in verified][:own["verify"]]
            if not batch or own["verify"] == 0:
                break
            for i in batch:
                vals = mod.candidate_values(search, _candidate(mod, ev.cands[i]))
                case_of[i] = cases_mod._case(i, spec, data, vals)
            done = run_cases(c, out, [case_of[i] for i in batch], spec.timeout_s,
                             label="verify")
            for i in batch:
                verified[i] = done[case_of[i].id]
            ok = [i for i in batch if verified[i].get("report", {}).get("passed")]
            if ok:
                best = ok[0]
                break
    t_total = time.perf_counter() - t0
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
    results.write_csv(out / "results.csv", rows)
    n_pass = len(passing)
    lines = [f"- base scene: `{spec.scene}`; optimizer {own['optimizer']}; seed {spec.seed}; "
             f"{len(ev.cands)} of {spec.cases} candidates"
             + (f" (stopped at {own['stop_passing']} passing)" if len(ev.cands) < spec.cases
                else ""),
             f"- {n_pass} pass the planned checks; first after {ev.first_pass_s or float('nan'):.0f}"
             f" s; search {t_search:.0f} s, with the full runs {t_total:.0f} s on {nw} workers",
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
