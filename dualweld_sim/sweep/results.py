"""What a sweep writes: results.csv (one row per case), summary.md and the plots.

A row: ``case`` (index), ``id``, every varied value (a vector key gives ``key[0]``, ``key[1]``,
...), ``passed``, ``failed_checks`` (``;``-separated), ``error``, the failure of a pass that could
not be planned (time, segment, cause) and every metric of the case's report.json (a list, such
as ``collisions``, as JSON). Nothing that depends on where or how fast a case ran is in it, so
the same sweep gives the same file on any number of workers.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from collections import Counter
from pathlib import Path
from typing import Any

#: z of a two-sided 95% interval
Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a proportion k / n (0, 1 for n = 0)."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z / d * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, c - h), min(1.0, c + h)


def _cell(v: Any) -> Any:
    if hasattr(v, "item") and not isinstance(v, (list, dict)):   # a numpy scalar
        v = v.item()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v, sort_keys=True, separators=(",", ":"))
    return v


def value_columns(values: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in values.items():
        if isinstance(v, list):
            for i, x in enumerate(v):
                out[f"{k}[{i}]"] = x
        else:
            out[k] = v
    return out


def row(index: int, case_id: str, values: dict[str, Any], result: dict) -> dict[str, Any]:
    """The results.csv row of one case (values as the case's scene has them)."""
    r: dict[str, Any] = {"case": index, "id": case_id, **value_columns(values)}
    rep = result.get("report")
    if rep is None:
        r.update(passed="", failed_checks="", error=result.get("error", "no result"))
        return r
    r.update(passed=bool(rep["passed"]), failed_checks=";".join(rep.get("failed_checks", [])),
             error="")
    f = rep.get("failure")
    if f:
        r.update(failure_time_s=f.get("time_s"), failure_segment=f.get("segment"),
                 failure_cause=f.get("cause"))
    for k, v in rep.get("metrics", {}).items():
        r[k] = v
    return r


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """results.csv: the columns in order of first appearance (rows in case order)."""
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _cell(r.get(k, "")) for k in cols})
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)


class CsvWriter:
    """results.csv kept up to date while a sweep runs: the rows of the cases done so far, in
    case order (so the file at the end is the same whatever order the cases arrived in), each
    time rewritten whole to a temporary file that is renamed over it. It is rewritten after
    every case unless rewriting takes more than a tenth of the time between cases (a sweep of
    many fast cases): then at most once per ten rewrite times, and by ``flush`` at the end."""

    def __init__(self, path: Path, cases: list):
        self.path, self.cases = path, cases
        self.done: dict[str, dict] = {}
        self.next_t, self.pending = -math.inf, False

    def rows(self, done: dict[str, dict] | None = None) -> list[dict[str, Any]]:
        done = self.done if done is None else done
        return [row(k.index, k.id, k.values, done[k.id]) for k in self.cases if k.id in done]

    def update(self, done: dict[str, dict]) -> None:
        """The results so far (by id): written now, or later if the last write was recent."""
        import time

        self.done, self.pending = done, True
        t0 = time.monotonic()
        if t0 >= self.next_t:
            self.flush()
            self.next_t = t0 + 10.0 * (time.monotonic() - t0)

    def flush(self) -> list[dict[str, Any]]:
        rs = self.rows()
        write_csv(self.path, rs)
        self.pending = False
        return rs


# ----------------------------------------------------------------------------- summary
def _num(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v) if math.isfinite(v) else None


def influence(rows: list[dict], columns: list[str]) -> list[tuple[str, float]]:
    """The varied columns ranked by |correlation| of their value with passing (with the min
    clearance where every case passes or every case fails): (column, |r|), largest first."""
    ok = [r for r in rows if r.get("passed") in (True, False)]
    passed = [1.0 if r["passed"] else 0.0 for r in ok]
    target = passed if 0 < sum(passed) < len(passed) else \
        [(_num(r.get("min_clearance_mm")) or 0.0) for r in ok]
    out = []
    for c in columns:
        xs = [_num(r.get(c)) for r in ok]
        pairs = [(x, y) for x, y in zip(xs, target) if x is not None]
        if len(pairs) < 3:
            continue
        import numpy as np

        a = np.array(pairs)
        if np.ptp(a[:, 0]) == 0 or np.ptp(a[:, 1]) == 0:
            out.append((c, 0.0))
            continue
        out.append((c, float(abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]))))
    return sorted(out, key=lambda t: -t[1])


def summarize(rows: list[dict], value_cols: list[str]) -> dict[str, Any]:
    n = len(rows)
    ran = [r for r in rows if r.get("passed") in (True, False)]
    k = sum(1 for r in ran if r["passed"])
    errors = [r for r in rows if r.get("error")]
    fails = Counter(c for r in ran if not r["passed"] for c in r["failed_checks"].split(";") if c)
    causes = Counter(r["failure_cause"] for r in ran if r.get("failure_cause"))
    lo, hi = wilson(k, n)
    return {"cases": n, "passed": k, "failed": len(ran) - k, "errors": len(errors),
            "pass_rate": k / n if n else float("nan"), "wilson95": (lo, hi),
            "failing_checks": dict(fails.most_common()), "plan_failure_causes": dict(causes),
            "error_messages": dict(Counter(r["error"].split(":")[0] for r in errors)),
            "influence": influence(rows, value_cols)}


