"""``program check``: read a program back, run it as the controller would
(``program.controller``), simulate the result in the run's MuJoCo model and put it through the
run's checks, against the planned seam and joints of the run it was exported from.

The seam reference of each welding sample is the planned seam (seam.csv, the welding segment
the arc run belongs to) at the point nearest the program's commanded torch tip; the checks'
limits are the run's, except that the program's own (commanded) path may leave the planned
seam by the export tolerance, and the torch and downhand angles by the larger of the run's
limits and the export's angle tolerance. Added checks: every target reached in the
configuration it names, the arc runs cover the planned welds.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np

from ..checks.check import Check
from ..checks.evaluate import PassData, evaluate
from ..errors import InputError
from . import cells, registry
from .controller import Timeline, run_program
from .readback import ReadProgram
from .runinfo import RunData, load_run


@dataclass(frozen=True)
class DialectCheck:
    """The outcome for one dialect's program: checks, metrics (mm, deg, counts), timings."""

    dialect: str
    folder: Path
    checks: list
    metrics: dict
    timings: dict

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def as_dict(self) -> dict:
        return {"dialect": self.dialect, "folder": str(self.folder), "passed": self.passed,
                "failed_checks": [c.name for c in self.checks if not c.passed],
                "checks": [c.as_dict() if hasattr(c, "as_dict") else vars(c)
                           for c in self.checks],
                "metrics": self.metrics, "timings": self.timings}


def find_programs(program_dir: Path) -> list[tuple[str, Path]]:
    """(dialect, folder) of every program in ``program_dir`` (its dialect sub-folders, or the
    folder itself)."""
    program_dir = Path(program_dir)
    if not program_dir.is_dir():
        raise InputError(f"{program_dir}: not a folder")
    found = []
    for name in registry.names():
        d = registry.get(name)
        sub = program_dir / d.folder
        if sub.is_dir() and d.detect(sub):
            found.append((name, sub))
    if not found:
        for name in registry.names():
            if registry.get(name).detect(program_dir):
                found.append((name, program_dir))
                break
    if not found:
        raise InputError(f"{program_dir}: no program (rapid/*.mod or krl/*.src)")
    return found


