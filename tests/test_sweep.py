"""The sweep's parts without a cluster: the sweep file, the cases and their scene TOMLs, the
Wilson interval, the rows, a case run in-process (error and timeout rows), the search hint."""
from __future__ import annotations

import json
import math
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from dualweld_sim import resources, scene
from dualweld_sim.errors import InputError
from dualweld_sim.sweep import cases, results, scenetoml, spec, worker
from dualweld_sim.sweep.search import hint


def _sweep(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "sw.toml"
    p.write_text(text, encoding="utf-8")
    return p


MC = """[sweep]
scene = "zhang2012_seam2"
kind = "monte_carlo"
cases = 5
seed = 4
[vary]
"weld.spot_mm" = { sigma = [2.0, 2.0, 2.0] }
"weld.torch_roll_deg" = { uniform = [230.0, 250.0] }
"robots.T_R1_R2_xyz_mm" = { sigma = 0.0 }
"""


@pytest.mark.parametrize("n,k,lo,hi", [(263, 81, 0.2553, 0.3662), (148, 15, 0.0624, 0.1605),
                                       (20, 0, 0.0, 0.1611), (10, 10, 0.7225, 1.0)])
def test_wilson_against_newcombe_1998(n, k, lo, hi):
    """Newcombe (1998), Stat. Med. 17, Table I, method 3 (score interval without
    continuity correction)."""
    a, b = results.wilson(k, n)
    assert a == pytest.approx(lo, abs=1e-4) and b == pytest.approx(hi, abs=1e-4)


_plain = st.one_of(st.floats(allow_nan=False, allow_infinity=True), st.integers(-10**12, 10**12),
                   st.booleans(), st.text(max_size=20))


@settings(max_examples=40, deadline=None)
@given(st.dictionaries(st.text(min_size=1, max_size=8),
                       st.dictionaries(st.text(min_size=1, max_size=8),
                                       st.one_of(_plain, st.lists(_plain, max_size=4)),
                                       max_size=5), max_size=4))
def test_scene_toml_round_trip(data):
    """What dumps writes reads back to the same values, floats to the bit."""
    back = tomllib.loads(scenetoml.dumps(data, header="a\nb"))
    assert back == data
    assert repr(back) == repr(data)


def test_cases_are_seeded_and_named_by_their_scene(tmp_path):
    sp = spec.read(_sweep(tmp_path, MC))
    a, b = cases.resolve(sp), cases.resolve(sp)
    assert [c.id for c in a] == [c.id for c in b] and len({c.id for c in a}) == 5
    assert all(c.id == scenetoml.digest(c.text) for c in a)
    # the draws: base + default_rng(seed).normal, key by key in the file's order
    rng = np.random.default_rng(4)
    spot = np.array([1000.0, 600.0, 300.0]) + rng.normal(0.0, 2.0, 3)
    roll = rng.uniform(230.0, 250.0)
    assert a[0].values["weld.spot_mm"] == [round(x, 6) for x in spot]
    assert a[0].values["weld.torch_roll_deg"] == round(roll, 6)
    other = spec.read(_sweep(tmp_path, MC.replace("seed = 4", "seed = 5")))
    assert cases.resolve(other)[0].id != a[0].id
    d = tomllib.loads(a[0].text)
    assert d["weld"]["spot_mm"] == a[0].values["weld.spot_mm"]
    assert d["output"] == {**tomllib.loads(resources.default_scene().read_text())["output"],
                           "video": False, "plots": False}


def test_calibrated_base_frame_becomes_a_pose_that_loads_the_same(tmp_path):
    """sigma 0 on T_R1_R2: the case scene (a pose, calibration dropped) gives the calibrated
    frame of the base scene."""
    c = cases.resolve(spec.read(_sweep(tmp_path, MC)))[0]
    d = tomllib.loads(c.text)
    assert "calibration" not in d["robots"] and "tool1_mm" not in d["robots"]
    p = tmp_path / "case" / "scene.toml"
    p.parent.mkdir()
    p.write_text(c.text, encoding="utf-8")
    T_case = scene.load(p).T_R1_R2
    T_base = scene.load("zhang2012_seam2").T_R1_R2
    assert np.abs(T_case[:3, 3] - T_base[:3, 3]).max() <= 0.5e-9   # drawn values: 1e-6 mm
    assert np.abs(T_case[:3, :3] - T_base[:3, :3]).max() < 1e-10


def test_paths_resolve_from_the_case_folder(tmp_path):
    """A user's scene beside its own calibration CSV: the case names it by absolute path; a
    bundled scene's data keeps its relative name (found as bundled data anywhere)."""
    own = tmp_path / "mine"
    own.mkdir()
    shutil.copy(resources.scenes_dir() / "zhang2012_calibration.csv", own / "cal.csv")
    text = resources.default_scene().read_text().replace('"zhang2012_calibration.csv"',
                                                          '"cal.csv"')
    (own / "s.toml").write_text(text, encoding="utf-8")
    sp = spec.read(_sweep(tmp_path, MC.replace('"zhang2012_seam2"', '"mine/s.toml"')
                          .replace('"robots.T_R1_R2_xyz_mm" = { sigma = 0.0 }\n', "")))
    c = cases.resolve(sp)[0]
    assert tomllib.loads(c.text)["robots"]["calibration"] == str((own / "cal.csv").resolve())
    bundled = cases.resolve(spec.read(_sweep(tmp_path, MC.replace(
        '"robots.T_R1_R2_xyz_mm" = { sigma = 0.0 }\n', ""))))[0]
    assert tomllib.loads(bundled.text)["robots"]["calibration"] == "zhang2012_calibration.csv"
    far = tmp_path / "elsewhere" / "x" / "scene.toml"
    far.parent.mkdir(parents=True)
    for t in (c.text, bundled.text):
        far.write_text(t, encoding="utf-8")
        scene.read(far)          # every file found


def test_grid_combines_values(tmp_path):
    sp = spec.read(_sweep(tmp_path, """[sweep]
scene = "zhang2012_seam2"
kind = "grid"
[vary]
"weld.speed_mm_s" = { values = [8.0, 16.0, 24.0] }
"weld.torch_roll_deg" = { values = [235.0, 245.0] }
"""))
    cs = cases.resolve(sp)
    assert [(c.values["weld.speed_mm_s"], c.values["weld.torch_roll_deg"]) for c in cs] == \
        [(8.0, 235.0), (8.0, 245.0), (16.0, 235.0), (16.0, 245.0), (24.0, 235.0), (24.0, 245.0)]


@pytest.mark.parametrize("body,where", [
    ('[sweep]\nscene = "zhang2012_seam2"\nkind = "mc"\n', "sw.toml:3: [sweep] kind"),
    ('[sweep]\nscene = "zhang2012_seam2"\ncases = 0\n', "sw.toml:3: [sweep] cases"),
    ('[sweep]\nscene = "zhang2012_seam2"\ncase = 3\n', "sw.toml:3: [sweep] case"),
    ('[sweep]\nscene = "zhang2012_seam2"\nkind = "grid"\n[vary]\n"weld.spot_mm" = '
     '{ sigma = 1.0 }\n', "sw.toml:5: [vary] weld.spot_mm"),
    ('[sweep]\nscene = "zhang2012_seam2"\ncases = 2\n[vary]\n"weld.spot_mm" = '
     '{ uniform = [3.0, 1.0] }\n', "sw.toml:5: [vary] weld.spot_mm"),
    ('[sweep]\nscene = "zhang2012_seam2"\ncases = 2\n[vary]\nspot = { sigma = 1.0 }\n',
     "sw.toml:5: [vary] spot"),
])
def test_bad_sweep_files_name_line_and_key(tmp_path, body, where):
    with pytest.raises(InputError) as e:
        spec.read(_sweep(tmp_path, body))
    assert where in str(e.value)


def test_a_varied_key_the_scene_refuses_is_refused_before_any_case_runs(tmp_path):
    sp = spec.read(_sweep(tmp_path, MC.replace('"weld.torch_roll_deg"', '"weld.torch_rol_deg"')))
    with pytest.raises(InputError, match="torch_rol_deg"):
        cases.resolve(sp)
    sp = spec.read(_sweep(tmp_path, MC.replace('sigma = [2.0, 2.0, 2.0]', 'sigma = [2.0, 2.0]')))
    with pytest.raises(InputError, match="2 sigmas for a value of 3"):
        cases.resolve(sp)


def test_rows_carry_every_metric_and_the_error():
    rep = {"passed": False, "failed_checks": ["reach", "clearance"], "metrics": {
        "min_clearance_mm": 3.5, "collisions": [{"a": 1}], "max_seam_deviation_mm": "nan"}}
    r = results.row(2, "abc", {"weld.spot_mm": [1.0, 2.0, 3.0], "x.y": 4}, {"report": rep})
    assert r == {"case": 2, "id": "abc", "weld.spot_mm[0]": 1.0, "weld.spot_mm[1]": 2.0,
                 "weld.spot_mm[2]": 3.0, "x.y": 4, "passed": False,
                 "failed_checks": "reach;clearance", "error": "", "min_clearance_mm": 3.5,
                 "collisions": [{"a": 1}], "max_seam_deviation_mm": "nan"}
    e = results.row(0, "d", {}, {"error": "timeout: x"})
    assert e["error"] == "timeout: x" and e["passed"] == ""
    s = results.summarize([r, e, {**r, "passed": True, "failed_checks": ""}], ["x.y"])
    assert (s["passed"], s["failed"], s["errors"]) == (1, 1, 1)
    assert s["failing_checks"] == {"reach": 1, "clearance": 1}
    assert s["wilson95"] == results.wilson(1, 3)


FAST = """[sweep]
scene = "zhang2012_seam2"
kind = "monte_carlo"
cases = 1
[set]
"seam.arcs" = [1]
"weld.speed_mm_s" = 60.0
"""


def test_a_case_that_hangs_or_is_refused_becomes_an_error_row(tmp_path):
    c = cases.resolve(spec.read(_sweep(tmp_path, FAST)))[0]
    r = worker.run_case(c.id, c.text, 0.05)
    assert r["hung"] and r["error"].startswith("timeout") and "report" not in r
    bad = c.text.replace("speed_mm_s = 60.0", "speed_mm_s = -1.0")
    r = worker.run_case("x", bad, 60.0)
    assert r["error"].startswith("input error:") and "speed_mm_s" in r["error"]


def test_failing_scene_hint_names_the_search_command():
    assert hint("scenes/x.toml", "zhang2012") == \
        "  hint: search a placement for it: dualweld sweep --search scenes/x.toml --out search_x"
    assert hint("y.toml", "my2019_positioner") is None


def _report(passed: bool, clearance: float) -> dict:
    return {"report": {"passed": passed, "failed_checks": [] if passed else ["reach"],
                       "metrics": {"min_clearance_mm": clearance}}}


def test_results_csv_grows_in_case_order_as_cases_arrive(tmp_path):
    """results.csv after each case: the rows done so far in case order, so the file at the
    end is the same bytes whatever order the cases arrived in; nothing left beside it."""
    cs = cases.resolve(spec.read(_sweep(tmp_path, MC)))
    res = {c.id: _report(i % 2 == 0, 10.0 + i) for i, c in enumerate(cs)}
    full = tmp_path / "full.csv"
    results.write_csv(full, [results.row(c.index, c.id, c.values, res[c.id]) for c in cs])
    out = tmp_path / "results.csv"
    w = results.CsvWriter(out, cs)
    done: dict[str, dict] = {}
    for k in (3, 0, 4, 1, 2):
        done[cs[k].id] = res[cs[k].id]
        w.next_t = -math.inf   # as when the cases are seconds apart
        w.update(done)
        lines = out.read_text(encoding="utf-8").splitlines()
        assert [int(ln.split(",")[0]) for ln in lines[1:]] == sorted(
            i for i in range(5) if cs[i].id in done)
    assert out.read_bytes() == full.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full.csv", "results.csv", "sw.toml"]


def test_resumed_sweep_counts_the_failures_already_on_disk(tmp_path, capsys):
    """Every case cached (2 of 5 failed, one of them an error): the resume says so, and the
    progress line counts them, before and after more cases arrive."""
    from dualweld_sim.sweep import engine, run

    cs = cases.resolve(spec.read(_sweep(tmp_path, MC)))
    out = tmp_path / "out"
    for i, c in enumerate(cs):
        run.store(out, c.id, {"error": "boom"} if i == 4 else _report(i != 1, 9.0))
    seen = []
    done = run.run_cases(None, out, cs, 60.0, on_done=lambda d: seen.append(len(d)))
    assert len(done) == 5 and seen == [5]
    err = capsys.readouterr().err
    assert f"sweep: 5 cases already done in {out / 'cases'} (2 failed)" in err
    p = engine.Progress(7, cached=5, cached_failed=2)
    assert p.line().startswith("sweep: 5/7 done, 2 failed, 2 remaining")
    p.add(True)
    assert p.line().startswith("sweep: 6/7 done, 3 failed, 1 remaining")


def test_scene_check_of_a_placement_that_cannot_plan_suggests_the_search(tmp_path, capsys):
    """Seam 3 with seam 2's placement (docs/zhang2012.md: no continuous r2 branch at 10.9 s
    of arc 1) is valid but warned, with the search command; seam 2 itself is not warned."""
    from dualweld_sim.cli import main

    src = (resources.scenes_dir() / "zhang2012_seam2.toml")
    shutil.copy(src.parent / "zhang2012_calibration.csv", tmp_path)
    p = tmp_path / "seam3_at_seam2.toml"
    text = src.read_text(encoding="utf-8")
    p.write_text(text.replace("mitre = 2", "mitre = 3").replace(
        "T2_in_u_rpy_deg = [-90.0, 0.0, 45.0]", "T2_in_u_rpy_deg = [-90.0, 0.0, 75.0]"),
        encoding="utf-8")
    assert main(["scene", "check", str(p)]) == 0
    cap = capsys.readouterr()
    assert ": valid, 1 warning(s)\n" in cap.out
    assert "placement cannot plan: planning stops at 10.90 s of welding (weld_arc1, " \
           "branch_jump)" in cap.out
    assert hint(str(p), "zhang2012") + "\n" in cap.out
    assert main(["scene", "check", str(src), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert "placement_problem" not in d and d["warnings"] == []


# ----------------------------------------------------------------------------- the search's driver
from dualweld_sim.cells.zhang2012.placement import Candidate, SearchOptions  # noqa: E402


class _Box:
    """A stand-in for placement.Search: the same sampling box and moves, no cell."""

    def __init__(self):
        from dualweld_sim.cells.zhang2012 import placement

        self.args = SearchOptions(guided=False, flip=False)
        self.lo, self.hi = np.array([0.5, 0.1, -0.7]), np.array([1.7, 1.5, 0.5])
        self.closed = False
        self._p = placement

    def random(self, rng):
        return self._p.Search.random(self, rng)

    def near(self, c, rng, scale):
        return self._p.Search.near(self, c, rng, scale)


def _fake_score(text, opts_json, cell, cand):
    """Score = the spot's x (m); 'passes' beyond 1.5 m."""
    return {"score": cand[0], "stage": "planned", "passes_planned": cand[0] > 1.5}


@pytest.mark.parametrize("optimizer", ["random", "tpe"])
def test_search_driver_is_deterministic_and_stops(optimizer, monkeypatch):
    """Two batches in flight on 1 or 2 threads ask the same candidates; stop() ends the search
    after the batch that made it true, with nothing of the batch still in flight kept."""
    from distributed import Client, LocalCluster

    from dualweld_sim.sweep import search as S

    monkeypatch.setattr(S, "score", _fake_score)
    fn = S.tpe if optimizer == "tpe" else S.random_refine
    runs = []
    for threads in (1, 2):
        with LocalCluster(n_workers=1, threads_per_worker=threads, processes=False,
                          dashboard_address=":0") as lc, Client(lc) as c:
            ev = S._Evaluator(c, "", SearchOptions(), "zhang2012", 24)
            fn(ev, _Box(), 3, 4, [(1.0, 0.5, 0.0, 0.1, 0.2, 0.0, 0, 0.0, 0.0)])
            runs.append(list(ev.cands))
            ev2 = S._Evaluator(c, "", SearchOptions(), "zhang2012", 24,
                               stop=lambda: any(r["passes_planned"] for r in ev2.res))
            fn(ev2, _Box(), 3, 4)
            runs.append(list(ev2.cands))
    assert runs[0] == runs[2] and runs[1] == runs[3] and len(runs[0]) == 24
    assert runs[0][0] == (1.0, 0.5, 0.0, 0.1, 0.2, 0.0, 0, 0.0, 0.0)   # the scene's first
    # the stopped search: the batches up to the first with a pass, none after
    n = len(ev2.cands)
    assert 4 <= n < 24 and n % 4 == 0 and not ev2.pending
    assert any(r["passes_planned"] for r in ev2.res[n - 4:]) and \
        not any(r["passes_planned"] for r in ev2.res[:n - 4])