def _stats(rows: list[dict], key: str) -> str:
    v = sorted(x for x in (_num(r.get(key)) for r in rows) if x is not None)
    if not v:
        return "no values"
    med = v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])
    return f"min {v[0]:.4g}, median {med:.4g}, max {v[-1]:.4g} ({len(v)} cases)"


def write_summary(out: Path, title: str, lines_head: list[str], rows: list[dict],
                  value_cols: list[str], plots: list[str]) -> dict[str, Any]:
    """summary.md (and the returned summary dict)."""
    s = summarize(rows, value_cols)
    lo, hi = s["wilson95"]
    md = [f"# {title}", "", *lines_head, "",
          f"- cases: {s['cases']} (passed {s['passed']}, failed {s['failed']}, errors "
          f"{s['errors']})",
          f"- pass rate: {s['pass_rate']:.1%} (95% Wilson interval {lo:.1%} .. {hi:.1%}; errors "
          "count as not passed)"]
    if s["failing_checks"]:
        md.append("- failing checks: " + ", ".join(f"{k} {v}" for k, v in
                                                   s["failing_checks"].items()))
    if s["plan_failure_causes"]:
        md.append("- planning stopped by: " + ", ".join(f"{k} {v}" for k, v in
                                                       s["plan_failure_causes"].items()))
    if s["error_messages"]:
        md.append("- errors: " + ", ".join(f"{k} {v}" for k, v in s["error_messages"].items()))
    md += [f"- min clearance (mm): {_stats(rows, 'min_clearance_mm')}",
           f"- max simulated seam deviation (mm): {_stats(rows, 'max_seam_deviation_mm')}"]
    if s["influence"]:
        md.append("- influence on passing (|correlation|): " + ", ".join(
            f"{c} {r:.2f}" for c, r in s["influence"][:6]))
    if plots:
        md += ["", "## Plots", ""] + [f"![{p}]({p})" for p in plots]
    (out / "summary.md").write_text("\n".join(md) + "\n", encoding="utf-8")
    return s


def write_plots(out: Path, rows: list[dict], summary: dict) -> list[str]:
    """plots/: pass_rate.png (running pass rate with its Wilson band), min_clearance.png and
    deviation.png (histograms), pass_map.png (pass / fail over the two most influential
    varied values). Returns the files written, relative to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    d = out / "plots"
    d.mkdir(exist_ok=True)
    files = []
    ok = np.array([r.get("passed") is True for r in rows], dtype=float)
    if len(ok):
        n = np.arange(1, len(ok) + 1)
        k = np.cumsum(ok)
        band = np.array([wilson(int(a), int(b)) for a, b in zip(k, n)])
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.fill_between(n, band[:, 0] * 100, band[:, 1] * 100, alpha=0.3, label="95% Wilson")
        ax.plot(n, k / n * 100, label="pass rate")
        ax.set_xlabel("cases")
        ax.set_ylabel("pass rate (%)")
        ax.set_ylim(0, 100)
        ax.legend(loc="lower right")
        ax.set_title(f"pass rate {summary['pass_rate']:.1%} of {len(ok)}")
        fig.tight_layout()
        fig.savefig(d / "pass_rate.png", dpi=90)
        plt.close(fig)
        files.append("plots/pass_rate.png")
    for key, name, label in (("min_clearance_mm", "min_clearance.png", "min clearance (mm)"),
                             ("max_seam_deviation_mm", "deviation.png",
                              "max simulated seam deviation (mm)")):
        v = [x for x in (_num(r.get(key)) for r in rows) if x is not None]
        if not v:
            continue
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.hist(v, bins=min(30, max(5, len(v) // 4)))
        ax.set_xlabel(label)
        ax.set_ylabel("cases")
        fig.tight_layout()
        fig.savefig(d / name, dpi=90)
        plt.close(fig)
        files.append(f"plots/{name}")
    top = [c for c, _ in summary["influence"][:2]]
    if len(top) == 2:
        fig, ax = plt.subplots(figsize=(5, 4.5))
        for flag, colour, lab in ((True, "tab:green", "passed"), (False, "tab:red", "failed")):
            pts = [(_num(r.get(top[0])), _num(r.get(top[1]))) for r in rows
                   if (r.get("passed") is True) == flag]
            pts = [p for p in pts if None not in p]
            if pts:
                a = np.array(pts)
                ax.scatter(a[:, 0], a[:, 1], s=14, c=colour, label=lab)
        ax.set_xlabel(top[0])
        ax.set_ylabel(top[1])
        ax.legend()
        ax.set_title("pass / fail over the two most influential keys", fontsize=9)
        fig.tight_layout()
        fig.savefig(d / "pass_map.png", dpi=90)
        plt.close(fig)
        files.append("plots/pass_map.png")
    return files
