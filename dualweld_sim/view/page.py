"""``pass.html``: one self-contained page showing the pass in 3-D (three.js, inlined).

The page holds three.js (vendored, ``assets/three.bundle.min.js``, MIT, see
``assets/three.LICENSE``), the viewer (``assets/viewer.js``) and the pass as JSON with its
numeric arrays base64-encoded (float32 / uint32 / uint8, little-endian). It fetches nothing
and needs no server: open it from disk.

Frames are the plan samples (at most ``MAX_FRAMES``, evenly thinned beyond that) with the
simulated qpos; failing spans and the red seam samples are found at every plan sample.
"""
from __future__ import annotations

import base64
import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .model_export import export_model
from .timeline import check_series, fail_spans, seam_sample_failures

#: most frames stored (each is nq float32 plus one float32 per sampled check)
MAX_FRAMES = 8000
#: the fixed camera the MP4 uses (render.video.VideoSettings.camera)
VIDEO_CAMERA = "weld_cam"
#: bead radius drawn (m), as the MP4's (render.video.VideoSettings.bead_radius)
BEAD_RADIUS = 0.004
_DTYPES = {np.dtype(np.float32): "f32", np.dtype(np.uint32): "u32", np.dtype(np.uint8): "u8",
           np.dtype(np.int32): "i32"}


def _asset(name: str) -> str:
    return resources.files(__package__).joinpath("assets", name).read_text(encoding="utf-8")


def _pack(a: np.ndarray) -> dict[str, Any]:
    """An array as the page reads it: dtype tag, shape and base64 of its little-endian bytes."""
    a = np.ascontiguousarray(a)
    a = a.astype(a.dtype.newbyteorder("<"), copy=False)
    return {"dtype": _DTYPES[a.dtype], "shape": list(a.shape),
            "b64": base64.b64encode(a.tobytes()).decode("ascii")}


def view_data(rec: Any) -> dict[str, Any]:
    """Everything the page shows of a run (``outputs.RunRecord``), JSON-ready with packed
    arrays: model, frames, seam and bead, segments, robots, checks (final verdicts from the
    report, failing spans and per-frame values from :func:`timeline.check_series`)."""
    plan, pd, model = rec.plan, rec.pd, rec.model
    desc, arrays = export_model(model)
    n = len(plan.t)
    stride = max(1, math.ceil(n / MAX_FRAMES))
    rows = np.r_[np.arange(0, n, stride), n - 1] if (n - 1) % stride else np.arange(0, n, stride)
    named = {c["name"] for c in rec.report["checks"]}   # only what the report checks is red
    series = [s for s in check_series(pd, rec.scene.limits,
                                      rec.report["metrics"].get("collisions", []))
              if s.name in named]
    by_name = {s.name: (k, s) for k, s in enumerate(series)}
    checks = []
    for c in rec.report["checks"]:
        item = {"name": c["name"], "passed": bool(c["passed"]), "value": c["value"],
                "limit": c["limit"], "unit": c["unit"], "worst_time_s": c["worst_time_s"],
                "detail": c["detail"], "spans": [], "lower_bound": False}
        if c["name"] in by_name:
            k, s = by_name[c["name"]]
            item.update(series=str(k), lower_bound=s.lower_bound, limit=s.limit,
                        spans=fail_spans(plan.t, s.fails))
            arrays[f"check_{k}"] = s.values[rows].astype(np.float32)
        elif not c["passed"] and c["worst_time_s"] is not None:
            # a check with no per-sample values (e.g. reach where planning stopped): its worst
            # time is a span of its own, to jump to
            item["spans"] = [(float(c["worst_time_s"]), float(c["worst_time_s"]))]
        checks.append(item)
    m = len(plan.seam_p)
    w = plan.weld_index
    laid = np.maximum.accumulate(np.where(w >= 0, w + 1, 0))
    link = np.zeros(max(m - 1, 0), dtype=np.uint8)   # seam samples k, k+1 welded one after the other
    consecutive = (w[:-1] >= 0) & (w[1:] == w[:-1] + 1)
    link[w[:-1][consecutive]] = 1
    arrays.update(
        t=plan.t[rows].astype(np.float32), qpos=rec.qpos_sim[rows].astype(np.float32),
        arc=(w[rows] >= 0).astype(np.uint8), laid=laid[rows].astype(np.uint32),
        seam_p=plan.seam_p.astype(np.float32), seam_n=plan.seam_n.astype(np.float32),
        seam_t=plan.seam_t.astype(np.float32), bead_link=link,
        seam_fail=seam_sample_failures(w, series, m))
    roles = getattr(rec.joints, "roles", {}) or {}
    passes = _passes(plan, arrays)
    return {
        "scene": rec.scene.name, "passed": bool(rec.report["passed"]),
        "failed_checks": list(rec.report["failed_checks"]), "model": desc,
        "frames": {"count": int(len(rows)), "stride": stride},
        "seam": {"count": m, "site": "work_frame", "bead_radius": BEAD_RADIUS,
                 "lift": BEAD_RADIUS * 1.5},
        "segments": [{"name": s.name, "t0": s.t0, "t1": s.t1, "welding": s.welding,
                      **({"pass": s.pass_name} if passes else {})} for s in plan.segments],
        **({"passes": passes} if passes else {}),
        "robots": [{"name": r, "role": roles.get(r, "")} for r in rec.joints.robots()],
        "video_camera": VIDEO_CAMERA, "checks": checks,
        "arrays": {k: _pack(v) for k, v in arrays.items()},
    }


