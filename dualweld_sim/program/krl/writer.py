"""KUKA KRL writer (KR C4, KSS 8.3), robot + positioner cell: ``DUALWELD.src`` and
``DUALWELD.dat``.

The positioner is external kinematic 1 (``MACHINE_DEF[2]``, axes E1 [E2]); ``$BASE`` is coupled
to it in the EK form, ``EK(MACHINE_DEF[2].ROOT, MACHINE_DEF[2].MECH_TYPE, TABLE)`` with TABLE the
table frame W in the positioner's flange, so the E6POS targets (X, Y, Z mm, A, B, C deg with
R = Rz(A) Ry(B) Rx(C), S and T from ``program.conf``, E1/E2 deg) are in W. Weld moves are LIN /
CIRC at ``$VEL.CP`` (m/s, the weld schedule's ``WDATn.VEL``) with ``$ORI_TYPE = #VAR`` and ``$CIRC_TYPE = #PATH``, flying by
(C_DIS, 0.3 mm) inside a seam; the arc is switched by the output ARC_ON with TRIGGER at the
first weld motion's start (DISTANCE=0) and the last one's end (DISTANCE=1); with a start
dwell the arc ignites at the end of the move onto the seam and ``WAIT SEC WDATn.START_TIME``
holds the torch there, with a crater dwell ``WAIT SEC WDATn.CRATER_TIME`` after the last weld
motion precedes ``ARC_ON=FALSE``. The schedules are ``ARCDAT_T`` structures in the .dat (our
own STRUC: ArcTech's own data types are the technology package's). ``$ACC.CP`` gives
the planner's speed ramps. Air moves are PTP to E6AXIS targets at ``$VEL_AXIS`` /
``$VEL_EXTAX`` (percent of the machine's axis speeds: the run's transition fraction) and 100 %
acceleration.
"""
from __future__ import annotations

import numpy as np

from ... import __version__
from ..conf import BranchTable, kuka_status_turn
from ..description import ProgramDescription, pose_mm_abc

NAME = "DUALWELD"


def _n(x: float, d: int = 4) -> str:
    s = f"{x:.{d}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _ext(values_deg: list[float]) -> str:
    vals = list(values_deg) + [0.0] * (6 - len(values_deg))
    return ",".join(f"E{k + 1} {_n(v, 6)}" for k, v in enumerate(vals))


def _frame(T: np.ndarray) -> str:
    p, abc = pose_mm_abc(T)
    return (f"{{X {_n(p[0])},Y {_n(p[1])},Z {_n(p[2])},A {_n(abc[0], 6)},B {_n(abc[1], 6)},"
            f"C {_n(abc[2], 6)}}}")


