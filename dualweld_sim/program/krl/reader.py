"""KUKA KRL reader: one ``.src`` with its ``.dat`` into :mod:`program.readback` structures.

Reads the subset the writer uses, with KRL's rules: every name a statement uses is declared in
the .dat (or is a system variable), ``$BASE`` is coupled to the external kinematic in the EK
form, ``TRIGGER ... DO ARC_ON=...`` switches the arc at the start (DISTANCE=0) or the end
(DISTANCE=1) of the next motion, ``ARC_ON=TRUE|FALSE`` at once, ``WAIT SEC`` with the arc
on is a dwell at the stop point before it; ``$VEL.CP=WDATn.VEL`` names the weld schedule
(``STRUC ARCDAT_T``) of the weld motions that follow; anything else is refused with file and line. PTP moves are
timed from the machine's axis speeds and accelerations times ``$VEL_AXIS`` / ``$ACC_AXIS``
(``$VEL_EXTAX`` / ``$ACC_EXTAX``) percent, which the controller (``program.controller``) takes
from the run's joint limits.
"""
from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..conf import bits_of_status
from ..readback import ReadArc, ReadMove, ReadWeave, ReadProgram, ReadTarget, ReadTask, fail

_DECL = re.compile(r"^DECL\s+(E6POS|E6AXIS|FRAME|REAL|ARCDAT_T)\s+([A-Za-z_]\w*)\s*=\s*(.+)$",
                   re.I)
_STRUC = re.compile(r"^STRUC\s+ARCDAT_T\s+(.+)$", re.I)
#: the components of the weld schedule structure the writer declares
ARCDAT_FIELDS = ("VEL", "CURRENT", "VOLTAGE", "WIRE_FEED", "START_TIME", "CRATER_TIME",
                 "WEAVE_PAT", "WEAVE_LEN", "WEAVE_AMP", "WEAVE_DL", "WEAVE_DC", "WEAVE_DR")
_FIELD = re.compile(r"^([A-Za-z_]\w*)\.([A-Za-z_]\w*)$")
_WAIT = re.compile(r"^WAIT\s+SEC\s+(.+)$", re.I)
_SET = re.compile(r"^([A-Za-z_]\w*)\s*=\s*(TRUE|FALSE)$", re.I)
_SIGNAL = re.compile(r"^SIGNAL\s+([A-Za-z_]\w*)\s+\$OUT\[(\d+)\]$", re.I)
_STRUCT = re.compile(r"^\{(.*)\}$")
_ASSIGN = re.compile(r"^(\$[A-Z_.]+(?:\[\d+\])?)\s*=\s*(.+)$", re.I)
_TRIGGER = re.compile(r"^TRIGGER\s+WHEN\s+DISTANCE\s*=\s*([01])\s+DELAY\s*=\s*0\s+DO\s+"
                      r"([A-Za-z_]\w*)\s*=\s*(TRUE|FALSE)$", re.I)
_EK = re.compile(r"^EK\s*\(\s*MACHINE_DEF\[(\d+)\]\.ROOT\s*,\s*MACHINE_DEF\[\1\]\.MECH_TYPE\s*,"
                 r"\s*([A-Za-z_]\w*)\s*\)$", re.I)
_NUM = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")


def _struct(text: str, where: str) -> dict[str, float]:
    m = _STRUCT.match(text.strip())
    if not m:
        raise fail(where, f"a structure {{...}} is expected, got {text[:30]!r}")
    out = {}
    for part in m.group(1).split(","):
        kv = part.strip().split()
        if len(kv) != 2 or not _NUM.match(kv[1]):
            raise fail(where, f"cannot read the component {part.strip()!r}")
        out[kv[0].upper()] = float(kv[1])
    return out


def _frame(d: dict[str, float], where: str) -> np.ndarray:
    try:
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("ZYX", [d["A"], d["B"], d["C"]], degrees=True).as_matrix()
        T[:3, 3] = np.array([d["X"], d["Y"], d["Z"]]) * 1e-3
    except KeyError as exc:
        raise fail(where, f"component {exc.args[0]} missing") from None
    return T


def _lines(path: Path) -> list[tuple[int, str]]:
    out = []
    for i, raw in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        line = raw.split(";", 1)[0].strip()
        if line and not line.startswith("&"):
            out.append((i, line))
    return out


def detect(folder: Path) -> bool:
    return any(Path(folder).glob("*.src"))


