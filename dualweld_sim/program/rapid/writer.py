"""ABB RAPID writer (IRC5, RobotWare 6; MultiMove and Arc options).

Two-robot cell: ``T_ROB1.mod`` (the torch robot ROB_1) and ``T_ROB2.mod`` (the part robot
ROB_2). The torch targets are in ``wobjPart``, held by ROB_2 (robhold FALSE, ufprog FALSE,
ufmec "ROB_2"; its user frame is the cell's work frame u in ROB_2's flange); ROB_2 carries its
TCP (``tGrip``, the work frame u) on its own targets in its base. Everything runs between
``SyncMoveOn`` and ``SyncMoveOff``, each move with ``\\ID`` (the same numbers, in the same order,
in both tasks).

Robot + positioner cell: one ``T_ROB1.mod``; the positioner is the mechanical unit ``STN1``,
the work object ``wobjTable`` is on it (ufmec "STN1", user frame = the table frame W in the
positioner's last link), its axes are ``extax`` eax_a (and eax_b), in deg.

Welding: ``ArcLStart`` (the linear approach; the arc ignites at its ToPoint), ``ArcL`` /
``ArcC`` (fly-by, z0), ``ArcLEnd`` / ``ArcCEnd`` (the arc ends at its ToPoint, fine), with
``seamdata``, ``welddata`` (its second component is the weld speed, mm/s) and ``weavedata``
declared. Joint moves are ``MoveAbsJ`` with ``\\T`` (the planned duration). ``PathAccLim`` sets
the TCP acceleration that gives the planner's speed ramps. Confdata: ``program.conf``.
"""
from __future__ import annotations

import numpy as np

from ... import __version__
from ..conf import BranchTable, abb_confdata
from ..description import ArcData, Move, ProgramDescription, pose_mm_quat

EXT_NONE = "9E9"
#: the first move, to the plan's start joints (where the controller is taken to be): s
START_S = 0.1


def _n(x: float, d: int = 4) -> str:
    s = f"{x:.{d}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _pose(T: np.ndarray) -> str:
    p, q = pose_mm_quat(T)
    return (f"[[{','.join(_n(v) for v in p)}],[{','.join(_n(v, 9) for v in q)}]]")


def _extax(values_deg: list[float]) -> str:
    vals = [_n(v, 6) for v in values_deg] + [EXT_NONE] * (6 - len(values_deg))
    return "[" + ",".join(vals) + "]"


def _robtarget(T: np.ndarray, conf: tuple[int, int, int, int], ext: list[float]) -> str:
    return f"[{_pose(T)[1:-1]},[{','.join(str(c) for c in conf)}],{_extax(ext)}]"


def _jointtarget(q6: np.ndarray, ext: list[float]) -> str:
    return f"[[{','.join(_n(v, 6) for v in np.rad2deg(q6))}],{_extax(ext)}]"


def _speed(v_mm_s: float) -> str:
    return f"[{_n(v_mm_s)},500,5000,1000]"


class _Task:
    """One task's module text being assembled: declarations and the body of main."""

    def __init__(self, name: str):
        self.name = name
        self.decl: list[str] = []
        self.body: list[str] = []
        self.count = 0

    def target(self, kind: str, value: str, prefix: str) -> str:
        self.count += 1
        name = f"{prefix}{self.count}"
        self.decl.append(f"  CONST {kind} {name} := {value};")
        return name


def _header(desc: ProgramDescription, what: str) -> list[str]:
    return [f"  ! dualweld_sim {__version__}: scene {desc.scene}, cell {desc.cell}",
            "  ! ABB IRC5, RobotWare 6 RAPID with the MultiMove and Arc options",
            f"  ! {what}",
            f"  ! weld targets within {desc.tolerance * 1e3:g} mm and "
            f"{np.rad2deg(desc.tolerance_angle):g} deg of the planned seam; lengths in mm, "
            "angles in deg"]


