"""ABB RAPID reader: parses the modules of a program folder (``*.mod``) into
:mod:`program.readback` structures, for the subset the writer uses and with RAPID's rules:

* every data name an instruction uses is declared in the module or predefined (fine, zN, vN,
  tool0, wobj0);
* every move between ``SyncMoveOn`` and ``SyncMoveOff`` carries ``\\ID``, none outside; the
  tasks have the same \\IDs in the same order;
* instructions outside the subset are refused (file and line).

Units as written (mm, deg, mm/s, quaternions) become SI here.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..conf import bits_of_cfx
from ..readback import ReadArc, ReadWeave, ReadMove, ReadProgram, ReadTarget, ReadTask, fail

_NUM = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
EXT_NONE = 8.9e9

#: instruction -> positional argument roles
INSTRUCTIONS: dict[str, tuple[str, ...]] = {
    "MoveAbsJ": ("to", "speed", "zone", "tool"),
    "MoveJ": ("to", "speed", "zone", "tool"),
    "MoveL": ("to", "speed", "zone", "tool"),
    "MoveC": ("via", "to", "speed", "zone", "tool"),
    "ArcLStart": ("to", "speed", "seam", "weld", "zone", "tool"),
    "ArcL": ("to", "speed", "seam", "weld", "zone", "tool"),
    "ArcLEnd": ("to", "speed", "seam", "weld", "zone", "tool"),
    "ArcC": ("via", "to", "speed", "seam", "weld", "zone", "tool"),
    "ArcCEnd": ("via", "to", "speed", "seam", "weld", "zone", "tool"),
    "SyncMoveOn": ("sync", "tasks"),
    "SyncMoveOff": ("sync",),
    "WaitSyncTask": ("sync", "tasks"),
    "ConfL": (),
    "ConfJ": (),
    "PathAccLim": ("acc_on", "dec_on"),
}
MOVES = {k for k in INSTRUCTIONS if k.startswith(("Move", "Arc"))}
#: the type each data argument must have
ROLE_TYPES = {"to": ("robtarget", "jointtarget"), "via": ("robtarget",), "speed": ("speeddata",),
              "tool": ("tooldata",), "seam": ("seamdata",), "weld": ("welddata",),
              "sync": ("syncident",), "tasks": ("tasks",)}
PREDEFINED_TOOLS = {"tool0": [True, [[0, 0, 0], [1, 0, 0, 0]], [0.001, [0, 0, 0.001],
                                                                 [1, 0, 0, 0], 0, 0, 0]]}
PREDEFINED_WOBJ = {"wobj0": [False, True, "", [[0, 0, 0], [1, 0, 0, 0]],
                             [[0, 0, 0], [1, 0, 0, 0]]]}


@dataclass
class _Stmt:
    text: str
    line: int


@dataclass
class _Data:
    type: str
    value: Any
    line: int


def _strip_comment(line: str) -> str:
    out, in_str = [], False
    for ch in line:
        if ch == '"':
            in_str = not in_str
        if ch == "!" and not in_str:
            break
        out.append(ch)
    return "".join(out)


def _statements(text: str, file: str) -> list[_Stmt]:
    """Statements (';'-terminated, or the MODULE / PROC / ENDPROC / ENDMODULE lines)."""
    out: list[_Stmt] = []
    buf, start = "", 0
    for i, raw in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw).strip()
        if not line:
            continue
        if not buf and re.match(r"^(MODULE|ENDMODULE|PROC|ENDPROC)\b", line):
            out.append(_Stmt(line, i))
            continue
        if not buf:
            start = i
        buf += " " + line
        while ";" in buf:
            head, buf = buf.split(";", 1)
            if head.strip():
                out.append(_Stmt(head.strip(), start))
            buf = buf.strip()
            start = i
    if buf.strip():
        raise fail(f"{file}:{start}", f"statement without its ';': {buf.strip()[:40]!r}")
    return out


class _Values:
    """A recursive-descent parser of RAPID literals: [aggregates], numbers, strings,
    TRUE/FALSE and data names (returned as ("ref", name))."""

    def __init__(self, s: str, where: str):
        self.s, self.i, self.where = s, 0, where

    def _ws(self) -> None:
        while self.i < len(self.s) and self.s[self.i].isspace():
            self.i += 1

    def value(self) -> Any:
        self._ws()
        s = self.s
        if self.i >= len(s):
            raise fail(self.where, "a value is missing")
        c = s[self.i]
        if c == "[":
            self.i += 1
            items = []
            self._ws()
            if s[self.i:self.i + 1] == "]":
                self.i += 1
                return items
            while True:
                items.append(self.value())
                self._ws()
                if self.i >= len(s):
                    raise fail(self.where, "an aggregate '[' is not closed")
                if s[self.i] == ",":
                    self.i += 1
                    continue
                if s[self.i] == "]":
                    self.i += 1
                    return items
                raise fail(self.where, f"unexpected {s[self.i]!r} in an aggregate")
        if c == '"':
            j = s.find('"', self.i + 1)
            if j < 0:
                raise fail(self.where, "a string is not closed")
            v = s[self.i + 1:j]
            self.i = j + 1
            return v
        m = _NUM.match(s, self.i)
        if m:
            self.i = m.end()
            return float(m.group())
        m = _IDENT.match(s, self.i)
        if m:
            self.i = m.end()
            w = m.group()
            if w.upper() in ("TRUE", "FALSE"):
                return w.upper() == "TRUE"
            return ("ref", w)
        raise fail(self.where, f"cannot read a value at {s[self.i:self.i + 20]!r}")

    def done(self) -> bool:
        self._ws()
        return self.i >= len(self.s)


def _split_top(s: str) -> list[str]:
    """Split at commas outside brackets and strings."""
    parts, depth, in_str, cur = [], 0, False, []
    for ch in s:
        if ch == '"':
            in_str = not in_str
        elif not in_str and ch == "[":
            depth += 1
        elif not in_str and ch == "]":
            depth -= 1
        if ch == "," and depth == 0 and not in_str:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts]


_SWITCH = re.compile(r"\\([A-Za-z][A-Za-z0-9_]*)(?:\s*:=\s*)?")


def _piece(piece: str, where: str) -> tuple[Any, dict[str, Any]]:
    """A comma piece: its value (or None) and its switches {name: value or True}."""
    sw: dict[str, Any] = {}
    k = piece.find("\\")
    head, rest = (piece, "") if k < 0 else (piece[:k], piece[k:])
    value = None
    if head.strip():
        p = _Values(head.strip(), where)
        value = p.value()
        if not p.done():
            raise fail(where, f"unexpected text {head.strip()!r}")
    while rest.strip():
        m = _SWITCH.match(rest.strip())
        if not m:
            raise fail(where, f"cannot read {rest.strip()[:30]!r}")
        r = rest.strip()[m.end():]
        if ":=" in m.group(0):
            p = _Values(r, where)
            sw[m.group(1)] = p.value()
            rest = r[p.i:]
        else:
            sw[m.group(1)] = True
            rest = r
    return value, sw


_DECL = re.compile(r"^(?:LOCAL\s+)?(?:TASK\s+)?(CONST|PERS|VAR)\s+([A-Za-z]\w*)\s+"
                   r"([A-Za-z]\w*)(\{\s*\d+\s*\})?\s*(?::=\s*(.*))?$", re.S)
_ZONE = re.compile(r"^(fine|z\d+)$")
_PRE_SPEED = re.compile(r"^v(\d+)$")


@dataclass
class _Module:
    name: str
    file: str
    data: dict[str, _Data]
    body: list[_Stmt]


def _parse_module(path: Path) -> _Module:
    file = path.name
    stmts = _statements(path.read_text(encoding="utf-8", errors="replace"), file)
    if not stmts or not stmts[0].text.startswith("MODULE"):
        raise fail(f"{file}:1", "a RAPID module starts with MODULE <name>")
    name = stmts[0].text.split()[1] if len(stmts[0].text.split()) > 1 else ""
    data: dict[str, _Data] = {}
    body: list[_Stmt] = []
    in_proc = False
    for st in stmts[1:]:
        where = f"{file}:{st.line}"
        t = st.text
        if t.startswith("PROC"):
            if not re.match(r"^PROC\s+main\s*\(\s*\)$", t):
                raise fail(where, f"only PROC main() is read, got {t!r}")
            in_proc = True
            continue
        if t == "ENDPROC":
            in_proc = False
            continue
        if t == "ENDMODULE":
            break
        if in_proc:
            body.append(st)
            continue
        m = _DECL.match(t)
        if not m:
            raise fail(where, f"not a data declaration: {t[:50]!r}")
        _, typ, dname, _, init = m.groups()
        value = None
        if init is not None:
            p = _Values(init, where)
            value = p.value()
            if not p.done():
                raise fail(where, f"unexpected text after the value of {dname}")
        if dname in data:
            raise fail(where, f"{dname} is declared twice (line {data[dname].line})")
        data[dname] = _Data(typ, value, st.line)
    return _Module(name, file, data, body)


def _pose(v: Any, where: str) -> np.ndarray:
    try:
        p = np.asarray(v[0], dtype=float) * 1e-3
        q = np.asarray(v[1], dtype=float)
    except (TypeError, ValueError, IndexError):
        raise fail(where, "a pose is [[x,y,z],[q1,q2,q3,q4]]") from None
    if p.shape != (3,) or q.shape != (4,) or abs(np.linalg.norm(q) - 1.0) > 1e-4:
        raise fail(where, "a pose is [[x,y,z],[q1,q2,q3,q4]] with a unit quaternion")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    T[:3, 3] = p
    return T


def _ext(v: Any, where: str) -> np.ndarray:
    e = np.asarray(v, dtype=float)
    if e.shape != (6,):
        raise fail(where, "extax has six values (9E9 where unused)")
    used = e[e < EXT_NONE]
    return np.deg2rad(used)


class _Task:
    def __init__(self, mod: _Module):
        self.mod = mod

    def where(self, line: int) -> str:
        return f"{self.mod.file}:{line}"

    def ref(self, v: Any, role: str, line: int) -> tuple[str, _Data]:
        if not (isinstance(v, tuple) and v[0] == "ref"):
            raise fail(self.where(line), f"{role}: a data name is expected")
        name = v[1]
        d = self.mod.data.get(name)
        if d is None:
            if role == "tool" and name in PREDEFINED_TOOLS:
                return name, _Data("tooldata", PREDEFINED_TOOLS[name], 0)
            raise fail(self.where(line), f"undeclared data name {name!r} ({role})")
        if role in ROLE_TYPES and d.type not in ROLE_TYPES[role]:
            raise fail(self.where(line), f"{name} is {d.type}, {role} must be "
                       f"{' or '.join(ROLE_TYPES[role])}")
        return name, d

    def target(self, v: Any, line: int) -> ReadTarget:
        _, d = self.ref(v, "to", line)
        w = self.where(d.line)
        val = d.value
        if d.type == "jointtarget":
            j = np.asarray(val[0], dtype=float)
            if j.shape != (6,):
                raise fail(w, "jointtarget robax has six values")
            return ReadTarget(joints=np.deg2rad(j), ext=_ext(val[1], w))
        T = _pose(val[:2], w)
        conf = np.asarray(val[2], dtype=float)
        if conf.shape != (4,) or np.any(conf != np.round(conf)) or not 0 <= conf[3] <= 7:
            raise fail(w, "confdata is [cf1,cf4,cf6,cfx], integers, cfx 0..7")
        c = conf.astype(int)
        return ReadTarget(pose=T, bits=bits_of_cfx(int(c[3])),
                          quadrants={0: int(c[0]), 3: int(c[1]), 5: int(c[2])},
                          ext=_ext(val[3], w))

    def speed(self, v: Any, line: int) -> tuple[float, float]:
        if isinstance(v, tuple) and _PRE_SPEED.match(v[1]) and v[1] not in self.mod.data:
            return float(_PRE_SPEED.match(v[1]).group(1)) * 1e-3, np.deg2rad(500.0)
        _, d = self.ref(v, "speed", line)
        s = np.asarray(d.value, dtype=float)
        if s.shape != (4,) or np.any(s <= 0):
            raise fail(self.where(d.line), "speeddata is [v_tcp, v_ori, v_leax, v_reax] > 0")
        return float(s[0]) * 1e-3, float(np.deg2rad(s[1]))

    def zone(self, v: Any, line: int) -> tuple[bool, float]:
        """(stop point, zone radius m): fine, or the predefined zN (N mm; z0: 0.3 mm)."""
        if not (isinstance(v, tuple) and _ZONE.match(v[1])):
            raise fail(self.where(line), f"zone: fine or zN expected, got {v!r}")
        if v[1] == "fine":
            return True, 0.0
        n = int(v[1][1:])
        return False, (0.3 if n == 0 else float(n)) * 1e-3


#: weave_shape numbers of RobotWare Arc weavedata
_WEAVE_SHAPES = {1: "zigzag", 2: "v", 3: "triangle", 4: "circle"}  # the scene's names


def _nums(v: Any, n: int, what: str, where: str) -> list[float]:
    if not isinstance(v, list) or len(v) != n or not all(isinstance(x, (int, float))
                                                         and not isinstance(x, bool)
                                                         for x in v):
        raise fail(where, f"{what} has {n} numbers")
    return [float(x) for x in v]


def _arc(t: "_Task", wd: _Data, sd: _Data, wvd: _Data | None) -> ReadArc:
    """The process data of an Arc instruction: welddata [weld_speed mm/s, org_weld_speed,
    main_arc, org_arc] with arcdata [sched, mode, voltage V, wirefeed m/min, control, current A,
    ...]; seamdata's ign_move_delay (4th) and fill_time (11th) s; weavedata's shape, length,
    width, dwells (mm)."""
    ww, sw_ = t.where(wd.line), t.where(sd.line)
    w = wd.value
    if not isinstance(w, list) or len(w) != 4:
        raise fail(ww, "welddata is [weld_speed, org_weld_speed, main_arc, org_arc]")
    speed = _nums(w[:2], 2, "welddata's speeds", ww)[0]
    if speed <= 0:
        raise fail(ww, "welddata's weld_speed must be > 0")
    main = _nums(w[2], 9, "arcdata", ww)
    s = sd.value
    if not isinstance(s, list) or len(s) != 16:
        raise fail(sw_, "seamdata has 16 components (RobotWare 6 Arc)")
    start, fill = float(s[3]), float(s[10])
    weave = None
    if wvd is not None:
        wv = _nums(wvd.value, 15, "weavedata", t.where(wvd.line))
        if int(wv[0]) != 0:
            if int(wv[0]) not in _WEAVE_SHAPES:
                raise fail(t.where(wvd.line), f"weave_shape {wv[0]:g} is not 0..4")
            weave = ReadWeave(_WEAVE_SHAPES[int(wv[0])], wv[3] * 0.5e-3, wv[2] * 1e-3,
                              wv[5] * 1e-3, wv[6] * 1e-3, wv[7] * 1e-3, active=True)
    return ReadArc(speed * 1e-3, main[5], main[2], main[3] / 60.0, start, fill, weave, ww,
                   weave_records=False)


def _read_task(mod: _Module) -> tuple[ReadTask, list[tuple[int | None, str]]]:
    """The task's moves and its (ident, where) list of synchronized moves."""
    t = _Task(mod)
    moves: list[ReadMove] = []
    idents: list[tuple[int | None, str]] = []
    in_sync = False
    tool_T, wobj_T, unit, path_acc = None, np.eye(4), "", np.inf
    for st in mod.body:
        where = t.where(st.line)
        m = re.match(r"^([A-Za-z]\w*)\b\s*(.*)$", st.text, re.S)
        if not m:
            raise fail(where, f"cannot read {st.text[:40]!r}")
        ins, rest = m.group(1), m.group(2)
        if ins not in INSTRUCTIONS:
            raise fail(where, f"unknown instruction {ins!r}")
        pieces = _split_top(rest) if rest.strip() else []
        args, sw = [], {}
        for p in pieces:
            v, s = _piece(p, where)
            if v is not None:
                args.append(v)
            sw.update(s)
        roles = INSTRUCTIONS[ins]
        if len(args) != len(roles):
            raise fail(where, f"{ins} takes {len(roles)} arguments ({', '.join(roles)}), "
                       f"got {len(args)}")
        a = dict(zip(roles, args))
        if ins == "SyncMoveOn":
            t.ref(a["sync"], "sync", st.line)
            t.ref(a["tasks"], "tasks", st.line)
            in_sync = True
            continue
        if ins == "SyncMoveOff":
            t.ref(a["sync"], "sync", st.line)
            in_sync = False
            continue
        if ins == "WaitSyncTask":
            t.ref(a["sync"], "sync", st.line)
            t.ref(a["tasks"], "tasks", st.line)
            continue
        if ins in ("ConfL", "ConfJ"):
            continue
        if ins == "PathAccLim":
            if a["acc_on"] is True and "AccMax" in sw:
                path_acc = float(sw["AccMax"])
            continue
        # a move
        ident = sw.get("ID")
        if in_sync and ident is None:
            raise fail(where, f"{ins} between SyncMoveOn and SyncMoveOff has no \\ID")
        if not in_sync and ident is not None:
            raise fail(where, f"{ins} has \\ID outside SyncMoveOn / SyncMoveOff")
        if ident is not None:
            idents.append((int(ident), where))
        tool_name, tool_d = t.ref(a["tool"], "tool", st.line)
        T_tool = _pose(tool_d.value[1], t.where(tool_d.line))
        if tool_T is not None and not np.allclose(tool_T, T_tool, atol=1e-9):
            raise fail(where, "a task uses one tool (tooldata) throughout")
        tool_T = T_tool
        if "WObj" in sw:
            wname = sw["WObj"]
            if not (isinstance(wname, tuple) and wname[1] in mod.data
                    and mod.data[wname[1]].type == "wobjdata"):
                raise fail(where, f"undeclared data name {wname!r} (\\WObj)")
            wd = mod.data[wname[1]]
            ww = t.where(wd.line)
            wv = wd.value
            if len(wv) != 5 or wv[0] is not False or wv[1] is not False:
                raise fail(ww, "a coordinated work object is [FALSE,FALSE,\"unit\",uframe,"
                           "oframe] (robhold and ufprog FALSE)")
            wobj_T = _pose(wv[3], ww) @ _pose(wv[4], ww)
            unit = wv[2]
        v, vo = t.speed(a["speed"], st.line)
        stop, zone = t.zone(a["zone"], st.line)
        to = t.target(a["to"], st.line)
        via = t.target(a["via"], st.line) if "via" in a else None
        if ins == "MoveAbsJ":
            if to.joints is None:
                raise fail(where, "MoveAbsJ takes a jointtarget")
            time = float(sw["T"]) if "T" in sw else None
            moves.append(ReadMove("joint", to, where, speed=v, v_ori=vo, time=time,
                                  stop=True, ident=ident))
            continue
        if to.pose is None or (via is not None and via.pose is None):
            raise fail(where, f"{ins} takes robtargets")
        weld = ins in ("ArcL", "ArcC", "ArcLEnd", "ArcCEnd")
        arc, dwell = None, 0.0
        if ins.startswith("Arc"):
            _, wd = t.ref(a["weld"], "weld", st.line)
            _, sd = t.ref(a["seam"], "seam", st.line)
            wvd = None
            if "Weave" in sw:
                wv_name = sw["Weave"]
                if not (isinstance(wv_name, tuple) and wv_name[1] in mod.data
                        and mod.data[wv_name[1]].type == "weavedata"):
                    raise fail(where, f"undeclared data name {wv_name!r} (\\Weave)")
                wvd = mod.data[wv_name[1]]
            arc = _arc(t, wd, sd, wvd)
            if weld:  # while the arc burns, the TCP moves at welddata's weld_speed
                v = arc.speed
            # the arc ignites at ArcLStart's ToPoint and waits ign_move_delay; ArcLEnd /
            # ArcCEnd fill the crater for fill_time at theirs
            dwell = arc.start_dwell if ins == "ArcLStart" else \
                arc.crater_dwell if ins.endswith("End") else 0.0
        kind = "circular" if "via" in a else ("joint" if ins == "MoveJ" else "linear")
        if kind == "joint":
            raise fail(where, "MoveJ to a robtarget is not read (use MoveAbsJ)")
        if dwell > 0 and not stop:
            raise fail(where, f"{ins} dwells {dwell:g} s at a fly-by point (zone): use fine")
        moves.append(ReadMove(kind, to, where, via=via, speed=v, v_ori=vo, stop=stop,
                              weld=weld, ident=ident, arc=arc, dwell_after=dwell, zone=zone))
    if in_sync:
        raise fail(f"{mod.file}:{mod.body[-1].line if mod.body else 1}",
                   "SyncMoveOn without SyncMoveOff")
    if tool_T is None:
        raise fail(f"{mod.file}:1", "the task has no moves")
    return ReadTask(mod.name, tuple(moves), tool_T, wobj_T, unit, path_acc, mod.file), idents


