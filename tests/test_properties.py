"""Property-based tests (hypothesis): scene parsing, calibration input and the IK.

Every generated input either works or is refused with one clear InputError line; nothing else
escapes. Each property runs at least 500 generated cases (counted and asserted), derandomized
(the same cases on every run), without deadlines.
"""
from __future__ import annotations

import json
import math
import re
from datetime import date, datetime, time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomllib
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from dualweld_sim import cells, robots, scene
from dualweld_sim.cells.zhang2012.scene import ZhangScene
from dualweld_sim.calibration import calibrate, calibrate_joints, load_touch_points
from dualweld_sim.calibration.methods import transform
from dualweld_sim.errors import InputError
from dualweld_sim.kinematics.branches import LIMIT_TOL

#: every table's keys of a two-robot scene (envelope and cell tables)
SCHEMA = scene.schema(cells.get("zhang2012"))

N = 500


@pytest.fixture(autouse=True)
def _no_local_constants(monkeypatch):
    """Hypothesis (6.13x+) also draws literals found in the loaded local modules, so a derandomized
    run would change with any edit of the package, and with the order tests import it in. The
    properties here must not: they run without that pool (internal API; if it moves, the
    patch is skipped and the runs are merely less reproducible)."""
    try:
        from hypothesis.internal.conjecture import providers
        empty = providers.Constants()
    except (ImportError, AttributeError, TypeError):  # pragma: no cover
        return
    monkeypatch.setattr(providers, "_get_local_constants", lambda: empty)


SETTINGS = settings(max_examples=N, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])
SCENES = Path(__file__).resolve().parents[1] / "scenes"
CAL_CSV = SCENES / "zhang2012_calibration.csv"
BASE_TEXT = (SCENES / "zhang2012_seam2.toml").read_text().replace(
    '"zhang2012_calibration.csv"', json.dumps(str(CAL_CSV)))
BASE = tomllib.loads(BASE_TEXT)
ARM = robots.get("zhang2012_arm")


# --- a small TOML writer (tomllib only reads) ------------------------------------------------

_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else _string(k)


def _string(s: str) -> str:
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                            "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (datetime, date, time)):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def dumps(data: dict[str, Any]) -> str:
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"[{_key(k)}]")
            lines += [f"{_key(kk)} = {_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("props")


def test_writer_round_trips_the_base_scene():
    assert tomllib.loads(dumps(BASE)) == BASE


# --- strategies ------------------------------------------------------------------------------

texts = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
keys = st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=16)
scalars = st.one_of(
    st.integers(min_value=-(2 ** 70), max_value=2 ** 70),
    st.sampled_from([10 ** 400, -(10 ** 400), 2 ** 63, -(2 ** 63) - 1, 2 ** 1024]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e4, max_value=1e4),
    texts, st.booleans(),
    st.datetimes(min_value=datetime(1000, 1, 1)), st.dates(min_value=date(1000, 1, 1)),
    st.sampled_from(["zhang2012_arm", "mitre_oval", "bent_pipe", "zhang2012", ""]),
)
values = st.recursive(scalars, lambda c: st.lists(c, max_size=6)
                      | st.dictionaries(keys, c, max_size=3), max_leaves=8)
PLACES = [(t, k) for t, d in BASE.items() if isinstance(d, dict) for k in d]


def _numeric_like(v: Any) -> st.SearchStrategy:
    """Plausible edits of a value: scaled, negated, zeroed, off by one; lists element-wise."""
    if isinstance(v, bool):
        return st.booleans()
    if isinstance(v, (int, float)):
        return st.one_of(st.sampled_from([0, -v, v * 10, v / 10, v + 1, v - 1, v * 1e6, 1e-9]),
                         st.floats(min_value=-1e5, max_value=1e5, allow_nan=False))
    if isinstance(v, list) and v:
        return st.lists(st.one_of(_numeric_like(v[0]), scalars), min_size=0,
                        max_size=len(v) + 2)
    return values


@st.composite
def mutated_scenes(draw) -> tuple[str, str, str]:
    """(TOML text, kind of edit, the table or key edited) from one random edit of seam 2."""
    data = json.loads(json.dumps(BASE))
    kind = draw(st.sampled_from(["drop_key", "drop_table", "value", "nudge", "new_key",
                                 "new_table_key", "rename_key"]))
    table, key = draw(st.sampled_from(PLACES))
    if kind == "drop_key":
        del data[table][key]
        target = key
    elif kind == "drop_table":
        del data[table]
        target = table
    elif kind == "value":
        data[table][key] = draw(values)
        target = key
    elif kind == "nudge":
        data[table][key] = draw(_numeric_like(BASE[table][key]))
        target = key
    elif kind == "rename_key":
        new = draw(keys.filter(lambda k: k not in SCHEMA[table]))
        data[table][new] = data[table].pop(key)
        target = new
    elif kind == "new_key":
        new = draw(keys.filter(lambda k: k not in SCHEMA[table]))
        data[table][new] = draw(values)
        target = new
    else:
        new = draw(keys.filter(lambda k: k not in SCHEMA[""]))
        data[new] = draw(values)
        target = new
    # the positioner cell is another module's business: keep these scenes in the zhang cell
    assume(data.get("scene", {}).get("cell", "zhang2012") != "my2019_positioner")
    return dumps(data), kind, target