#: ABB weave_shape of the scene's [weave] shapes (RobotWare Arc: 0 none, 1 zigzag, 2 V, 3
#: triangular, 4 circular). ABB has no sine sweep: it is written as zigzag, which ``program
#: check`` reports as a weave mismatch.
WEAVE_SHAPE = {"zigzag": 1, "sine": 1, "triangle": 3, "circle": 4}


def _arcdata(a) -> str:
    """RobotWare 6 Arc arcdata: [sched, mode, voltage V, wirefeed m/min, control, current A,
    voltage2, wirefeed2, control2]; 0 where the scene gives none (the power source's)."""
    v = 0.0 if a.voltage is None else a.voltage
    wf = 0.0 if a.wire_feed is None else a.wire_feed * 60.0
    c = 0.0 if a.current is None else a.current
    return f"[0,0,{_n(v)},{_n(wf)},0,{_n(c)},0,0,0]"


class _Process:
    """The process data of a program: one welddata per distinct (speed, current, voltage,
    wire feed), one seamdata per distinct (start dwell, crater dwell, arc), one weavedata per
    distinct weave; ``names(arc)`` gives (seam, weld, weave) of a move's ArcData."""

    def __init__(self, desc: ProgramDescription):
        self.weld: dict = {}
        self.seam: dict = {}
        self.weave: dict = {}
        arcs = [m.arc for m in desc.moves if m.arc is not None] or \
            [ArcData("", desc.weld_speed)]
        for a in arcs:
            self.weld.setdefault(a.weld_key, (f"weld{len(self.weld) + 1}", a))
            self.seam.setdefault(self._seam_key(a), (f"seam{len(self.seam) + 1}", a))
            self.weave.setdefault(self._weave_key(a), (f"weave{len(self.weave) + 1}", a))

    @staticmethod
    def _seam_key(a) -> tuple:
        return (a.start_dwell, a.crater_dwell, a.current, a.voltage, a.wire_feed)

    @staticmethod
    def _weave_key(a) -> tuple:
        return tuple(sorted(a.weave.items())) if a.weave else ()

    def names(self, a) -> tuple[str, str, str]:
        a = a if a is not None else next(iter(self.weld.values()))[1]
        return (self.seam[self._seam_key(a)][0], self.weld[a.weld_key][0],
                self.weave[self._weave_key(a)][0])

    def lines(self) -> list[str]:
        out = ["  ! process data (RobotWare 6 Arc): welddata [weld_speed mm/s, org_weld_speed,",
               "  ! main_arc, org_arc]; arcdata [sched, mode, voltage V, wirefeed m/min, control,",
               "  ! current A, ...] from the scene's [schedule] (0: not given, the power source's);",
               "  ! seamdata: ign_move_delay = start dwell, fill_time = crater dwell (s), gas",
               "  ! pre- and postflow 0 (the cell's, not planned); weavedata [shape, type, length,",
               "  ! width, height, dwell_left, dwell_center, dwell_right (mm), ...]"]
        for name, a in self.seam.values():
            arc = _arcdata(a)
            fill = arc if a.crater_dwell > 0 else "[0,0,0,0,0,0,0,0,0]"
            out.append(f"  PERS seamdata {name} := [0,0,{arc},{_n(a.start_dwell, 3)},0,0,0,0,"
                       f"[0,0,0,0,0,0,0,0,0],0,{_n(a.crater_dwell, 3)},{fill},0,0,"
                       "[0,0,0,0,0,0,0,0,0],0];")
        for name, a in self.weld.values():
            out.append(f"  PERS welddata {name} := [{_n(a.speed * 1e3)},0,{_arcdata(a)},"
                       "[0,0,0,0,0,0,0,0,0]];")
        for name, a in self.weave.values():
            w = a.weave
            if not w:
                out.append(f"  PERS weavedata {name} := [0,0,0,0,0,0,0,0,0,0,0,0,0,0,0];")
                continue
            out.append(f"  ! {name}: the scene's [weave]; not switched on (no \\Weave): the "
                       "targets follow the planned, woven torch path")
            if w["shape"] == "sine":
                out.append(f"  ! {name}: the scene's {w['shape']} sweep has no ABB weave shape; "
                           "written as zigzag")
            out.append(f"  PERS weavedata {name} := [{WEAVE_SHAPE[w['shape']]},0,"
                       f"{_n(w['wavelength_m'] * 1e3)},{_n(2e3 * w['amplitude_m'])},0,"
                       f"{_n(w['dwell_left_m'] * 1e3)},{_n(w['dwell_centre_m'] * 1e3)},"
                       f"{_n(w['dwell_right_m'] * 1e3)},0,0,0,0,0,0,0];")
        return out


