"""Compare two sets of runs of the bundled scenes: tables byte for byte, report.json as data.

    for s in $(dualweld scene list --json | python -c "import json,sys; print(*[d['name'] for d in json.load(sys.stdin)])"); do
        dualweld run $s --out A/$s --no-video --no-plots; done      # with one version, then B with another
    python scripts/compare_runs.py A B

For each scene folder in A: trajectory.csv, sim.csv and seam.csv must be byte-identical in B,
and report.json equal (it holds no timings; those are in report.md). Where a table differs, the
largest absolute difference of its numbers is printed. Exit 1 if anything differs.
"""
from __future__ import annotations

import csv
import filecmp
import json
import sys
from pathlib import Path

TABLES = ("trajectory.csv", "sim.csv", "seam.csv")


def max_abs_diff(a: Path, b: Path) -> float:
    """Largest absolute difference between the numbers of two CSV tables of one shape."""
    ra, rb = list(csv.reader(a.open())), list(csv.reader(b.open()))
    if len(ra) != len(rb):
        return float("inf")
    worst = 0.0
    for x, y in zip(ra[1:], rb[1:]):
        if len(x) != len(y):
            return float("inf")
        worst = max([worst] + [abs(float(u) - float(v)) for u, v in zip(x, y)])
    return worst


def compare(a_root: Path, b_root: Path) -> int:
    differences = 0
    for d in sorted(p for p in a_root.iterdir() if p.is_dir()):
        e = b_root / d.name
        notes = []
        for name in TABLES:
            fa, fb = d / name, e / name
            if not fa.exists() and not fb.exists():
                continue
            if fa.exists() and fb.exists() and filecmp.cmp(fa, fb, shallow=False):
                notes.append(f"{name} identical")
                continue
            differences += 1
            gap = max_abs_diff(fa, fb) if fa.exists() and fb.exists() else float("inf")
            notes.append(f"{name} DIFFERENT (max abs difference {gap:.3g})")
        ra = json.loads((d / "report.json").read_text())
        rb = json.loads((e / "report.json").read_text()) if (e / "report.json").exists() else {}
        if ra == rb:
            notes.append("report.json equal")
        else:
            differences += 1
            keys = sorted(k for k in set(ra) | set(rb) if ra.get(k) != rb.get(k))
            notes.append(f"report.json DIFFERENT in {', '.join(keys)}")
        print(f"{d.name}: " + ", ".join(notes))
    print("all identical" if not differences else f"{differences} differences")
    return 1 if differences else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(compare(Path(sys.argv[1]), Path(sys.argv[2])))