def _check_refusal(exc: InputError, name: str) -> str:
    msg = str(exc)
    assert msg and "\n" not in msg and len(msg) < 400, msg
    assert msg.startswith(name) or msg.startswith("scene file"), msg
    assert "Traceback" not in msg
    return msg


def _check_scene(sc: ZhangScene) -> None:
    """A scene that loads is usable: finite SI values within the documented ranges."""
    assert 1e-4 <= sc.weld.speed <= 0.5 and sc.motion.dt > 0 and sc.timestep > 0
    assert np.all(np.isfinite(sc.T_R1_R2)) and np.all(np.isfinite(sc.weld.spot))
    assert np.all(sc.motion.max_accel > 0)
    assert 0 < sc.pipe.wall < sc.pipe.diameter / 2 < sc.pipe.bend_radius
    assert set(sc.weld.arcs) <= {1, 2} and 1 <= sc.seam_index <= 3
    assert isinstance(sc.output.video, bool) and 16 <= sc.output.width <= 7680


def test_scene_edits_load_or_are_refused_clearly(work):
    seen = {"loaded": 0, "refused": 0}
    path = work / "edited.toml"

    @SETTINGS
    @given(mutated_scenes())
    def check(case):
        text, kind, target = case
        path.write_text(text, encoding="utf-8")
        try:
            sc = scene.load(path)
        except InputError as exc:
            msg = _check_refusal(exc, path.name)
            seen["refused"] += 1
            if kind in ("new_key", "new_table_key", "rename_key"):
                assert "unknown key" in msg, msg
            elif kind in ("drop_table", "drop_key"):
                assert target in msg or "calibration" in msg, msg
            m = re.match(rf"{re.escape(path.name)}:(\d+): ", msg)
            if m and kind in ("value", "nudge"):
                # the line is the edited key's, or that of a key the message relates it to
                line = text.splitlines()[int(m.group(1)) - 1]
                line_key = line.split("=")[0].strip()
                assert target in line or line.startswith("[") or (
                    target in msg and line_key in msg), (msg, line)
            return
        seen["loaded"] += 1
        _check_scene(sc)
        if kind in ("new_key", "new_table_key", "rename_key"):
            raise AssertionError(f"unknown key {target!r} was accepted")

    check()
    assert seen["loaded"] + seen["refused"] >= N
    assert seen["loaded"] > 30 and seen["refused"] > 200, seen


@st.composite
def corrupted_texts(draw) -> bytes:
    raw = BASE_TEXT.encode()
    kind = draw(st.sampled_from(["bytes", "truncate", "insert", "line_drop", "line_dup",
                                 "garbage", "nesting", "long_number"]))
    if kind == "garbage":
        return draw(st.binary(max_size=400))
    if kind == "long_number":
        digits = b"9" * draw(st.integers(300, 6000))
        return raw.replace(b"speed_mm_s = 16.0", b"speed_mm_s = " + digits, 1)
    if kind == "nesting":
        n = draw(st.integers(1, 6000))
        return raw.replace(b"[scene]", b"x = " + b"[" * n + b"]" * n + b"\n[scene]", 1)
    if kind == "truncate":
        return raw[:draw(st.integers(0, len(raw)))]
    lines = raw.split(b"\n")
    if kind in ("line_drop", "line_dup"):
        i = draw(st.integers(0, len(lines) - 1))
        lines[i:i + 1] = [] if kind == "line_drop" else [lines[i], lines[i]]
        return b"\n".join(lines)
    i = draw(st.integers(0, len(raw)))
    blob = draw(st.one_of(st.binary(min_size=1, max_size=8),
                          st.sampled_from([b"[", b"]", b"=", b'"', b"\n[weld]\n", b"\x00",
                                           b"\xff", b"#", b"{", b"'''", b"\\"])))
    if kind == "bytes":
        return raw[:i] + blob + raw[i + len(blob):]
    return raw[:i] + blob + raw[i:]