def detect(folder: Path) -> bool:
    return any(Path(folder).glob("*.mod"))


def read(folder: Path) -> ReadProgram:
    """Read every module of ``folder``; the task whose work object is held by another
    mechanical unit's robot first."""
    files = sorted(Path(folder).glob("*.mod"))
    if not files:
        raise fail(str(folder), "no RAPID modules (*.mod)")
    tasks, idents = [], []
    for f in files:
        task, ids = _read_task(_parse_module(f))
        tasks.append(task)
        idents.append(ids)
    if len(tasks) > 1:
        base = idents[0]
        for task, ids in zip(tasks[1:], idents[1:]):
            for k in range(max(len(base), len(ids))):
                a = base[k] if k < len(base) else None
                b = ids[k] if k < len(ids) else None
                if a is None or b is None or a[0] != b[0]:
                    at = (b or a)[1]
                    raise fail(at, f"unequal \\ID lists: {tasks[0].file} has {len(base)} "
                               f"synchronized moves, {task.file} {len(ids)}; first difference "
                               f"at move {k + 1} (\\ID {a[0] if a else '-'} vs "
                               f"{b[0] if b else '-'})")
            if len({i for i, _ in ids}) != len(ids):
                raise fail(task.file, "an \\ID appears twice")
    order = sorted(range(len(tasks)), key=lambda k: (tasks[k].wobj_unit.startswith("ROB") is
                                                     False, k))
    return ReadProgram("rapid", tuple(tasks[k] for k in order))
