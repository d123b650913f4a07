"""Expand the top-level robot xacros of ROS-Industrial support packages into plain URDFs (the
test set of scripts/urdf_conversion_rate.py).

    pip install xacrodoc   # not a dependency of dualweld_sim: only for making the test set
    python scripts/expand_xacros.py ROOT

ROOT holds checkouts of support-package repositories (abb, abb_experimental, fanuc,
kuka_experimental, motoman, staubli, universal_robot, ...). Every ``ROOT/<repo>/<pkg>/urdf/*.xacro``
that is not a macro, common or gazebo file is expanded (package:// paths kept as they are) and
written beside it as ``<name>.urdf`` (``<name>_expanded.urdf`` when a ``<name>.urdf`` is there already: run it once
on fresh checkouts), so package:// and relative mesh paths resolve as in the package.
"""
from __future__ import annotations

import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    from xacrodoc import XacroDoc, packages

    root = Path(argv[0])
    packages.look_in([str(p) for p in root.iterdir() if p.is_dir()])
    ok = bad = 0
    for f in sorted(root.glob("*/*/urdf/*.xacro")):
        name = f.stem
        if "macro" in name or "common" in name or name == "ur" or \
                f.parent.parent.name.endswith("gazebo"):
            continue
        out = f.with_suffix(".urdf")
        if out.exists():  # the package ships one (run this once, on a fresh checkout)
            out = f.with_name(name + "_expanded.urdf")
        try:
            text = XacroDoc.from_file(str(f), resolve_packages=False).to_urdf_string()
        except Exception as exc:  # noqa: BLE001  (xacro raises many kinds; counted)
            bad += 1
            print(f"FAIL {f}: {type(exc).__name__}: {str(exc)[:150]}")
            continue
        out.write_text(text)
        ok += 1
    print(f"expanded {ok}, failed {bad}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