def test_corrupted_scene_files_load_or_are_refused_clearly(work):
    seen = {"loaded": 0, "refused": 0, "toml": 0}
    path = work / "corrupt.toml"

    @SETTINGS
    @given(corrupted_texts())
    def check(raw):
        path.write_bytes(raw)
        try:
            sc = scene.load(path)
        except InputError as exc:
            msg = _check_refusal(exc, path.name)
            seen["refused"] += 1
            if "broken TOML" in msg and "at line" in msg:
                seen["toml"] += 1
                n = int(re.search(r"at line (\d+)", msg).group(1))
                assert msg.startswith(f"{path.name}:{n}: ")
            return
        seen["loaded"] += 1
        _check_scene(sc)

    check()
    assert sum(v for k, v in seen.items() if k != "toml") >= N
    assert seen["refused"] > 100 and seen["toml"] > 50 and seen["loaded"] > 10, seen


# --- calibration input -----------------------------------------------------------------------

_CAL_LINES = CAL_CSV.read_text().splitlines()
cells = st.one_of(
    st.floats(min_value=-400, max_value=400).map(lambda x: f"{x:.6g}"),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", " ", "abc", "1e400", "-0", "0x10", "1_0", "nan", "\"3\"", "1,2"]),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=6),
)


@st.composite
def touch_point_files(draw) -> str:
    kind = draw(st.sampled_from(["cells", "rows", "header", "random_rows", "comments"]))
    header = _CAL_LINES[0].split(",")
    rows = [ln.split(",") for ln in _CAL_LINES[1:]]
    if kind == "cells":
        for _ in range(draw(st.integers(1, 4))):
            r = draw(st.integers(0, len(rows) - 1))
            c = draw(st.integers(0, len(header) - 1))
            rows[r][c] = draw(cells)
    elif kind == "rows":
        rows = draw(st.lists(st.sampled_from(rows), max_size=6))
        rows = [[f"Q{i}"] + r[1:] for i, r in enumerate(rows)]
    elif kind == "header":
        i = draw(st.integers(0, len(header) - 1))
        header[i] = draw(st.one_of(st.sampled_from(header), texts))
    elif kind == "random_rows":
        n = draw(st.integers(0, 7))
        rows = [[f"R{i}"] + [f"{x:.6g}" for x in draw(st.lists(
            st.floats(min_value=-360, max_value=360), min_size=12, max_size=12))]
                for i in range(n)]
    else:
        rows = [["# " + ",".join(r)] if draw(st.booleans()) else r for r in rows]
    return "\n".join(",".join(r) for r in [header] + rows) + "\n"


