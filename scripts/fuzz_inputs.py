"""Fuzz the input loaders: scenes, meshes, scan CSVs, calibration CSVs, URDFs.

Cases are generated deterministically from ``--seed`` (mutations of the bundled scenes' values,
keys and types; degenerate / NaN / huge / tiny / non-manifold / junk meshes in STL, OBJ and PLY;
scan and calibration CSVs with bad numbers, columns and sizes; URDFs with bad joints, origins and
XML). Each case runs in a forked child of this process (imports shared, so a case costs its own
work only) under a time limit and an address-space limit of ~2 GB over the parent's, through
``dualweld scene check`` (scenes, meshes, scans), ``dualweld calibrate`` (calibration CSVs) or
``robots.urdf.parse_chain`` (URDFs), and is classified:

- ``accepted``: exit 0;
- ``refused``: exit 2 with one ``dualweld: error:`` line naming a file (an InputError naming it,
  for the URDF loader);
- ``MISBEHAVED``: anything else: exit 3, a traceback, another exit code, more than the time
  limit, a MemoryError / the memory limit, an exit-2 message naming no file.

Usage: MUJOCO_GL=egl python scripts/fuzz_inputs.py [--cases 500] [--seed 1] [--kinds scenes,...]
       [--time-limit 30] [--show 5]
Exit status 1 when a case misbehaved.
"""
from __future__ import annotations

import argparse
import io
import math
import os
import random
import resource
import shutil
import signal
import struct
import sys
import tempfile
import time
import tomllib
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
KINDS = ("scenes", "meshes", "scans", "calibration", "urdfs")
MEM_LIMIT = 2 * 1024 ** 3


# ----------------------------------------------------------------------------- TOML writing
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f'"{k}" = {_toml_value(x)}' for k, x in v.items()) + "}"
    raise TypeError(type(v))


def dump_toml(d: dict) -> str:
    out = []
    for k, v in d.items():
        if not isinstance(v, dict):
            out.append(f'"{k}" = {_toml_value(v)}')
    for k, v in d.items():
        if isinstance(v, dict):
            out.append(f'\n["{k}"]')
            out += [f'"{kk}" = {_toml_value(vv)}' for kk, vv in v.items()]
    return "\n".join(out) + "\n"


# ----------------------------------------------------------------------------- generators
_ODD_NUMBERS = [0, -1, 1, 0.1, 1e-9, 1e9, 1e300, -1e300, float("nan"), float("inf"),
                float("-inf"), 2 ** 63 - 1, -(2 ** 63), 0.5, 1e-4, 12345.678]


def _odd_value(rng: random.Random, v):
    r = rng.random()
    if isinstance(v, (int, float)) and not isinstance(v, bool) and r < 0.5:
        return rng.choice([v * rng.choice([-1, 0, 0.01, 0.5, 2, 10, 1e3, 1e6]),
                           rng.choice(_ODD_NUMBERS)])
    if isinstance(v, list) and v and r < 0.6:
        w = list(v)
        op = rng.randrange(4)
        if op == 0:
            w.pop(rng.randrange(len(w)))
        elif op == 1:
            w.append(rng.choice(_ODD_NUMBERS))
        elif op == 2:
            i = rng.randrange(len(w))
            w[i] = _odd_value(rng, w[i])
        else:
            w = w * 50
        return w
    if isinstance(v, str) and r < 0.6:
        return rng.choice(["", " ", "x" * 5000, "../../../etc/passwd", "/dev/zero", "nan",
                           v + "_nope", v.upper(), "\u00e9\u4e2d", "a\tb", "missing.stl",
                           "../models", "/"])
    return rng.choice([True, "text", [], [1, 2], {"a": 1}, 3, -2.5, float("nan"),
                       [[1, 2], [3]], ["a", "b", "c"]])