def _passes(plan, arrays: dict) -> list[dict]:
    """A multi-pass plan's passes for the page (name, bead colour RGB), with the pass of each
    seam sample in ``arrays["seam_pass"]``; none (and no array) for one pass."""
    if plan.passes is None:
        return []
    from ..planning.passes import pass_rgba

    arrays["seam_pass"] = np.asarray(plan.passes.pass_of, dtype=np.uint8)
    return [{"name": n, "rgb": list(pass_rgba(k)[:3])} for k, n in enumerate(plan.passes.names)]


def render_page(data: dict[str, Any]) -> str:
    """The HTML text of the page for ``view_data``'s dict."""
    payload = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    title = data["scene"].replace("&", "&amp;").replace("<", "&lt;")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data: blob:">
<link rel="icon" href="data:,">
<title>{title}: the pass in 3-D</title>
<style>{_asset("viewer.css")}</style></head>
<body>
<canvas id="dw-canvas"></canvas>
<div id="dw-col"><div id="dw-hud" class="panel"><div><span id="dw-title"></span> <span id="dw-verdict"></span></div>
<div><span id="dw-time"></span> <span id="dw-seg"></span><span id="dw-arc" class="arc"></span></div>
<table id="dw-checks"><tr class="na"><td></td><td>check (dot: now)</td><td>now / limit</td><td>pass</td></tr></table><div id="dw-picked">click a part to name it</div></div>
<div id="dw-side" class="panel"><h4>camera</h4><div id="dw-cams"></div>
<h4>failing samples (jump)</h4><div id="dw-jumps"></div></div></div>
<div id="dw-bar"><button id="dw-play">&#9654; play</button>
<input id="dw-slider" type="range" min="0" value="0">
<label>speed <select id="dw-speed"><option value="0.25">0.25x</option><option value="0.5">0.5x</option>
<option value="1" selected>1x</option><option value="2">2x</option><option value="4">4x</option>
<option value="8">8x</option></select></label></div>
<script id="dw-data" type="application/json">{payload}</script>
<!-- three.js r187 (MIT licence: Copyright 2010-2026 three.js authors), bundled by esbuild -->
<script>{_asset("three.bundle.min.js")}</script>
<script>{_asset("viewer.js")}</script>
</body></html>
"""


def _clean(obj: Any) -> Any:
    """JSON-safe: non-finite floats (e.g. a NaN metric of a failed check) become None."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def write_pass_html(path: Path, rec: Any) -> int:
    """Write the page of run ``rec`` (``outputs.RunRecord``) to ``path``; returns its size in
    bytes."""
    text = render_page(_clean(view_data(rec)))
    path.write_text(text, encoding="utf-8")
    return len(text.encode("utf-8"))


def read_view_data(path: Path) -> dict[str, Any]:
    """The data a written page holds, its arrays decoded to numpy (for tests and tools)."""
    text = Path(path).read_text(encoding="utf-8")
    start = text.index('<script id="dw-data" type="application/json">') + 45
    data = json.loads(text[start:text.index("</script>", start)].replace("<\\/", "</"))
    inv = {v: k for k, v in _DTYPES.items()}
    data["arrays"] = {k: np.frombuffer(base64.b64decode(a["b64"]), dtype=inv[a["dtype"]]
                                       .newbyteorder("<")).reshape(a["shape"])
                      for k, a in data["arrays"].items()}
    return data