def render(desc: ProgramDescription) -> dict[str, str]:
    """``DUALWELD.src`` and ``DUALWELD.dat`` of ``desc`` (the robot + positioner cell)."""
    kin = desc.kin
    chain = kin.chain
    n_ax = kin.n_axes
    bits = BranchTable(chain, np.array([q[:6] for m in desc.moves if m.kind != "joint"
                                        for q in ((m.q,) if m.q_via is None
                                                  else (m.q, m.q_via))]).reshape(-1, 6))
    frac = _n(100.0 * desc.joint_speed_fraction, 3)
    head = [f";dualweld_sim {__version__}: scene {desc.scene}, cell {desc.cell}",
            ";KUKA KR C4, KSS 8.3 KRL; the positioner is external kinematic 1 (E1"
            f"{', E2' if n_ax > 1 else ''})",
            f";weld targets within {desc.tolerance * 1e3:g} mm and "
            f"{np.rad2deg(desc.tolerance_angle):g} deg of the planned seam"]
    dat = ["&ACCESS RVP", "&REL 1", f"DEFDAT {NAME}"] + head + [
        f"DECL FRAME TORCH={_frame(kin.torch_tool)}",
        f"DECL FRAME TABLE={_frame(kin.wobj_uframe)}",
        f"DECL REAL PATH_ACC={_n(desc.path_accel, 6)}",
        "SIGNAL ARC_ON $OUT[1]",
        ";the weld schedules: our own structure (ArcTech's stArcDat_T is the technology",
        ";package's); VEL m/s, CURRENT A, VOLTAGE V, WIRE_FEED m/min, START_TIME / CRATER_TIME s",
        ";(arc on at rest), WEAVE_PAT 0 none / 1 triangle, WEAVE_LEN wavelength mm, WEAVE_AMP",
        ";amplitude mm, WEAVE_DL / DC / DR dwell lengths mm (left, centre, right)",
        "STRUC ARCDAT_T REAL VEL,CURRENT,VOLTAGE,WIRE_FEED,START_TIME,CRATER_TIME,INT WEAVE_PAT,"
        "REAL WEAVE_LEN,WEAVE_AMP,WEAVE_DL,WEAVE_DC,WEAVE_DR"]
    wdat: dict = {}

    def key(a) -> tuple:
        return (a.weld_key, a.start_dwell, a.crater_dwell, tuple(sorted((a.weave or {}).items())))

    for m in desc.moves:
        a = m.arc
        if a is None or key(a) in wdat:
            continue
        wdat[key(a)] = name = f"WDAT{len(wdat) + 1}"
        w = a.weave or {}
        if w and w["shape"] != "zigzag":
            dat.append(f";{name}: the scene's {w['shape']} sweep has no KUKA pattern; "
                       "written as triangle")
        vals = [("VEL", _n(a.speed, 9)), ("CURRENT", _n(a.current or 0.0)),
                ("VOLTAGE", _n(a.voltage or 0.0)), ("WIRE_FEED", _n((a.wire_feed or 0.0) * 60)),
                ("START_TIME", _n(a.start_dwell, 3)), ("CRATER_TIME", _n(a.crater_dwell, 3)),
                ("WEAVE_PAT", "1" if w else "0"),
                ("WEAVE_LEN", _n(w.get("wavelength_m", 0.0) * 1e3)),
                ("WEAVE_AMP", _n(w.get("amplitude_m", 0.0) * 1e3)),
                ("WEAVE_DL", _n(w.get("dwell_left_m", 0.0) * 1e3)),
                ("WEAVE_DC", _n(w.get("dwell_centre_m", 0.0) * 1e3)),
                ("WEAVE_DR", _n(w.get("dwell_right_m", 0.0) * 1e3))]
        dat.append(f"DECL ARCDAT_T {name}={{{','.join(f'{k} {v}' for k, v in vals)}}}")
    src = ["&ACCESS RVP", "&REL 1", f"DEF {NAME}( )"] + head + [
        "$TOOL=TORCH",
        "$BASE=EK(MACHINE_DEF[2].ROOT,MACHINE_DEF[2].MECH_TYPE,TABLE)",
        "$IPO_MODE=#BASE", "$ORI_TYPE=#VAR", "$CIRC_TYPE=#PATH", "$APO.CDIS=0.3",
        "$ACC.CP=PATH_ACC"]
    src += [f"$VEL_AXIS[{k}]={frac}" for k in range(1, 7)]
    src += [f"$ACC_AXIS[{k}]=100" for k in range(1, 7)]
    src += [f"$VEL_EXTAX[{k}]={frac}" for k in range(1, n_ax + 1)]
    src += [f"$ACC_EXTAX[{k}]=100" for k in range(1, n_ax + 1)]
    count = 0

    def decl(kind: str, value: str, prefix: str) -> str:
        nonlocal count
        count += 1
        name = f"{prefix}{count}"
        dat.append(f"DECL {kind} {name}={value}")
        return name

    def e6pos(T: np.ndarray, q: np.ndarray) -> str:
        p, abc = pose_mm_abc(T)
        s, t = kuka_status_turn(chain, q[:6], bits)
        return (f"{{X {_n(p[0])},Y {_n(p[1])},Z {_n(p[2])},A {_n(abc[0], 6)},"
                f"B {_n(abc[1], 6)},C {_n(abc[2], 6)},S {s},T {t},"
                f"{_ext([float(v) for v in np.rad2deg(q[6:])])}}}")

    def e6axis(q: np.ndarray) -> str:
        a = ",".join(f"A{k + 1} {_n(v, 6)}" for k, v in enumerate(np.rad2deg(q[:6])))
        return f"{{{a},{_ext([float(v) for v in np.rad2deg(q[6:])])}}}"

    src.append(f"PTP {decl('E6AXIS', e6axis(desc.start), 'XA')}")
    vel = None
    moves = desc.moves
    for i, m in enumerate(moves):
        prev = moves[i - 1] if i else None
        nxt = moves[i + 1] if i + 1 < len(moves) else None
        if m.kind == "joint":
            src.append(f"PTP {decl('E6AXIS', e6axis(m.q), 'XA')}")
            continue
        want = f"{wdat[key(m.arc)]}.VEL" if m.weld else _n(m.speed, 6)
        if want != vel:
            src.append(f"$VEL.CP={want}")
            vel = want
        first = m.weld and (prev is None or not prev.weld)
        last = m.weld and (nxt is None or not nxt.weld)
        into = not m.weld and nxt is not None and nxt.weld
        if first and not (prev is not None and prev.dwell_after > 0):
            src.append("TRIGGER WHEN DISTANCE=0 DELAY=0 DO ARC_ON=TRUE")
        if into and m.dwell_after > 0:     # the arc ignites at the end, the torch waits
            src.append("TRIGGER WHEN DISTANCE=1 DELAY=0 DO ARC_ON=TRUE")
        if last and m.dwell_after <= 0:
            src.append("TRIGGER WHEN DISTANCE=1 DELAY=0 DO ARC_ON=FALSE")
        to = decl("E6POS", e6pos(m.torch, m.q), "XP")
        apo = "" if m.stop else " C_DIS"
        if m.kind == "circular":
            via = decl("E6POS", e6pos(m.torch_via, m.q_via), "XP")
            src.append(f"CIRC {via},{to}{apo}")
        else:
            src.append(f"LIN {to}{apo}")
        if into and m.dwell_after > 0:
            src.append(f"WAIT SEC {wdat[key(m.arc)]}.START_TIME")
        if last and m.dwell_after > 0:    # crater fill at rest, then the arc off
            src += [f"WAIT SEC {wdat[key(m.arc)]}.CRATER_TIME", "ARC_ON=FALSE"]
    src.append("END")
    dat.append("ENDDAT")
    return {f"{NAME}.src": "\n".join(src) + "\n", f"{NAME}.dat": "\n".join(dat) + "\n"}
