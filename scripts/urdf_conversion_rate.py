"""How many real URDFs load as robots and convert to MuJoCo, flange on FK (issue 13).

    python scripts/urdf_conversion_rate.py DIR [DIR ...] [--verbose]

Every ``*.urdf`` under the folders (e.g. ros-industrial support packages with their xacros
expanded) is loaded as a robot (``robots.source.load_urdf_robot``: checked, off-chain joints held
fixed, the kinematics of ``robots.urdf.load_robot``) and, if it loads, converted with
``urdf_to_mjcf`` and compiled; the converted model's ``flange`` site is compared with the robot's
FK at q = 0 and 8 random in-range configurations. Prints one line per file (``--verbose``) and
the totals: loaded, converted, converted with the flange within 1e-9 m, and the failure reasons.
"""
from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dualweld_sim.errors import InputError  # noqa: E402
from dualweld_sim.robots.source import RobotSource  # noqa: E402
from dualweld_sim.sim.flange_check import flange_error  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args(argv)
    files = sorted({f.resolve() for d in a.dirs for f in d.rglob("*.urdf")})
    loaded = converted = exact = 0
    load_fail: collections.Counter = collections.Counter()
    conv_fail: collections.Counter = collections.Counter()
    worst = 0.0
    missing_mesh = 0
    t0 = time.perf_counter()
    for f in files:
        src = RobotSource(urdf=f)
        try:
            robot = src.load()
        except InputError as exc:
            load_fail[str(exc).split(": ", 1)[-1][:80]] += 1
            if a.verbose:
                print(f"LOAD-REFUSED {f}: {exc}")
            continue
        loaded += 1
        try:
            spec = src.mjcf()
            model = spec.compile()
        except Exception as exc:  # noqa: BLE001  (counted, by reason)
            msg = str(exc)
            absent = "does not exist" in msg and "mesh" in msg
            conv_fail["a mesh file is absent from the copy" if absent else msg[:100]] += 1
            missing_mesh += absent
            if a.verbose:
                print(f"CONVERT-FAILED {f}: {exc}")
            continue
        converted += 1
        rng = np.random.default_rng(0)
        lo, hi = robot.limits.lower, robot.limits.upper
        q = np.vstack([np.clip(np.zeros(6), lo, hi), rng.uniform(lo, hi, size=(8, 6))])
        dp, da = flange_error(model, [f"joint{i}" for i in range(1, 7)], "flange", robot.fk,
                              np.eye(4), q)
        worst = max(worst, dp)
        exact += dp <= 1e-9
        if a.verbose:
            print(f"OK {f.name}: {getattr(robot, 'ik_method', 'closed_form')}, flange "
                  f"{dp:.2e} m {da:.2e} rad, held fixed: {list(src.prepared().held_fixed)}")
    print(f"{len(files)} URDFs, {loaded} load as 6-axis robots, {converted} convert and compile "
          f"({100.0 * converted / max(loaded, 1):.1f}% of those that load), {exact} with the "
          f"flange within 1e-9 m of FK (worst {worst:.2e} m); {time.perf_counter() - t0:.1f} s")
    if missing_mesh:
        ok = loaded - missing_mesh
        print(f"  without the {missing_mesh} whose mesh files are absent from the copy: "
              f"{converted} of {ok} ({100.0 * converted / max(ok, 1):.1f}%)")
    for title, c in (("refused at load", load_fail), ("conversion failed", conv_fail)):
        for msg, n in c.most_common():
            print(f"  {title} x{n}: {msg}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