def _process_data(desc: ProgramDescription, proc: _Process) -> list[str]:
    v = max(a.speed for _, a in proc.weld.values()) * 1e3
    return proc.lines() + [
        "  ! vWeld: the TCP speed argument of the Arc instructions (RobotWare Arc moves at",
        "  ! welddata's weld_speed while the arc burns)",
        f"  CONST speeddata vWeld := {_speed(v)};",
    ]


def _tool(name: str, T: np.ndarray, robhold: bool = True) -> str:
    return (f"  PERS tooldata {name} := [{'TRUE' if robhold else 'FALSE'},{_pose(T)},"
            "[1,[0,0,50],[1,0,0,0],0,0,0]];")


def _arc_kinds(moves: tuple[Move, ...]) -> list[str]:
    """Per move: "start" (the move into a weld run: ArcLStart), "on" (ArcL / ArcC), "end"
    (ArcLEnd / ArcCEnd), or "" (not welding)."""
    out = []
    for i, m in enumerate(moves):
        nxt = moves[i + 1] if i + 1 < len(moves) else None
        if m.weld:
            out.append("end" if nxt is None or not nxt.weld else "on")
        elif nxt is not None and nxt.weld:
            out.append("start")
        else:
            out.append("")
    return out


def _torch_line(m: Move, arc: str, to: str, via: str | None, speed: str, zone: str,
                tool: str, wobj: str, ident: str, t_joint: str, proc: _Process) -> str:
    seam, weld, weave = proc.names(m.arc)
    if m.kind == "joint":
        return f"    MoveAbsJ {to}{ident}, vAir \\T:={t_joint}, fine, {tool};"
    tail = f"{zone}, {tool} \\WObj:={wobj};"
    if arc == "start":
        return (f"    ArcLStart {to}{ident}, {speed}, {seam}, {weld}, fine, {tool} "
                f"\\WObj:={wobj};")
    if arc in ("on", "end"):
        if m.kind == "circular":
            ins = "ArcCEnd" if arc == "end" else "ArcC"
            head = f"    {ins} {via}, {to}{ident}, vWeld, {seam}, {weld}"
        else:
            ins = "ArcLEnd" if arc == "end" else "ArcL"
            head = f"    {ins} {to}{ident}, vWeld, {seam}, {weld}"
        # a woven plan's targets carry the weave: its weavedata is declared, not switched on
        wv = "" if (m.arc is not None and m.arc.weave) else f" \\Weave:={weave}"
        return f"{head}{wv}, {tail}"
    if m.kind == "circular":
        return f"    MoveC {via}, {to}{ident}, {speed}, {tail}"
    return f"    MoveL {to}{ident}, {speed}, {tail}"


def _speed_name(m: Move) -> str:
    return "vWeld" if m.weld else "vApproach"


def _tables(desc: ProgramDescription, chain, cols: slice) -> BranchTable:
    """The branch bits of every Cartesian target's (and via point's) joints q[cols] at once."""
    Q = [q[cols] for m in desc.moves if m.kind != "joint"
         for q in ((m.q,) if m.q_via is None else (m.q, m.q_via))]
    return BranchTable(chain, np.array(Q).reshape(-1, 6))