def _project(run: RunData, tl: Timeline) -> tuple[np.ndarray, ...]:
    """For each welding sample of the timeline: the planned seam point, normal and tangent
    nearest the commanded torch tip, the plan sample (fractional) it belongs to and the seam
    row (fractional, into the run's seam arrays)."""
    w = np.flatnonzero(tl.weld)
    rows = run.weld_rows()
    P = np.empty((len(w), 3))
    N = np.empty((len(w), 3))
    Tg = np.empty((len(w), 3))
    plan_i = np.empty(len(w))
    seam_i = np.empty(len(w))
    for r in range(int(tl.run.max()) + 1 if len(w) else 0):
        sel = np.flatnonzero(tl.run[w] == r)
        if r >= len(rows):
            raise InputError(f"the program welds {int(tl.run.max()) + 1} seams, the run "
                             f"planned {len(rows)}")
        seg, k0 = rows[r]
        n = seg.i1 - seg.i0 + 1
        sp, sn, st = (a[k0:k0 + n] for a in (run.seam_p, run.seam_n, run.seam_t))
        x = tl.torch[w[sel], :3, 3]
        # the nearest seam row near where the weld has got to by then (a closed seam starts
        # and ends on one point): within a tenth of the seam of the time fraction's row
        expect = np.round(np.linspace(0.0, n - 1.0, len(x))).astype(int)
        half = max(20, n // 10)
        band = np.clip(expect[:, None] + np.arange(-half, half + 1), 0, n - 1)
        d2 = np.sum((sp[band] - x[:, None, :]) ** 2, axis=-1)
        j = band[np.arange(len(x)), np.argmin(d2, axis=1)]
        best_d = np.full(len(x), np.inf)
        best_f = np.zeros(len(x))
        best_j = j.copy()
        for j0 in (j - 1, j):
            j0 = np.clip(j0, 0, n - 2)
            a, b = sp[j0], sp[j0 + 1]
            d = b - a
            f = np.clip(np.einsum("ij,ij->i", x - a, d) / np.einsum("ij,ij->i", d, d), 0, 1)
            dist = np.linalg.norm(a + f[:, None] * d - x, axis=1)
            better = dist < best_d
            best_d[better], best_f[better], best_j[better] = dist[better], f[better], j0[better]
        f = best_f[:, None]
        jj = best_j
        P[sel] = sp[jj] + f * (sp[jj + 1] - sp[jj])
        nn = sn[jj] + f * (sn[jj + 1] - sn[jj])
        tt = st[jj] + f * (st[jj + 1] - st[jj])
        N[sel] = nn / np.linalg.norm(nn, axis=1, keepdims=True)
        Tg[sel] = tt / np.linalg.norm(tt, axis=1, keepdims=True)
        plan_i[sel] = seg.i0 + jj + best_f
        seam_i[sel] = k0 + jj + best_f
    return P, N, Tg, plan_i, seam_i


def _torch_frames(info: dict, seam_i: np.ndarray) -> np.ndarray | None:
    """The set torch frame per welding sample (K, 4, 4; only its axis, the z column, is set)
    where it changes along the seam (plan.json ``seam_torch_axis_S``, an angle table),
    interpolated at the fractional seam rows seam_i (K,); None where it does not."""
    if "seam_torch_axis_S" not in info:
        return None
    a = np.asarray(info["seam_torch_axis_S"], float)
    j = np.clip(np.floor(seam_i).astype(int), 0, len(a) - 2)
    f = (seam_i - j)[:, None]
    z = a[j] + f * (a[j + 1] - a[j])
    T = np.tile(np.eye(4), (len(seam_i), 1, 1))
    T[:, :3, 2] = z / np.linalg.norm(z, axis=1, keepdims=True)
    return T


def schedule_mismatches(run: RunData, prog: ReadProgram) -> list[str]:
    """The program's process data against the plan's weld schedules (plan.json
    ``weld_schedules``), weld run by weld run: every weld move's speed, current, voltage and
    wire feed, the start dwell at the move into the weld, the crater dwell at its last move,
    the weave. One line per difference, naming the move's file and line."""
    info = run.info
    sched = {d["segment"]: d for d in info.get("weld_schedules", [])}
    v_cell = float(info["weld_speed_m_s"])
    ms = prog.tasks[0].moves
    runs: list[list[int]] = []
    for i, m in enumerate(ms):
        if m.weld:
            if i == 0 or not ms[i - 1].weld:
                runs.append([])
            runs[-1].append(i)
    rows = run.weld_rows()
    out: list[str] = []
    if len(runs) != len(rows):
        return [f"{len(runs)} weld runs in the program, {len(rows)} planned welds"]

    def near(a: float, b: float, tol: float) -> bool:
        return abs(a - b) <= tol

    for idx, (seg, _) in zip(runs, rows):
        d = sched.get(seg.name, {})
        want_v = d.get("speed_m_s") or v_cell
        for i in idx:
            m = ms[i]
            a = m.arc
            if a is None:
                out.append(f"{m.where}: no process data")
                continue
            if not near(a.speed, want_v, 1e-7):
                out.append(f"{m.where}: weld speed {a.speed * 1e3:g} mm/s, planned "
                           f"{want_v * 1e3:g} mm/s ({seg.name})")
            for key, got, scale, unit in (("current_a", a.current, 1.0, "A"),
                                          ("voltage_v", a.voltage, 1.0, "V"),
                                          ("wire_feed_m_s", a.wire_feed, 60.0, "m/min")):
                want = d.get(key) or 0.0
                if not near(got, want, 1e-3 * max(1.0, abs(want))):
                    out.append(f"{m.where}: {key.rsplit('_', 1)[0]} {got * scale:g} {unit}, "
                               f"planned {want * scale:g} ({seg.name})")
            w, pw = a.weave, d.get("weave")
            # the targets carry the planned (woven) path, so a weave the controller switches
            # on would weave twice; a weave recorded with the schedule (KRL's ARCDAT_T) must be
            # the plan's
            if w is not None and w.active:
                out.append(f"{m.where}: weaving switched on ({w.shape}); the targets already "
                           f"follow the planned torch path ({seg.name})")
            elif (w is None) != (pw is None) and not (w is None and a.weave_records is False):
                out.append(f"{m.where}: weave {'none' if w is None else w.shape}, planned "
                           f"{'none' if pw is None else pw['shape']} ({seg.name})")
            elif w is not None:
                got = (w.shape, w.amplitude, w.wavelength, w.dwell_left, w.dwell_centre,
                       w.dwell_right)
                want = (pw["shape"], pw["amplitude_m"], pw["wavelength_m"], pw["dwell_left_m"],
                        pw["dwell_centre_m"], pw["dwell_right_m"])
                if got[0] != want[0] or not np.allclose(got[1:], want[1:], rtol=0, atol=1e-6):
                    out.append(f"{m.where}: weave {got[0]} {np.round(np.array(got[1:]) * 1e3, 4)}"
                               f" mm, planned {want[0]} {np.round(np.array(want[1:]) * 1e3, 4)} "
                               f"mm ({seg.name})")
        first, last = idx[0], idx[-1]
        into = ms[first - 1] if first > 0 else None
        for m, got, key in ((into, into.dwell_after if into else 0.0, "start_dwell_s"),
                            (ms[last], ms[last].dwell_after, "crater_dwell_s")):
            want = float(d.get(key, 0.0))
            if not near(got, want, 1e-3):
                out.append(f"{m.where if m else prog.tasks[0].file}: {key[:-2].replace('_', ' ')}"
                           f" {got:g} s, planned {want:g} s ({seg.name})")
    return out


def _weld_targets(prog: ReadProgram) -> int:
    ms = prog.tasks[0].moves
    n = sum(1 + (m.via is not None) for m in ms if m.weld)
    return n + sum(1 for i, m in enumerate(ms) if m.weld and (i == 0 or not ms[i - 1].weld))


def check_one(run: RunData, model: mujoco.MjModel, dialect: str, folder: Path,
              prog: ReadProgram, say=lambda m: None, read_s: float = 0.0) -> DialectCheck:
    """Run, simulate and check one dialect's program, read back from ``folder``."""
    from ..sim.pass_run import simulate_pass

    timings: dict[str, float] = {"read_s": read_s}
    info = run.info
    kin = cells.kinematics(run.cell, info["kinematics"])
    J = info["joints"]
    t0 = time.perf_counter()
    tl = run_program(prog, kin, run.dt, np.asarray(J["max_speed"]), np.asarray(J["max_accel"]),
                     np.asarray(J["max_jerk"]) if "max_jerk" in J else None)
    timings["interpolate_s"] = time.perf_counter() - t0
    say(f"{dialect}: {len(tl.t)} samples ({tl.t[-1]:.1f} s) from {folder}")
    sim, q_sim, geo_p, geo_s = simulate_pass(model, J["names"], tl.t, tl.q, timings, say)
    t0 = time.perf_counter()
    P, N, Tg, plan_i, seam_i = _project(run, tl)
    widx = np.full(len(tl.t), -1)
    widx[tl.weld] = np.arange(int(tl.weld.sum()))
    pd = PassData(t=tl.t, q_plan=tl.q, q_sim=q_sim, geo_plan=geo_p, geo_sim=geo_s,
                  weld_index=widx, seam_p=P, seam_t=Tg, seam_n=N,
                  T_S_T1=np.asarray(info["T_S_T1"]), seam_T_S_T1=_torch_frames(info, seam_i),
                  lower=np.asarray(J["lower"]),
                  upper=np.asarray(J["upper"]), vmax=np.asarray(J["max_speed"]),
                  amax=np.asarray(J["max_accel"]))
    li = info["limits"]
    ex = info["export"]
    limits = SimpleNamespace(
        max_planned_seam_deviation=max(li["max_planned_seam_deviation"], ex["tolerance_m"]),
        max_seam_deviation=li["max_seam_deviation"],
        max_downhand_deviation=max(li["max_downhand_deviation"], ex["tolerance_rad"]),
        max_torch_angle_deviation=max(li["max_torch_angle_deviation"], ex["tolerance_rad"]),
        min_clearance=li["min_clearance"])
    checks, metrics = evaluate(pd, limits, sim.contacts, sim.warnings, None)
    checks = [c for c in checks if c.name != "reach"]
    checks.insert(0, Check("program_configuration", not tl.issues and tl.unreached == 0,
                           float(len(tl.issues) + tl.unreached), 0.0, "count", None,
                           "; ".join(tl.issues[:3]) or
                           (f"{tl.unreached} samples out of the named configuration's reach"
                            if tl.unreached else "every target reached in the configuration "
                            "it names")))
    sched = schedule_mismatches(run, prog)
    checks.insert(1, Check("weld_schedule", not sched, float(len(sched)), 0.0, "count", None,
                           "; ".join(sched[:3]) or "every weld move's speed, arc data, dwells "
                           "and weave as planned"))
    n_runs = int(tl.run.max()) + 1 if tl.weld.any() else 0
    rows = run.weld_rows()
    cover = np.inf
    if n_runs == len(rows) and n_runs:
        # the arc runs start and end on the planned welds' first and last seam points
        cover = 0.0
        w = np.flatnonzero(tl.weld)
        for r, (seg, k0) in enumerate(rows):
            s = w[tl.run[w] == r]
            n = seg.i1 - seg.i0 + 1
            cover = max(cover, float(np.linalg.norm(tl.torch[s[0], :3, 3] - run.seam_p[k0])),
                        float(np.linalg.norm(tl.torch[s[-1], :3, 3] - run.seam_p[k0 + n - 1])))
    checks.insert(2, Check("weld_coverage", bool(cover <= ex["tolerance_m"]),
                           cover * 1e3, ex["tolerance_m"] * 1e3, "mm", None,
                           f"{n_runs} arc runs for {len(rows)} planned welds; largest distance "
                           "of an arc start / end from the planned weld's first / last point"))
    # joints against the plan at the same seam point
    q_plan_at = np.stack([np.interp(plan_i, np.arange(len(run.q)), run.q[:, k])
                          for k in range(run.q.shape[1])], axis=-1)
    dq = np.abs(tl.q[tl.weld] - q_plan_at) if len(plan_i) else np.zeros((0, 1))
    nw = _weld_targets(prog)
    n_planned = sum(s.i1 - s.i0 + 1 for s, _ in rows)
    metrics.update({
        "weld_targets": nw, "planned_weld_samples": n_planned,
        "weld_target_ratio": nw / max(n_planned, 1),
        "max_joint_deviation_from_plan_deg": float(np.rad2deg(dq.max())) if dq.size else 0.0,
        "program_time_s": float(tl.t[-1]), "planned_time_s": float(run.t[-1]),
        "configuration_issues": tl.issues[:10]})
    timings["check_s"] = time.perf_counter() - t0
    return DialectCheck(dialect, folder, checks, metrics, timings)


def check_program(program_dir: Path, run_dir: Path | None = None, say=lambda m: None
                  ) -> list[DialectCheck]:
    """Check every program in ``program_dir`` against the run in ``run_dir`` (default: the
    folder above ``program_dir``)."""
    program_dir = Path(program_dir)
    run_dir = Path(run_dir) if run_dir is not None else program_dir.parent
    found = find_programs(program_dir)
    progs = []
    for d, f in found:   # a malformed program is refused before anything else is loaded
        t0 = time.perf_counter()
        progs.append((d, f, registry.get(d).read(f), time.perf_counter() - t0))
    run = load_run(run_dir)
    xml = run_dir / "model.xml"
    if not xml.is_file():
        raise InputError(f"{xml}: missing")
    model = mujoco.MjModel.from_xml_path(str(xml))
    return [check_one(run, model, d, f, prog, say, read_s) for d, f, prog, read_s in progs]