def read(folder: Path) -> ReadProgram:
    """Read the one .src of ``folder`` and the .dat of the same name."""
    srcs = sorted(Path(folder).glob("*.src"))
    if len(srcs) != 1:
        raise fail(str(folder), f"one .src is expected, found {len(srcs)}")
    src = srcs[0]
    dat = src.with_suffix(".dat")
    if not dat.is_file():
        raise fail(str(src), f"its data list {dat.name} is missing")
    data: dict[str, tuple[str, object, str]] = {}
    signals: dict[str, int] = {}
    struc = False
    lines = _lines(dat)
    if not lines or not re.match(r"^DEFDAT\s+\w+", lines[0][1], re.I):
        raise fail(f"{dat.name}:1", "a data list starts with DEFDAT <name>")
    for ln, text in lines[1:]:
        where = f"{dat.name}:{ln}"
        if re.match(r"^ENDDAT$", text, re.I):
            break
        m = _SIGNAL.match(text)
        if m:
            signals[m.group(1).upper()] = int(m.group(2))
            continue
        m = _STRUC.match(text)
        if m:
            fields = re.findall(r"[A-Za-z_]\w*", re.sub(r"\b(REAL|INT)\b", "", m.group(1),
                                                       flags=re.I))
            if tuple(f.upper() for f in fields) != ARCDAT_FIELDS:
                raise fail(where, f"STRUC ARCDAT_T has the components {', '.join(ARCDAT_FIELDS)}")
            struc = True
            continue
        m = _DECL.match(text)
        if not m:
            raise fail(where, f"not a declaration: {text[:50]!r}")
        typ, name, value = m.group(1).upper(), m.group(2).upper(), m.group(3)
        if typ == "ARCDAT_T" and not struc:
            raise fail(where, "ARCDAT_T is used before its STRUC declaration")
        if name in data:
            raise fail(where, f"{name} is declared twice")
        if typ == "REAL":
            if not _NUM.match(value.strip()):
                raise fail(where, f"REAL {name} needs a number")
            data[name] = (typ, float(value), where)
        else:
            data[name] = (typ, _struct(value, where), where)

    def get(name: str, types: tuple[str, ...], where: str):
        key = name.strip().upper()
        if key not in data:
            raise fail(where, f"undeclared data name {name.strip()!r}")
        typ, val, dwhere = data[key]
        if typ not in types:
            raise fail(where, f"{name.strip()} is {typ}, {'/'.join(types)} expected")
        return val, dwhere

    def real(text: str, where: str) -> float:
        t = text.strip()
        if _NUM.match(t):
            return float(t)
        f = _FIELD.match(t)
        if f:
            d, dwhere = get(f.group(1), ("ARCDAT_T",), where)
            if f.group(2).upper() not in d:
                raise fail(dwhere, f"{f.group(1)} has no component {f.group(2)}")
            return float(d[f.group(2).upper()])
        return float(get(t, ("REAL",), where)[0])

    def arcdat(text: str, where: str) -> ReadArc | None:
        """The weld schedule a $VEL.CP = WDATn.VEL names (None for a plain speed)."""
        f = _FIELD.match(text.strip())
        if not f:
            return None
        d, dwhere = get(f.group(1), ("ARCDAT_T",), where)
        missing = [k for k in ARCDAT_FIELDS if k not in d]
        if missing:
            raise fail(dwhere, f"component {missing[0]} missing")
        weave = None
        if int(d["WEAVE_PAT"]) == 1:
            weave = ReadWeave("zigzag", d["WEAVE_AMP"] * 1e-3, d["WEAVE_LEN"] * 1e-3,
                              d["WEAVE_DL"] * 1e-3, d["WEAVE_DC"] * 1e-3, d["WEAVE_DR"] * 1e-3)
        elif int(d["WEAVE_PAT"]) != 0:
            raise fail(dwhere, "WEAVE_PAT is 0 (none) or 1 (triangle)")
        return ReadArc(d["VEL"], d["CURRENT"], d["VOLTAGE"], d["WIRE_FEED"] / 60.0,
                       d["START_TIME"], d["CRATER_TIME"], weave, dwhere)

    def e6pos(name: str, where: str) -> ReadTarget:
        d, dwhere = get(name, ("E6POS",), where)
        if "S" not in d or "T" not in d:
            raise fail(dwhere, "E6POS needs S and T")
        s, t = int(d["S"]), int(d["T"])
        ext = np.deg2rad([d.get(f"E{k}", 0.0) for k in range(1, 7)])
        return ReadTarget(pose=_frame(d, dwhere), bits=bits_of_status(s),
                          negative={k: bool(t >> k & 1) for k in range(6)}, ext=ext)

    def e6axis(name: str, where: str) -> ReadTarget:
        d, dwhere = get(name, ("E6AXIS",), where)
        try:
            j = np.deg2rad([d[f"A{k}"] for k in range(1, 7)])
        except KeyError as exc:
            raise fail(dwhere, f"component {exc.args[0]} missing") from None
        return ReadTarget(joints=j, ext=np.deg2rad([d.get(f"E{k}", 0.0) for k in range(1, 7)]))

    lines = _lines(src)
    if not lines or not re.match(r"^DEF\s+\w+\s*\(\s*\)$", lines[0][1], re.I):
        raise fail(f"{src.name}:1", "a program starts with DEF <name>( )")
    moves: list[ReadMove] = []
    tool = base = None
    unit = ""
    vel_cp, acc_cp = None, np.inf
    cdis_mm = 0.0
    vel_ax, acc_ax = np.full(6, 100.0), np.full(6, 100.0)
    vel_ex, acc_ex = np.full(6, 100.0), np.full(6, 100.0)
    arc = False
    sched: ReadArc | None = None
    pending: list[tuple[int, bool]] = []
    ended = False
    for ln, text in lines[1:]:
        where = f"{src.name}:{ln}"
        up = text.upper()
        if up == "END":
            ended = True
            break
        m = _TRIGGER.match(text)
        if m:
            if m.group(2).upper() not in signals:
                raise fail(where, f"undeclared data name {m.group(2)!r} (a SIGNAL)")
            pending.append((int(m.group(1)), m.group(3).upper() == "TRUE"))
            continue
        m = _WAIT.match(text)
        if m:
            if pending:
                raise fail(where, "WAIT SEC between a TRIGGER and its motion")
            if not moves or not moves[-1].stop or not arc:
                raise fail(where, "WAIT SEC is read as a dwell with the arc on at a stop point")
            moves[-1] = replace(moves[-1], dwell_after=moves[-1].dwell_after +
                                real(m.group(1), where))
            continue
        m = _SET.match(text)
        if m:
            if m.group(1).upper() not in signals:
                raise fail(where, f"undeclared data name {m.group(1)!r} (a SIGNAL)")
            arc = m.group(2).upper() == "TRUE"
            continue
        m = _ASSIGN.match(text)
        if m:
            var, val = m.group(1).upper(), m.group(2).strip()
            if var == "$TOOL":
                tool = _frame(get(val, ("FRAME",), where)[0], where)
            elif var == "$BASE":
                e = _EK.match(val)
                if not e:
                    raise fail(where, "$BASE is coupled to the positioner in the EK form: "
                               "EK(MACHINE_DEF[n].ROOT,MACHINE_DEF[n].MECH_TYPE,frame)")
                base = _frame(get(e.group(2), ("FRAME",), where)[0], where)
                unit = f"MACHINE_DEF[{e.group(1)}]"
            elif var in ("$IPO_MODE", "$ORI_TYPE", "$CIRC_TYPE"):
                want = {"$IPO_MODE": "#BASE", "$ORI_TYPE": "#VAR", "$CIRC_TYPE": "#PATH"}[var]
                if val.upper() != want:
                    raise fail(where, f"{var} = {val} is not read (only {want})")
            elif var == "$APO.CDIS":
                cdis_mm = real(val, where)
            elif var == "$VEL.CP":
                vel_cp = real(val, where)
                sched = arcdat(val, where)
            elif var == "$ACC.CP":
                acc_cp = real(val, where)
            elif re.match(r"^\$(VEL|ACC)_(AXIS|EXTAX)\[([1-6])\]$", var):
                mm = re.match(r"^\$(VEL|ACC)_(AXIS|EXTAX)\[([1-6])\]$", var)
                arr = {("VEL", "AXIS"): vel_ax, ("ACC", "AXIS"): acc_ax,
                       ("VEL", "EXTAX"): vel_ex, ("ACC", "EXTAX"): acc_ex}[mm.group(1),
                                                                          mm.group(2)]
                arr[int(mm.group(3)) - 1] = real(val, where)
            else:
                raise fail(where, f"unknown system variable {var}")
            continue
        m = re.match(r"^(PTP|LIN|CIRC)\s+(.+?)(\s+C_DIS)?$", text, re.I)
        if not m:
            raise fail(where, f"unknown instruction {text.split()[0]!r}")
        kind, args, cdis = m.group(1).upper(), m.group(2), bool(m.group(3))
        # the arc: switched at the start of this motion (0) or at its end (1)
        starts = [on for d, on in pending if d == 0]
        ends = [on for d, on in pending if d == 1]
        pending = []
        if starts:
            arc = starts[-1]
        weld = arc
        if kind == "PTP":
            if weld:
                raise fail(where, "PTP with the arc on")
            moves.append(ReadMove("joint", e6axis(args, where), where,
                                  axis_percent=(vel_ax.copy(), acc_ax.copy(), vel_ex.copy(),
                                                acc_ex.copy()), stop=True))
        else:
            if vel_cp is None:
                raise fail(where, f"{kind} before $VEL.CP is set")
            if kind == "CIRC":
                parts = [p.strip() for p in args.split(",")]
                if len(parts) != 2:
                    raise fail(where, "CIRC takes an auxiliary point and an end point")
                via, to = e6pos(parts[0], where), e6pos(parts[1], where)
            else:
                via, to = None, e6pos(args, where)
            moves.append(ReadMove("circular" if via is not None else "linear", to, where,
                                  via=via, speed=vel_cp, stop=not cdis, weld=weld,
                                  arc=sched if weld else None,
                                  zone=cdis_mm * 1e-3 if cdis else 0.0))
        if ends:
            arc = ends[-1]
    if not ended:
        raise fail(src.name, "END is missing")
    if tool is None or base is None:
        raise fail(src.name, "$TOOL and $BASE must be set before the first motion")
    task = ReadTask(src.stem, tuple(moves), tool, base, unit, acc_cp, src.name)
    return ReadProgram("krl", (task,))