def _render_two_robot(desc: ProgramDescription) -> dict[str, str]:
    kin = desc.kin
    chain = kin.chain
    b1, b2 = _tables(desc, chain, slice(0, 6)), _tables(desc, kin.chain2, slice(6, 12))
    r1, r2 = _Task("T_ROB1"), _Task("T_ROB2")
    proc = _Process(desc)
    arcs = _arc_kinds(desc.moves)
    v_app = max((m.speed for m in desc.moves if m.kind != "joint" and not m.weld),
                default=desc.weld_speed)
    for task in (r1, r2):
        task.body += ["    ConfL \\On;", "    ConfJ \\On;",
                      f"    PathAccLim TRUE \\AccMax:={_n(desc.path_accel, 6)}, TRUE "
                      f"\\DecelMax:={_n(desc.path_accel, 6)};",
                      "    WaitSyncTask sync_start, task_list;",
                      "    SyncMoveOn sync_on, task_list;"]
    ident_n = 0
    for m, arc in [(Move("joint", desc.start, duration=START_S, segment="start"), "")] + \
            list(zip(desc.moves, arcs)):
        ident_n += 10
        ident = f" \\ID:={ident_n}"
        t_joint = _n(max(m.duration, 0.0), 3)
        zone = "fine" if m.stop else "z0"
        q = m.q
        if m.kind == "joint":
            to1 = r1.target("jointtarget", _jointtarget(q[:6], []), "j")
            to2 = r2.target("jointtarget", _jointtarget(q[6:12], []), "j")
            r1.body.append(_torch_line(m, arc, to1, None, "", "", "tTorch", "wobjPart", ident,
                                       t_joint, proc))
            r2.body.append(f"    MoveAbsJ {to2}{ident}, vAir \\T:={t_joint}, fine, tGrip;")
            continue
        if m.kind == "circular":  # both on their own circle, through the same via sample
            via1 = r1.target("robtarget", _robtarget(m.torch_via, abb_confdata(
                chain, m.q_via[:6], b1), []), "p")
            via2 = r2.target("robtarget", _robtarget(m.carrier_via, abb_confdata(
                kin.chain2, m.q_via[6:12], b2), []), "p")
        to1 = r1.target("robtarget", _robtarget(m.torch, abb_confdata(chain, q[:6], b1), []),
                        "p")
        to2 = r2.target("robtarget", _robtarget(m.carrier, abb_confdata(kin.chain2, q[6:12], b2),
                                                []), "p")
        if m.kind == "circular":
            r2.body.append(f"    MoveC {via2}, {to2}{ident}, vPart, {zone}, tGrip;")
        else:
            via1 = None
            r2.body.append(f"    MoveL {to2}{ident}, vPart, {zone}, tGrip;")
        r1.body.append(_torch_line(m, arc, to1, via1, _speed_name(m), zone, "tTorch",
                                   "wobjPart", ident, t_joint, proc))
    for task in (r1, r2):
        task.body.append("    SyncMoveOff sync_off;")
    common = ['  PERS tasks task_list{2} := [["T_ROB1"],["T_ROB2"]];',
              "  VAR syncident sync_start;", "  VAR syncident sync_on;",
              "  VAR syncident sync_off;",
              "  CONST speeddata vAir := [500,500,5000,1000];"]
    m1 = (["MODULE T_ROB1"] + _header(desc, "torch robot ROB_1; its weld targets are in "
                                      "wobjPart, held by ROB_2 (T_ROB2.mod)") + common
          + [_tool("tTorch", kin.torch_tool),
             f"  PERS wobjdata wobjPart := [FALSE,FALSE,\"ROB_2\",{_pose(kin.wobj_uframe)},"
             "[[0,0,0],[1,0,0,0]]];",
             f"  CONST speeddata vApproach := {_speed(v_app * 1e3)};"]
          + _process_data(desc, proc) + r1.decl
          + ["", "  PROC main()"] + r1.body + ["  ENDPROC", "ENDMODULE", ""])
    m2 = (["MODULE T_ROB2"] + _header(desc, "part robot ROB_2; its TCP tGrip is the work "
                                      "frame u, which holds wobjPart of T_ROB1") + common
          + [_tool("tGrip", kin.carrier_tool),
             "  CONST speeddata vPart := [2000,500,5000,1000];"] + r2.decl
          + ["", "  PROC main()"] + r2.body + ["  ENDPROC", "ENDMODULE", ""])
    return {"T_ROB1.mod": "\n".join(m1), "T_ROB2.mod": "\n".join(m2)}