def gen_scene(rng: random.Random, bundled: list[tuple[str, dict]], i: int) -> tuple[str, str]:
    """(file name, TOML text) of a mutated bundled scene (1-3 mutations)."""
    name, d0 = bundled[i % len(bundled)]
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in d0.items()}
    for _ in range(rng.choice([1, 1, 2, 3])):
        tables = [k for k, v in d.items() if isinstance(v, dict)]
        op = rng.random()
        if not tables or op < 0.05:
            d[rng.choice(["extra", "scene", "limits"])] = rng.choice([1, "x", {"k": 1}])
            continue
        t = rng.choice(tables)
        if op < 0.10:
            del d[t]
            continue
        if op < 0.15:
            d[t] = rng.choice([1, "x", [1, 2], True])
            continue
        keys = list(d[t])
        if op < 0.22 or not keys:
            d[t][rng.choice(["bogus", "speed_mm_s", "timestep_s", "dt_s", "budget_s",
                             "budget_gb", "type", "parts", "csv"])] = \
                _odd_value(rng, rng.choice(_ODD_NUMBERS))
            continue
        k = rng.choice(keys)
        if op < 0.30:
            del d[t][k]
        else:
            d[t][k] = _odd_value(rng, d[t][k])
    return f"{name}_{i}.toml", dump_toml(d)


def _stl_binary(tris, count: int | None = None) -> bytes:
    b = io.BytesIO()
    b.write(b"\0" * 80)
    b.write(struct.pack("<I", len(tris) if count is None else count))
    for t in tris:
        b.write(struct.pack("<12fH", 0, 0, 0, *[c for v in t for c in v], 0))
    return b.getvalue()


def _stl_ascii(tris) -> bytes:
    lines = ["solid x"]
    for t in tris:
        lines += ["facet normal 0 0 0", "outer loop"] + [f"vertex {v[0]} {v[1]} {v[2]}"
                                                          for v in t] + ["endloop", "endfacet"]
    return ("\n".join(lines + ["endsolid x"]) + "\n").encode()