def test_touch_point_files_calibrate_or_are_refused_clearly(work):
    seen = {"ok": 0, "refused": 0}
    path = work / "points.csv"
    tool1, tool2 = np.array([0, 0, 0.303]), np.array([0, 0, 0.21])

    @SETTINGS
    @given(touch_point_files())
    def check(text):
        path.write_text(text, encoding="utf-8")
        try:
            tp = load_touch_points(path)
            cal, p1, p2 = calibrate_joints(tp.q_r1, tp.q_r2, tool1, tool2, ARM, ARM, tp.names)
        except InputError as exc:
            msg = str(exc)
            assert msg and "\n" not in msg and len(msg) < 400, msg
            seen["refused"] += 1
            return
        seen["ok"] += 1
        assert len(tp) >= 3 and cal.residuals_m.shape == (len(tp),)
        assert np.all(np.isfinite(cal.T_R1_R2)) and np.all(np.isfinite(cal.residuals_m))
        R = cal.T_R1_R2[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0
        assert np.allclose(np.linalg.norm(cal.T_R1_R2[:3, :3] @ p2.T + cal.T_R1_R2[:3, 3:]
                                          - p1.T, axis=0), cal.residuals_m, atol=1e-12)

    check()
    assert seen["ok"] + seen["refused"] >= N
    assert seen["ok"] > 50 and seen["refused"] > 100, seen


def _rotation(q4: np.ndarray) -> np.ndarray:
    w, x, y, z = q4 / np.linalg.norm(q4)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


coords = st.floats(min_value=-3.0, max_value=3.0)
quats = st.lists(st.floats(min_value=-1, max_value=1), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1)


@st.composite
def point_sets(draw) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Touch points in R2, a true T_R1_R2 and the points in R1 (the same physical points)."""
    n = draw(st.integers(3, 8))
    kind = draw(st.sampled_from(["random", "line", "near_line", "repeat", "plane"]))
    p2 = np.array(draw(st.lists(st.lists(coords, min_size=3, max_size=3), min_size=n,
                                max_size=n)))
    if kind in ("line", "near_line"):
        a, d = p2[0], p2[1] - p2[0]
        p2 = a + np.outer(np.linspace(0, 1, n), d)
        if kind == "near_line":
            p2[n // 2] += draw(st.floats(min_value=-2e-3, max_value=2e-3)) * np.array([0, 0, 1])
    elif kind == "repeat":
        p2[1] = p2[0] + draw(st.floats(min_value=-5e-4, max_value=5e-4))
    elif kind == "plane":
        p2[:, 2] = 0.0
    T = transform(_rotation(np.array(draw(quats))), np.array(draw(st.lists(
        coords, min_size=3, max_size=3))))
    return p2 @ T[:3, :3].T + T[:3, 3], p2, T


def test_point_sets_recover_the_transform_or_are_refused_clearly():
    seen = {"ok": 0, "refused": 0}

    @SETTINGS
    @given(point_sets())
    def check(case):
        p1, p2, T = case
        try:
            cal = calibrate(p1, p2)
        except InputError as exc:
            msg = str(exc)
            assert "\n" not in msg and ("collinear" in msg or "repeated" in msg), msg
            seen["refused"] += 1
            return
        seen["ok"] += 1
        # exact data: residuals at round-off, and the transform recovered to the conditioning
        assert cal.max_residual_m < 1e-6
        assert np.allclose(cal.T_R1_R2, T, atol=1e-4)

    check()
    assert seen["ok"] + seen["refused"] >= N
    assert seen["ok"] > 100 and seen["refused"] > 50, seen


# --- inverse kinematics ----------------------------------------------------------------------

def _joint(j: int) -> st.SearchStrategy:
    lo, hi = float(ARM.limits.lower[j]), float(ARM.limits.upper[j])
    special = [lo, hi, 0.0, (lo + hi) / 2]
    if j == 4:
        special += [1e-9, -1e-9, 1e-6]
    return st.one_of(st.floats(min_value=lo, max_value=hi), st.sampled_from(special))


joint_vectors = st.tuples(*[_joint(j) for j in range(6)]).map(np.array)


def _errors(q: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    Tq = ARM.fk(q)
    return (float(np.abs(Tq[..., :3, 3] - T[:3, 3]).max()),
            float(np.abs(Tq[..., :3, :3] - T[:3, :3]).max()))


def test_ik_finds_every_reachable_configuration():
    """FK(q) for any in-range q: ik returns q itself (twins aside) and only exact solutions,
    next to the wrist singularity too (where theta4 + theta6 is what is defined, so the
    returned q may differ from q in theta4 and theta6)."""
    count = [0]

    @SETTINGS
    @given(joint_vectors)
    def check(q):
        count[0] += 1
        T = ARM.fk(q)
        sols = ARM.ik(T, q_ref=q)
        assert len(sols) >= 1
        assert np.all(ARM.in_range(sols)) and np.all(np.isfinite(sols))
        ep, er = _errors(sols, T)
        near_singular = abs(np.sin(q[4])) < 1e-6
        # a twin within LIMIT_TOL (1e-9 rad) beyond a limit is clipped onto it, which may cost
        # that much in angle (and ~2 m lever arm times it in position)
        assert ep < 3 * LIMIT_TOL
        assert er < 3 * LIMIT_TOL, (np.rad2deg(q), er)
        if not near_singular:
            assert np.abs(sols[0] - q).max() < 1e-6, (np.rad2deg(q), np.rad2deg(sols[0]))

    check()
    assert count[0] >= N


def test_ik_of_any_pose_is_exact_or_empty():
    count = {"reached": 0, "empty": 0}

    @SETTINGS
    @given(quats, st.lists(coords, min_size=3, max_size=3))
    def check(qu, p):
        T = np.eye(4)
        T[:3, :3] = _rotation(np.array(qu))
        T[:3, 3] = p
        sols = ARM.ik(T)
        if len(sols) == 0:
            count["empty"] += 1
            qb, reach = ARM.ik_branches(T)
            # refused: out of reach, or reachable only outside the joint ranges
            assert not reach.any() or not np.any(ARM.in_range(qb[reach]))
            return
        count["reached"] += 1
        assert np.all(ARM.in_range(sols))
        ep, er = _errors(sols, T)
        assert ep < 3 * LIMIT_TOL and er < 1e-6

    check()
    assert sum(count.values()) >= N
    assert count["reached"] > 100 and count["empty"] > 50, count


@pytest.mark.parametrize("bad", [np.eye(3), np.zeros((4, 4, 2)), np.full((4, 4), np.nan)])
def test_ik_refuses_malformed_poses(bad):
    if bad.shape == (4, 4):
        assert ARM.ik(bad).shape == (0, 6)          # NaN: nothing reached, no exception
    else:
        with pytest.raises(ValueError, match="one 4x4 pose"):
            ARM.ik(bad)