def _render_positioner(desc: ProgramDescription) -> dict[str, str]:
    kin = desc.kin
    chain = kin.chain
    b1 = _tables(desc, chain, slice(0, 6))
    r1 = _Task("T_ROB1")
    proc = _Process(desc)
    arcs = _arc_kinds(desc.moves)
    v_app = max((m.speed for m in desc.moves if m.kind != "joint" and not m.weld),
                default=desc.weld_speed)
    r1.body += ["    ConfL \\On;", "    ConfJ \\On;",
                f"    PathAccLim TRUE \\AccMax:={_n(desc.path_accel, 6)}, TRUE "
                f"\\DecelMax:={_n(desc.path_accel, 6)};"]
    for m, arc in [(Move("joint", desc.start, duration=START_S, segment="start"), "")] + \
            list(zip(desc.moves, arcs)):
        q = m.q
        ext = [float(v) for v in np.rad2deg(q[6:])]
        zone = "fine" if m.stop else "z0"
        if m.kind == "joint":
            to = r1.target("jointtarget", _jointtarget(q[:6], ext), "j")
            r1.body.append(_torch_line(m, arc, to, None, "", "", "tTorch", "wobjTable", "",
                                       _n(max(m.duration, 0.0), 3), proc))
            continue
        via = None
        if m.kind == "circular":
            ext_v = [float(v) for v in np.rad2deg(m.q_via[6:])]
            via = r1.target("robtarget", _robtarget(m.torch_via, abb_confdata(
                chain, m.q_via[:6], b1), ext_v), "p")
        to = r1.target("robtarget", _robtarget(m.torch, abb_confdata(chain, q[:6], b1), ext),
                       "p")
        r1.body.append(_torch_line(m, arc, to, via, _speed_name(m), zone, "tTorch",
                                   "wobjTable", "", "", proc))
    P0 = kin.positioner_base
    pb, qb = pose_mm_quat(P0)
    mod = (["MODULE T_ROB1"]
           + _header(desc, f"robot ROB_1 and the positioner STN1 ({kin.n_axes} axis"
                     f"{'es' if kin.n_axes > 1 else ''}: extax eax_a"
                     f"{', eax_b' if kin.n_axes > 1 else ''}); the weld targets are in "
                     "wobjTable on STN1")
           + [f"  ! STN1's base frame in the robot's base (system parameters): "
              f"[{','.join(_n(v) for v in pb)}],[{','.join(_n(v, 9) for v in qb)}]",
              "  CONST speeddata vAir := [500,500,5000,1000];",
              _tool("tTorch", kin.torch_tool),
              f"  PERS wobjdata wobjTable := [FALSE,FALSE,\"STN1\",{_pose(kin.wobj_uframe)},"
              "[[0,0,0],[1,0,0,0]]];",
              f"  CONST speeddata vApproach := {_speed(v_app * 1e3)};"]
           + _process_data(desc, proc) + r1.decl
           + ["", "  PROC main()"] + r1.body + ["  ENDPROC", "ENDMODULE", ""])
    return {"T_ROB1.mod": "\n".join(mod)}


def render(desc: ProgramDescription) -> dict[str, str]:
    """The modules of ``desc``: {file name: text}."""
    if desc.kin.kind == "two_robot":
        return _render_two_robot(desc)
    return _render_positioner(desc)