def _obj(verts, faces) -> bytes:
    return ("".join(f"v {x} {y} {z}\n" for x, y, z in verts)
            + "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in faces)).encode()


def _ply(verts, faces, declared_faces: int | None = None) -> bytes:
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(verts)}\nproperty float x\n"
            f"property float y\nproperty float z\nelement face "
            f"{len(faces) if declared_faces is None else declared_faces}\n"
            "property list uchar int vertex_indices\nend_header\n")
    return (head + "".join(f"{x} {y} {z}\n" for x, y, z in verts)
            + "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in faces)).encode()


def _box(s: float = 0.1):
    v = [(x, y, z) for x in (-s, s) for y in (-s, s) for z in (-s, s)]
    f = [(0, 2, 1), (1, 2, 3), (4, 5, 6), (5, 7, 6), (0, 1, 4), (1, 5, 4), (2, 6, 3), (3, 6, 7),
         (0, 4, 2), (2, 4, 6), (1, 3, 5), (3, 7, 5)]
    return v, f


def gen_mesh(rng: random.Random, i: int) -> tuple[str, bytes]:
    """(file name, bytes) of a bad or odd mesh."""
    v, f = _box(rng.choice([0.1, 0.05, 0.2]))
    v = [list(p) for p in v]
    kind = i % 12
    if kind == 0:                                   # NaN / inf vertex
        v[rng.randrange(len(v))][rng.randrange(3)] = rng.choice([float("nan"), float("inf")])
    elif kind == 1:                                 # huge / tiny
        s = rng.choice([1e6, 1e12, 1e-9, 1e-30])
        v = [[c * s for c in p] for p in v]
    elif kind == 2:                                 # degenerate: all points on a line / one point
        v = [[c, c, c] for c, *_ in v] if rng.random() < 0.5 else [[0.0, 0.0, 0.0]] * len(v)
    elif kind == 3:                                 # non-manifold: faces dropped / duplicated
        f = [t for t in f if rng.random() < 0.6] + f[: rng.randrange(4)]
    elif kind == 4:                                 # out-of-range indices
        f = f + [(0, 1, 99)]
    elif kind == 5:                                 # random soup
        n = rng.choice([1, 3, 50, 2000])
        v = [[rng.uniform(-0.1, 0.1) for _ in range(3)] for _ in range(3 * n)]
        f = [(3 * k, 3 * k + 1, 3 * k + 2) for k in range(n)]
    elif kind == 6:                                 # empty
        v, f = [], []
    elif kind == 7:                                 # flat
        v = [[p[0], p[1], 0.0] for p in v]
    tris = [[v[j] if j < len(v) else [0.0, 0.0, 0.0] for j in t] for t in f]
    fmt = rng.choice(["stl", "stlb", "obj", "ply"])
    if kind == 8:                                   # binary junk
        data = bytes(rng.randrange(256) for _ in range(rng.choice([0, 10, 84, 500, 5000])))
        return f"junk_{i}.{rng.choice(['stl', 'obj', 'ply'])}", data
    if kind == 9 and fmt in ("stl", "stlb"):        # header count lies
        return f"lie_{i}.stl", _stl_binary(tris, rng.choice([0, 10 ** 6, 2 ** 32 - 1]))
    if kind == 9:
        return f"lie_{i}.ply", _ply(v, f, rng.choice([0, 10 ** 9]))
    if kind == 10:                                  # truncated
        data = _stl_binary(tris) if fmt == "stlb" else _obj(v, f)
        return f"trunc_{i}.{'stl' if fmt == 'stlb' else 'obj'}", data[: rng.randrange(1, len(data))]
    if kind == 11:                                  # text garbage in a valid-looking file
        return f"text_{i}.{rng.choice(['stl', 'obj', 'ply'])}", \
            rng.choice([b"solid\nfacet normal a b c\n", b"v 1 2\nf 1 2 3\n", b"ply\nformat",
                        b"v nan nan nan\nv 1 1 1\nv 0 1 0\nf 1 2 3\n"])
    if fmt == "stl":
        return f"m_{i}.stl", _stl_ascii(tris)
    if fmt == "stlb":
        return f"m_{i}.stl", _stl_binary(tris)
    if fmt == "obj":
        return f"m_{i}.obj", _obj(v, f)
    return f"m_{i}.ply", _ply(v, f)


def gen_scan(rng: random.Random, base: list[str], i: int) -> tuple[str, bytes]:
    """(file name, bytes) of a mutated scan CSV (header + points)."""
    header, rows = base[0], list(base[1:])
    op = i % 10
    if op == 0:
        rows = rows[: rng.choice([0, 1, 2, 3, 5])]
    elif op == 1:
        k = rng.randrange(len(rows))
        cells = rows[k].split(",")
        cells[rng.randrange(len(cells))] = rng.choice(["nan", "inf", "-inf", "", "x", "1e400",
                                                       "0x10", "1,2"])
        rows[k] = ",".join(cells)
    elif op == 2:
        header = rng.choice(["x,y,z", "x_mm,y_mm", "", "x_mm,y_mm,z_mm,nx", "a,b,c,d,e,f",
                             "x_mm,x_mm,y_mm,z_mm"])
    elif op == 3:
        rows = [rows[0]] * rng.choice([2, 10, 100])            # all points the same
    elif op == 4:
        rows = rows * rng.choice([3, 20])                        # repeated loops
    elif op == 5:
        rows = [",".join(c + "0000000" for c in r.split(",")) for r in rows]   # huge values
    elif op == 6:
        rows = [",".join(c.split(",")[0] for c in r.split(",")[:3]) + ",0,0,0" for r in rows]
    elif op == 7:
        return f"scan_{i}.csv", bytes(rng.randrange(256) for _ in range(rng.randrange(1, 3000)))
    elif op == 8:
        rng.shuffle(rows)
    else:
        rows = [r + "," + str(rng.random()) for r in rows]
    return f"scan_{i}.csv", ("\n".join([header] + rows) + "\n").encode()


def gen_calibration(rng: random.Random, base: list[str], i: int) -> tuple[str, bytes]:
    header, rows = base[0], list(base[1:])
    op = i % 8
    if op == 0:
        rows = rows[: rng.randrange(len(rows))]
    elif op == 1:
        k = rng.randrange(len(rows))
        cells = rows[k].split(",")
        cells[rng.randrange(1, len(cells))] = rng.choice(["nan", "inf", "", "x", "1e308",
                                                          "-1e308", "720"])
        rows[k] = ",".join(cells)
    elif op == 2:
        rows = [rows[0]] * len(rows)                              # coincident points
    elif op == 3:
        header = ",".join(header.split(",")[: rng.randrange(1, 13)])
    elif op == 4:
        rows = rows + rows
    elif op == 5:
        return f"cal_{i}.csv", bytes(rng.randrange(256) for _ in range(rng.randrange(1, 2000)))
    elif op == 6:
        rows = [",".join([r.split(",")[0]] + [f"{rng.uniform(-400, 400):.3f}"] * 12)
                for r in rows]
    else:
        rows = [r.replace(",", ";") for r in rows]
    return f"cal_{i}.csv", ("\n".join([header] + rows) + "\n").encode()


def gen_urdf(rng: random.Random, base: str, i: int) -> tuple[str, bytes]:
    import re

    text = base
    op = i % 8
    nums = list(re.finditer(r'-?\d+\.?\d*(e-?\d+)?', text))
    if op <= 2 and nums:
        for _ in range(rng.choice([1, 3, 10])):
            m = rng.choice(nums)
            rep = rng.choice(["nan", "inf", "-inf", "1e308", "0", "x", "", "1 2"])
            text = text[: m.start()] + rep + text[m.end():]
            nums = list(re.finditer(r'-?\d+\.?\d*(e-?\d+)?', text))
    elif op == 3:
        text = text[: rng.randrange(len(text))]
    elif op == 4:
        text = text.replace('type="revolute"', rng.choice(['type="prismatic"', 'type="fixed"',
                                                           'type="bogus"', 'type="continuous"']),
                            rng.choice([1, 3, 100]))
    elif op == 5:
        text = re.sub(r'<axis xyz="[^"]*"', rng.choice(['<axis xyz="0 0 0"', '<axis xyz="nan 0 1"',
                                                        '<axis xyz="1 1"']), text, count=rng.choice([1, 6]))
    elif op == 6:
        parents = re.findall(r'<parent link="([^"]*)"', text)
        if parents:
            text = text.replace(f'<parent link="{rng.choice(parents)}"', '<parent link="nowhere"', 1)
    else:
        text = rng.choice(["", "<robot/>", "<robot name='x'><link name='a'/></robot>",
                           "not xml at all", "<?xml version='1.0'?><!DOCTYPE x [<!ENTITY a "
                           "'aaaaaaaaaa'><!ENTITY b '&a;&a;&a;&a;&a;&a;&a;&a;'>]><robot>&b;</robot>"])
    return f"robot_{i}.urdf", text.encode()


# ----------------------------------------------------------------------------- running a case
def _child(kind: str, path: Path, work: Path, err_path: Path) -> int:
    """In the forked child: run the loader on ``path``; returns the exit code."""
    fd = os.open(err_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.dup2(fd, 2)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    sys.stderr = io.TextIOWrapper(os.fdopen(2, "wb", buffering=0), write_through=True)
    from dualweld_sim import cli

    if kind == "urdfs":
        from dualweld_sim.errors import InputError
        from dualweld_sim.robots import urdf

        try:
            urdf.parse_chain(path)
        except InputError as exc:
            sys.stderr.write(f"dualweld: error: {' '.join(str(exc).split())}\n")
            return 2
        except MemoryError:
            raise
        except Exception as exc:  # noqa: BLE001 - what we are looking for
            import traceback

            traceback.print_exc()
            sys.stderr.write(f"dualweld: internal error: {type(exc).__name__}: {exc}\n")
            return 3
        return 0
    if kind == "calibration":
        return cli.main(["calibrate", str(path)])
    return cli.main(["scene", "check", str(path)])


def run_case(kind: str, path: Path, work: Path, time_limit: float, mem_limit: int
             ) -> tuple[str, str, float]:
    """(outcome, detail, seconds) of one case, run in a forked child."""
    err_path = work / "stderr.txt"
    t0 = time.monotonic()
    pid = os.fork()
    if pid == 0:
        code = 3
        try:
            resource.setrlimit(resource.RLIMIT_AS, (mem_limit, mem_limit))
            code = _child(kind, path, work, err_path)
        except MemoryError:
            os.write(2, b"MemoryError\n")
            code = 4
        except BaseException as exc:  # noqa: BLE001
            os.write(2, f"{type(exc).__name__}: {exc}\n".encode())
            code = 5
        finally:
            os._exit(int(code) & 0xFF)
    deadline = t0 + time_limit
    status = None
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.01)
    else:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        return "MISBEHAVED", f"more than {time_limit:g} s", time.monotonic() - t0
    dt = time.monotonic() - t0
    err = err_path.read_text(errors="replace") if err_path.exists() else ""
    lines = [ln for ln in err.splitlines() if ln.startswith("dualweld:")]
    if os.WIFSIGNALED(status):
        return "MISBEHAVED", f"killed by signal {os.WTERMSIG(status)}", dt
    code = os.WEXITSTATUS(status)
    if "Traceback" in err or "MemoryError" in err:
        return "MISBEHAVED", f"exit {code}: {err.strip().splitlines()[-1][:200]}", dt
    if code == 0:
        return "accepted", "", dt
    if code == 2 and len(lines) == 1 and _names_a_file(lines[0]):
        return "refused", lines[0][:200], dt
    return "MISBEHAVED", f"exit {code}: {(lines or err.strip().splitlines() or [''])[-1][:200]}", dt


def _names_a_file(line: str) -> bool:
    import re

    return bool(re.search(r"[\w.-]+\.(toml|stl|obj|ply|csv|urdf|xml)\b", line, re.I))


# ----------------------------------------------------------------------------- main
def build_cases(kind: str, n: int, seed: int, work: Path) -> list[Path]:
    rng = random.Random(f"{seed}-{kind}")
    out = []
    scenes_dir = work / "scenes"
    if kind == "scenes":
        bundled = [(p.stem, tomllib.loads(p.read_text())) for p in sorted((ROOT / "scenes").glob("*.toml"))]
        for i in range(n):
            name, text = gen_scene(rng, bundled, i)
            p = scenes_dir / name
            p.write_text(text)
            out.append(p)
    elif kind == "meshes":
        base = tomllib.loads((ROOT / "scenes" / "zhang2012_tee_saddle.toml").read_text())
        for i in range(n):
            name, data = gen_mesh(rng, i)
            mp = work / "meshes" / name
            mp.parent.mkdir(exist_ok=True)
            mp.write_bytes(data)
            d = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
            d["workpiece"]["parts"] = [str(mp), "../models/workpieces/tee_branch.stl"]
            d["workpiece"]["grip_diameter_mm"] = 300.0
            p = scenes_dir / f"mesh_{i}.toml"
            p.write_text(dump_toml(d))
            out.append(p)
    elif kind == "scans":
        base_lines = [ln for ln in (ROOT / "models/workpieces/scan_seam.csv").read_text().splitlines()
                      if ln and not ln.startswith("#")]
        scene = tomllib.loads((ROOT / "scenes" / "zhang2012_tee_scan.toml").read_text())
        for i in range(n):
            name, data = gen_scan(rng, base_lines, i)
            cp = work / "scans" / name
            cp.parent.mkdir(exist_ok=True)
            cp.write_bytes(data)
            d = {k: dict(v) if isinstance(v, dict) else v for k, v in scene.items()}
            d["seam"]["csv"] = str(cp)
            if i % 3:
                d["seam"]["smoothing_mm"] = 0.0          # interpolate: cheap, still checks input
                d["seam"]["normal_smoothing_deg"] = 0.0
            p = scenes_dir / f"scan_{i}.toml"
            p.write_text(dump_toml(d))
            out.append(p)
    elif kind == "calibration":
        base_lines = (ROOT / "scenes/zhang2012_calibration.csv").read_text().splitlines()
        base_lines = [ln for ln in base_lines if ln and not ln.startswith("#")]
        out += _write_cases(work / "cal", (gen_calibration(rng, base_lines, i) for i in range(n)))
    elif kind == "urdfs":
        base = (ROOT / "models/ur5e/ur5e.urdf").read_text()
        out += _write_cases(work / "urdf", (gen_urdf(rng, base, i) for i in range(n)))
    return out


def _write_cases(folder: Path, cases) -> list[Path]:
    """Write generated (file name, bytes) cases into ``folder``, in order."""
    folder.mkdir(exist_ok=True)
    paths = []
    for name, data in cases:
        p = folder / name
        p.write_bytes(data)
        paths.append(p)
    return paths


def prepare(work: Path) -> None:
    (work / "scenes").mkdir(parents=True, exist_ok=True)
    (work / "models").symlink_to(ROOT / "models")
    for f in (ROOT / "scenes").glob("*.csv"):
        shutil.copy(f, work / "scenes" / f.name)


def fuzz(kinds, n: int, seed: int, time_limit: float, show: int = 5, say=print) -> dict:
    """Run the cases; returns {kind: Counter of outcomes} and prints the table."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import dualweld_sim.cli  # noqa: F401 - imported once, shared by the forked cases
    import dualweld_sim.robots.urdf  # noqa: F401
    import trimesh  # noqa: F401

    with open("/proc/self/status") as f:
        vm = next(int(ln.split()[1]) * 1024 for ln in f if ln.startswith("VmSize"))
    mem_limit = vm + MEM_LIMIT
    results: dict[str, Counter] = {}
    bad: dict[str, list[str]] = {}
    with tempfile.TemporaryDirectory(prefix="dualweld-fuzz-") as tmp:
        work = Path(tmp)
        prepare(work)
        for kind in kinds:
            c: Counter = Counter()
            t0 = time.monotonic()
            for p in build_cases(kind, n, seed, work):
                outcome, detail, _ = run_case(kind, p, work, time_limit, mem_limit)
                c[outcome] += 1
                if outcome == "MISBEHAVED":
                    bad.setdefault(kind, []).append(f"{p.name}: {detail}")
            results[kind] = c
            say(f"{kind:12s} {n:5d} cases  accepted {c['accepted']:4d}  refused {c['refused']:4d}"
                f"  MISBEHAVED {c['MISBEHAVED']:4d}  ({time.monotonic() - t0:.0f} s)")
            for line in bad.get(kind, [])[:show]:
                say(f"    {line}")
    return {"results": results, "misbehaved": bad}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=500, help="cases per kind")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--time-limit", type=float, default=30.0, help="seconds per case")
    ap.add_argument("--show", type=int, default=5, help="misbehaving cases shown per kind")
    a = ap.parse_args(argv)
    kinds = [k for k in a.kinds.split(",") if k]
    out = fuzz(kinds, a.cases, a.seed, a.time_limit, a.show)
    return 1 if any(out["misbehaved"].values()) else 0


if __name__ == "__main__":
    raise SystemExit(main())
