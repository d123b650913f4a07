"""Offscreen MP4 rendering of a welding pass: robot motion, the growing bead and a status overlay.

Rendering uses MuJoCo's offscreen OpenGL renderer. On a headless machine the GL backend must be
chosen *before* ``mujoco`` is first imported, e.g. ``MUJOCO_GL=egl`` (Mesa/EGL works on the CPU).

Units: lengths in metres, times in seconds, angles in degrees (free-camera azimuth/elevation).
"""
from __future__ import annotations

import contextlib
import importlib.util
import logging
import math
import os
import pathlib
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

import mujoco
import numpy as np

from ..errors import InputError
from ..report.atomic import replace_new_file
from .pass_inputs import BeadPath, Frames, Overlay

logger = logging.getLogger(__name__)

ProgressFn = Callable[[int, int], None]

#: Text colours (RGB) of the overlay: status ok, status failing, no status given.
OK_RGB = (110, 235, 110)
FAIL_RGB = (255, 95, 95)
NEUTRAL_RGB = (240, 240, 240)


@dataclass(frozen=True)
class VideoSettings:
    """How a pass is rendered and encoded.

    Attributes:
        width, height: frame size in pixels; both must be even (H.264 with yuv420p).
        fps: playback rate of the MP4 (frames/s). Frame ``i`` is shown at ``i / fps`` s.
        camera: name of a camera in the model; ``None`` uses a free camera aimed at ``lookat``.
        shadows, reflections: MuJoCo render flags. Off by default: at 960x540 on 2 CPU cores
            (Mesa llvmpipe) the cell renders at ~25 frames/s without them, ~4 with them.
        The default look, 960x540 at 30 frames/s without shadows or reflections, is what fits a
        pass of about a minute into 2 minutes of rendering and encoding on 2 CPU cores (Mesa's
        llvmpipe renders, x264 encodes, on the same cores); 1280x720 measured 11 frames/s
        there (180 s for the 66 s seam 2 of the time). Scenes may ask for more ([output]).
        bead_radius: radius of the rendered bead capsules (m).
        bead_rgba: bead colour, RGBA in [0, 1].
        lookat: free-camera target point in world coordinates (m); ``None`` -> model centre.
        distance: free-camera distance from ``lookat`` (m); ``None`` -> 1.5 x model extent.
        azimuth, elevation: free-camera angles (deg).
        quality: imageio/ffmpeg quality, 1 (worst) .. 10 (best), mapped to x264 CRF
            int(51 (1 - quality / 10)): 5.5 is CRF 22.
        preset: x264 speed preset ("ultrafast" .. "veryslow"). The default pair, superfast at
            CRF 22, measured on seam 2's rendered frames 36.0 dB PSNR (against the RGB frames)
            at 6.4 kB/frame and 6.2 ms/frame of x264 time; veryfast at CRF 20 35.6 dB, 3.8 kB,
            8.6 ms; veryfast at CRF 15 36.7 dB, 8.5 kB, 12.6 ms; ultrafast at CRF 22 36.0 dB,
            21 kB, 4.4 ms (yuv420p's halved chroma caps the PSNR near 37 dB). The encoder shares
            the two CPU cores with the renderer: render + encode ran at 0.85x the bare renderer
            with superfast CRF 22 and 0.815x with veryfast CRF 20.
        encoder_threads: x264 threads; 0 lets x264 choose (1.5 per core). One thread keeps up
            with a CPU renderer (6.2 ms of a ~45 ms frame here) and leaves llvmpipe the other
            core: render + encode measured 0.83x of the bare renderer against 0.80x (veryfast
            at CRF 20, x264's own thread count).
        max_geom: capacity of the scene's geom buffer (model geoms + bead capsules). If the bead
            would not fit, it is decimated (a warning is logged), never truncated to a crash.
        font_scale: overlay text height as a fraction of the frame height.
    """

    width: int = 960
    height: int = 540
    fps: int = 30
    camera: str | None = "weld_cam"
    shadows: bool = False
    reflections: bool = False
    bead_radius: float = 0.004
    bead_rgba: tuple[float, float, float, float] = (1.0, 0.55, 0.1, 1.0)
    lookat: tuple[float, float, float] | None = None
    distance: float | None = None
    azimuth: float = 135.0
    elevation: float = -25.0
    quality: float = 5.5
    preset: str = "superfast"
    encoder_threads: int = 1
    max_geom: int = 10000
    font_scale: float = 1.0 / 36.0


@dataclass(frozen=True)
class RenderStats:
    """Outcome of :func:`render_pass`.

    Attributes:
        frames: number of frames written.
        seconds: wall-clock time of the whole render, including encoding (s).
        fps: render throughput, ``frames / seconds`` (frames per wall-clock second); the video's
            playback rate is ``VideoSettings.fps``.
    """

    frames: int
    seconds: float
    fps: float


# --------------------------------------------------------------------------------------------
# validation helpers


def _check_settings(s: VideoSettings) -> None:
    if s.width <= 0 or s.height <= 0 or s.width % 2 or s.height % 2:
        raise InputError(f"video size must be positive and even (H.264/yuv420p), "
                         f"got {s.width}x{s.height}")
    if s.fps <= 0:
        raise InputError(f"video fps must be > 0, got {s.fps}")
    if not 1 <= s.quality <= 10:
        raise InputError(f"video quality must be in [1, 10], got {s.quality}")
    if not s.bead_radius > 0:
        raise InputError(f"bead_radius must be > 0 m, got {s.bead_radius}")
    if s.encoder_threads < 0:
        raise InputError(f"encoder_threads must be >= 0, got {s.encoder_threads}")
    if s.max_geom < 1:
        raise InputError(f"max_geom must be >= 1, got {s.max_geom}")


def _names(model: mujoco.MjModel, objtype: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, objtype, i) or f"#{i}" for i in range(count)]


def _resolve_camera(model: mujoco.MjModel, s: VideoSettings) -> int | mujoco.MjvCamera:
    """A fixed camera id for ``s.camera``, or a free ``MjvCamera`` when it is ``None``."""
    if s.camera is not None:
        cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, s.camera)
        if cam_id < 0:
            avail = _names(model, mujoco.mjtObj.mjOBJ_CAMERA, model.ncam)
            raise InputError(f"camera {s.camera!r} is not in the model; cameras: {avail or 'none'}"
                             " (use camera=None for a free camera)")
        return cam_id
    cam = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, cam)
    if s.lookat is not None:
        cam.lookat[:] = np.asarray(s.lookat, dtype=float)
    if s.distance is not None:
        cam.distance = float(s.distance)
    cam.azimuth = float(s.azimuth)
    cam.elevation = float(s.elevation)
    return cam


def _ensure_offscreen_buffer(model: mujoco.MjModel, width: int, height: int) -> None:
    """Grow ``model.vis.global_.offwidth/offheight`` (pixels) to fit the frame, in place."""
    g = model.vis.global_
    if g.offwidth < width or g.offheight < height:
        logger.info("enlarging the model's offscreen buffer from %dx%d to %dx%d",
                    g.offwidth, g.offheight, max(g.offwidth, width), max(g.offheight, height))
        g.offwidth = max(g.offwidth, width)
        g.offheight = max(g.offheight, height)


# --------------------------------------------------------------------------------------------
# bead geometry


def _simplify_polyline(points: np.ndarray, tol: float) -> np.ndarray:
    """Indices of ``points`` (K, 3) kept by a greedy collinearity simplification.

    Every dropped point lies within ``tol`` (m) of the chord between the kept points around it,
    so the prefix polyline of any laid count is drawn to within ``tol`` with far fewer capsules
    (straight seams collapse to one segment). The first and last points are always kept.
    """
    k = len(points)
    if k <= 2:
        return np.arange(k)
    keep = [0]
    anchor = 0
    j = 2
    while j < k:
        a, b = points[anchor], points[j]
        ab = b - a
        L2 = float(ab @ ab)
        mid = points[anchor + 1:j]
        if L2 < 1e-24:
            dev = np.linalg.norm(mid - a, axis=1)
        else:
            tpar = np.clip((mid - a) @ ab / L2, 0.0, 1.0)
            dev = np.linalg.norm(mid - (a + tpar[:, None] * ab), axis=1)
        if dev.size and float(dev.max()) > tol:
            anchor = j - 1
            keep.append(anchor)
        j += 1
    keep.append(k - 1)
    return np.asarray(keep)


#: bead segments at most this many pixels across are drawn as lines (see _Bead.add_to_scene)
LINE_BELOW_PX = 6.0


class _Bead:
    """The bead polyline in a site frame, and the geoms drawing it for a given laid count."""

    def __init__(self, model: mujoco.MjModel, site: str, points: np.ndarray,
                 counts: np.ndarray, radius: float, rgba: Sequence[float],
                 normals: np.ndarray | None = None):
        self.site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        if self.site_id < 0:
            avail = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
            raise InputError(f"bead site {site!r} is not in the model; sites: {avail or 'none'}")
        self.points = points
        # the bead's crest (points lifted by the radius along the surface normal) or None
        self.crest = None if normals is None else points + radius * normals
        self.counts = counts
        self.radius = float(radius)
        self.rgba = np.asarray(rgba, dtype=np.float32)
        self.simplify(0.1 * radius)
        self._warned = False
        self._zero3 = np.zeros(3)
        self._eye9 = np.eye(3).ravel()

    def simplify(self, tol: float) -> None:
        """Draw the bead to within ``tol`` (m) of its points, clamped to [0.1, 1] x radius."""
        self.tol = min(max(float(tol), 0.1 * self.radius), self.radius)
        self.keep = _simplify_polyline(self.points, tol=self.tol)

    def world_points(self, data: mujoco.MjData) -> np.ndarray:
        """All bead points (K, 3) in world coordinates (m) for the site's current pose."""
        rot = data.site_xmat[self.site_id].reshape(3, 3)
        return self.points @ rot.T + data.site_xpos[self.site_id]

    def local_polyline(self, count: float, of: np.ndarray | None = None) -> np.ndarray:
        """Laid bead points (M, 3) in the site frame for a laid count (may be fractional);
        ``of`` (K, 3) takes the same samples of another per-point array (the crest)."""
        arr = self.points if of is None else of
        k = len(arr)
        c = min(max(float(count), 0.0), float(k))
        n = int(math.floor(c))
        if n == 0:
            return arr[:0]
        m = int(np.searchsorted(self.keep, n - 1))  # kept indices strictly before the tip
        pts = [arr[self.keep[:m]], arr[n - 1:n]]
        frac = c - n
        if frac > 1e-9 and n < k:
            pts.append((arr[n - 1] + frac * (arr[n] - arr[n - 1]))[None])
        return np.concatenate(pts, axis=0)

    def add_to_scene(self, data: mujoco.MjData, scene: mujoco.MjvScene, frame: int,
                     height: int) -> int:
        """Append the bead for ``frame`` to ``scene`` (updated for this frame's camera, drawn
        ``height`` pixels high); returns how many geoms were added.

        A segment whose tube would be at most LINE_BELOW_PX pixels across is drawn as a GL
        line of the tube's projected width along the bead's crest (lifted by the radius along
        the surface normal, out of a groove; toward the camera without normals); a capsule
        of that size shows no shading and costs ~40x more to draw on the CPU. Nearer
        segments are capsules."""
        world, crest = self.laid_world(data, frame)
        if len(world) == 0:
            return 0
        free = scene.maxgeom - scene.ngeom
        if free <= 0:
            self._warn(f"scene geom buffer full ({scene.maxgeom}); bead not drawn")
            return 0
        if len(world) - 1 > free:
            idx = np.unique(np.round(np.linspace(0, len(world) - 1, free + 1)).astype(int))
            world = world[idx]
            crest = None if crest is None else crest[idx]
            self._warn(f"bead decimated to {len(world) - 1} capsules to fit the scene geom buffer "
                       f"({scene.maxgeom}); raise VideoSettings.max_geom for full detail")
        lone = len(world) == 1
        if lone:
            world = np.repeat(world, 2, axis=0)  # a zero-length capsule: a sphere
            crest = None
        across, lifted = self._on_screen(scene.camera[0], world, crest, height)
        return self._add_geoms(scene, world, lifted, across, lines=not lone)

    def laid_world(self, data: mujoco.MjData,
                   frame: int) -> tuple[np.ndarray, np.ndarray | None]:
        """The bead laid at ``frame`` in world coordinates (m) for the site's current pose:
        its points (M, 3) and its crest (M, 3), None without normals; M = 0 if none is laid."""
        rot = data.site_xmat[self.site_id].reshape(3, 3)
        origin = data.site_xpos[self.site_id]
        world = self.local_polyline(self.counts[frame]) @ rot.T + origin
        crest = None if self.crest is None or len(world) == 0 else \
            self.local_polyline(self.counts[frame], self.crest) @ rot.T + origin
        return world, crest

    def _on_screen(self, cam: mujoco.MjvGLCamera, world: np.ndarray, crest: np.ndarray | None,
                   height: int) -> tuple[np.ndarray, np.ndarray]:
        """For bead points ``world`` (M, 3, m) seen by ``cam`` in a frame ``height`` pixels
        high: each segment's tube width (M - 1,) in pixels, and the points (M, 3, m) a line is
        drawn through: the crest, or without one the points lifted by the radius toward the
        camera."""
        to_cam = np.asarray(cam.pos, dtype=float) - world
        dist = np.linalg.norm(to_cam, axis=1)
        if cam.orthographic:
            px = np.full(len(world), (cam.frustum_top - cam.frustum_bottom) / height)
        else:
            px = 2.0 * dist * cam.frustum_top / cam.frustum_near / height  # m per pixel
        across = 2.0 * self.radius / np.maximum(px[:-1], px[1:])  # tube width, pixels
        lifted = crest if crest is not None else \
            world + self.radius * to_cam / np.maximum(dist, 1e-9)[:, None]
        return across, lifted

    def _add_geoms(self, scene: mujoco.MjvScene, world: np.ndarray, lifted: np.ndarray,
                   across: np.ndarray, lines: bool) -> int:
        """Append one geom per segment of ``world`` (M, 3, m) to ``scene``: a line through
        ``lifted`` of the tube's width where ``across`` (pixels) is at most LINE_BELOW_PX and
        ``lines`` allows it, else a capsule of the bead radius. Returns M - 1."""
        geoms = scene.geoms
        base = scene.ngeom
        cap, line = mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_LINE
        nadd = len(world) - 1
        for j in range(nadd):
            g = geoms[base + j]
            if across[j] <= LINE_BELOW_PX and lines:
                mujoco.mjv_initGeom(g, line, self._zero3, self._zero3, self._eye9, self.rgba)
                mujoco.mjv_connector(g, line, float(across[j]), lifted[j], lifted[j + 1])
            else:
                mujoco.mjv_initGeom(g, cap, self._zero3, self._zero3, self._eye9, self.rgba)
                mujoco.mjv_connector(g, cap, self.radius, world[j], world[j + 1])
        scene.ngeom = base + nadd
        return nadd

    def _warn(self, msg: str) -> None:
        if not self._warned:
            logger.warning(msg)
            self._warned = True


# --------------------------------------------------------------------------------------------
# overlay text


def _load_font(size_px: int):
    """A scalable, readable font of ``size_px`` pixels (DejaVu Sans Mono from matplotlib if
    available, else Pillow's default font)."""
    from PIL import ImageFont

    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.submodule_search_locations:
        for loc in spec.submodule_search_locations:
            p = pathlib.Path(loc) / "mpl-data" / "fonts" / "ttf" / "DejaVuSansMono.ttf"
            if p.is_file():
                with contextlib.suppress(OSError):
                    return ImageFont.truetype(str(p), size_px)
    try:
        return ImageFont.load_default(size=size_px)
    except (TypeError, OSError):  # old Pillow or no FreeType: fixed bitmap font
        return ImageFont.load_default()


class _Overlay:
    """Draws text lines on a frame in a semi-transparent dark box at the top left."""

    def __init__(self, height: int, scale: float, alpha: float = 0.6):
        self.size = max(10, int(round(height * scale)))
        self.font = _load_font(self.size)
        self.line_h = int(round(self.size * 1.25))
        self.pad = max(3, self.size // 2)
        self.margin = max(2, self.size // 2)
        self.stripe = max(2, self.size // 4)
        self.alpha = float(alpha)

    def draw(self, frame: np.ndarray, lines: list[str], ok: bool | None) -> None:
        """Draw ``lines`` onto ``frame`` (H, W, 3) uint8 in place; ``ok`` picks the colour."""
        from PIL import Image, ImageDraw

        if not lines and ok is None:
            return
        colour = NEUTRAL_RGB if ok is None else (OK_RGB if ok else FAIL_RGB)
        widths = [self.font.getbbox(t)[2] if t else 0 for t in lines]
        text_w = max(widths, default=0)
        box_w = self.stripe + 2 * self.pad + max(text_w, self.size)
        box_h = 2 * self.pad + max(len(lines), 1) * self.line_h
        h, w = frame.shape[:2]
        x0, y0 = self.margin, self.margin
        x1, y1 = min(w, x0 + box_w), min(h, y0 + box_h)
        if x1 <= x0 or y1 <= y0:
            return
        region = frame[y0:y1, x0:x1]
        region[:] = (region.astype(np.float32) * (1.0 - self.alpha)).astype(np.uint8)
        region[:, :self.stripe] = colour
        img = Image.fromarray(np.ascontiguousarray(region))
        draw = ImageDraw.Draw(img)
        tx = self.stripe + self.pad
        for i, text in enumerate(lines):
            draw.text((tx, self.pad + i * self.line_h), text, font=self.font, fill=colour)
        region[:] = np.asarray(img)

    def draw_labels(self, frame: np.ndarray, labels: list[tuple[str, float, float]]) -> None:
        """Draw each (text, x, y) centred on pixel (x, y) of ``frame`` in place, in a dark
        box; labels off the frame or at NaN are skipped."""
        from PIL import Image, ImageDraw

        h, w = frame.shape[:2]
        for text, x, y in labels:
            if not (np.isfinite(x) and np.isfinite(y)):
                continue
            tw = self.font.getbbox(text)[2]
            x0, y0 = int(x - tw / 2 - self.pad), int(y - self.line_h / 2 - self.pad / 2)
            x1, y1 = x0 + tw + 2 * self.pad, y0 + self.line_h + self.pad
            if x0 < 0 or y0 < 0 or x1 > w or y1 > h:
                continue
            region = frame[y0:y1, x0:x1]
            region[:] = (region.astype(np.float32) * (1.0 - self.alpha)).astype(np.uint8)
            img = Image.fromarray(np.ascontiguousarray(region))
            ImageDraw.Draw(img).text((self.pad, self.pad // 2), text, font=self.font,
                                     fill=NEUTRAL_RGB)
            region[:] = np.asarray(img)

    def draw_badge(self, frame: np.ndarray, text: str) -> None:
        """A filled badge with ``text`` at the top right of ``frame`` (in place)."""
        from PIL import Image, ImageDraw

        h, w = frame.shape[:2]
        tw = self.font.getbbox(text)[2]
        x1, y0 = w - self.margin, self.margin
        x0, y1 = max(0, x1 - tw - 2 * self.pad), min(h, y0 + self.line_h + self.pad)
        region = frame[y0:y1, x0:x1]
        region[:] = BADGE_RGB
        img = Image.fromarray(np.ascontiguousarray(region))
        ImageDraw.Draw(img).text((self.pad, self.pad // 2), text, font=self.font,
                                 fill=BADGE_TEXT_RGB)
        region[:] = np.asarray(img)


def project(cam: mujoco.MjvGLCamera, points: np.ndarray, width: int,
            height: int) -> np.ndarray:
    """Pixel coordinates (M, 2) (x right, y down, from the top left) of world points
    (M, 3, m) in a ``width`` x ``height`` frame of the scene camera ``cam`` (a mono frame is
    drawn from the average of ``renderer.scene.camera[0]`` and ``[1]``, the two eyes,
    ``mujoco.mjv_averageCamera``); NaN for points behind it."""
    pos = np.asarray(cam.pos, dtype=float)
    fwd = np.asarray(cam.forward, dtype=float)
    up = np.asarray(cam.up, dtype=float)
    right = np.cross(fwd, up)
    d = np.atleast_2d(np.asarray(points, dtype=float)) - pos
    z = d @ fwd
    x, y = d @ right, d @ up
    half_h = 0.5 * (cam.frustum_top - cam.frustum_bottom)
    half_w = half_h * width / height
    mid_y = 0.5 * (cam.frustum_top + cam.frustum_bottom)
    with np.errstate(divide="ignore", invalid="ignore"):
        if cam.orthographic:
            sx, sy = x, y
        else:
            sx, sy = x * cam.frustum_near / z, y * cam.frustum_near / z
        px = 0.5 * width * (1.0 + (sx - cam.frustum_center) / half_w)
        py = 0.5 * height * (1.0 - (sy - mid_y) / half_h)
    out = np.stack([px, py], axis=1)
    out[z <= 0] = np.nan
    return out


#: the arc-on badge's colours (RGB): text on a filled box
BADGE_RGB = (255, 150, 40)
BADGE_TEXT_RGB = (20, 20, 20)


#: what the drawn bead may deviate from its points, in pixels of the frame: each capsule costs
#: ~0.2 ms to draw on the CPU (Mesa llvmpipe), so no finer than the picture shows
BEAD_TOLERANCE_PX = 0.5


def _pose(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> None:
    """Place the model at joint positions ``q`` (nq,): bodies, sites, cameras and lights in
    world coordinates (m). Kinematics only, no dynamics."""
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)    # subtree COMs, needed by mj_camlight
    mujoco.mj_camlight(model, data)  # camera/light poses: mj_kinematics leaves them stale


def _pixel_length(model: mujoco.MjModel, data: mujoco.MjData, renderer: mujoco.Renderer,
                  camera: int | mujoco.MjvCamera, qpos: np.ndarray, bead: _Bead,
                  samples: int = 16) -> float:
    """The world length (m) of one pixel at the bead point nearest the camera, smallest over
    ``samples`` frames spread over the pass."""
    best = math.inf
    for i in np.unique(np.linspace(0, len(qpos) - 1, samples).astype(int)):
        _pose(model, data, qpos[i])
        renderer.update_scene(data, camera=camera)
        cam = renderer.scene.camera[0]
        if cam.orthographic:
            px = (cam.frustum_top - cam.frustum_bottom) / renderer.height
        else:
            dist = float(np.linalg.norm(bead.world_points(data) - cam.pos, axis=1).min())
            px = 2.0 * dist * cam.frustum_top / cam.frustum_near / renderer.height
        best = min(best, px)
    return best


# --------------------------------------------------------------------------------------------
# the pass


def make_renderer(model: mujoco.MjModel,
                  settings: VideoSettings = VideoSettings()) -> mujoco.Renderer:
    """An offscreen renderer of ``model`` at the settings' frame size (the model's offscreen
    buffer is enlarged in place if needed); the caller closes it."""
    _check_settings(settings)
    _ensure_offscreen_buffer(model, settings.width, settings.height)
    try:
        return mujoco.Renderer(model, settings.height, settings.width,
                               max_geom=settings.max_geom)
    except Exception as exc:
        raise RuntimeError(
            f"could not create the MuJoCo offscreen renderer ({exc}); on a headless machine set "
            f"MUJOCO_GL=egl (current: {os.environ.get('MUJOCO_GL', 'unset')}) before importing "
            "mujoco") from exc


def _check_pass(model: mujoco.MjModel, frames: Frames,
                bead: BeadPath | Sequence[BeadPath] | None,
                overlay: Overlay | None, settings: VideoSettings) -> None:
    """Check the settings and each input group against the model (nq) and the frame count
    (InputError); warn when the frames' median spacing (s) is not ``1 / settings.fps``."""
    _check_settings(settings)
    frames.checked(model)
    for b in _bead_list(bead):
        b.checked(len(frames))
    if overlay is not None:
        overlay.checked(len(frames))
    med = frames.median_spacing()
    if med > 0 and abs(med * settings.fps - 1.0) > 0.05:
        logger.warning("frame spacing %.4g s does not match 1/fps = %.4g s: the video plays "
                       "at %.3gx real time", med, 1.0 / settings.fps, 1.0 / (med * settings.fps))


def _bead_list(bead: BeadPath | Sequence[BeadPath] | None) -> list[BeadPath]:
    """``bead`` as a list of beads (none for None)."""
    if bead is None:
        return []
    return [bead] if isinstance(bead, BeadPath) else list(bead)


class _BeadGroup:
    """Several beads drawn together (the layers of a multi-pass weld), as one ``_Bead``."""

    def __init__(self, beads: list[_Bead]):
        self.beads = beads

    def simplify(self, tol: float) -> None:
        for b in self.beads:
            b.simplify(tol)

    def world_points(self, data: mujoco.MjData) -> np.ndarray:
        return np.concatenate([b.world_points(data) for b in self.beads])

    def add_to_scene(self, data: mujoco.MjData, scene: mujoco.MjvScene, frame: int,
                     height: int) -> int:
        return sum(b.add_to_scene(data, scene, frame, height) for b in self.beads)


def _bead_geometry(model: mujoco.MjModel, bead: BeadPath | Sequence[BeadPath] | None,
                   nframes: int, settings: VideoSettings) -> _Bead | _BeadGroup | None:
    """The drawable bead of ``bead`` (its points in its site's frame, m; tubes of
    ``settings.bead_radius`` m; several beads drawn as one group, each in its own ``rgba``), or
    None when there is no bead or it has no points. Raises InputError when the site is not in
    the model."""
    drawn = [_Bead(model, b.site, b.points, b.counts(nframes), settings.bead_radius,
                   b.rgba if b.rgba is not None else settings.bead_rgba, normals=b.normals)
             for b in _bead_list(bead) if len(b.points)]
    if not drawn:
        return None
    return drawn[0] if len(drawn) == 1 else _BeadGroup(drawn)


@contextlib.contextmanager
def _pass_renderer(model: mujoco.MjModel, settings: VideoSettings,
                   given: mujoco.Renderer | None) -> Iterator[mujoco.Renderer]:
    """The renderer of a pass: ``given``, left open, if it draws ``model`` at the settings'
    size (pixels; InputError otherwise); with ``given=None`` a new one, closed afterwards."""
    if given is None:
        renderer = make_renderer(model, settings)
        try:
            yield renderer
        finally:
            renderer.close()
        return
    if (given.model is not model or given.width != settings.width
            or given.height != settings.height):
        raise InputError(f"the renderer given draws {given.width}x{given.height} of another "
                         f"model or size; this pass needs {settings.width}x{settings.height} of "
                         "its own model")
    yield given


@contextlib.contextmanager
def _staged_file(path: pathlib.Path, suffix: str) -> Iterator[pathlib.Path]:
    """A new temporary file ``.<stem>.*<suffix>`` next to ``path`` for the block to write;
    moved onto ``path`` (os.replace) when the block succeeds, removed when it raises (Ctrl-C
    too), so ``path`` is never left half written and an existing one is kept on failure."""
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=suffix)
    os.close(fd)
    tmp = pathlib.Path(tmp_name)
    try:
        yield tmp
        replace_new_file(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def _mp4_writer(path: pathlib.Path, settings: VideoSettings) -> Iterator[Any]:
    """An imageio/ffmpeg writer of H.264 (yuv420p) to ``path`` at ``settings.fps`` frames/s
    with the settings' x264 quality, preset and threads; closed after the block (quietly when
    the block raised)."""
    import imageio.v2 as imageio  # imported lazily: heavy and only needed here

    writer = imageio.get_writer(
        path, format="FFMPEG", mode="I", fps=settings.fps, codec="libx264",
        quality=float(settings.quality), macro_block_size=2, pixelformat="yuv420p",
        ffmpeg_log_level="error",
        output_params=["-preset", settings.preset]
        + (["-threads", str(settings.encoder_threads)] if settings.encoder_threads else []))
    try:
        yield writer
    except BaseException:
        with contextlib.suppress(Exception):
            writer.close()
        raise
    writer.close()


class _FramePainter:
    """Draws the frames of a pass into one reused (H, W, 3) uint8 RGB image: the model posed
    at a qpos row, the bead laid so far (moved with its site), the overlay text."""

    def __init__(self, model: mujoco.MjModel, renderer: mujoco.Renderer,
                 camera: int | mujoco.MjvCamera, settings: VideoSettings, bead: _Bead | None,
                 overlay: Overlay | None):
        self.model, self.renderer, self.camera = model, renderer, camera
        self.settings, self.bead, self.overlay = settings, bead, overlay
        self.data = mujoco.MjData(model)
        self.text = None if overlay is None else _Overlay(settings.height, settings.font_scale)
        self.labels = [] if overlay is None else overlay.label_bodies(model)
        self.image = np.empty((settings.height, settings.width, 3), dtype=np.uint8)

    def fit_bead(self, qpos: np.ndarray) -> None:
        """Simplify the bead to BEAD_TOLERANCE_PX pixels where it comes nearest the camera
        over the pass (``qpos`` (F, nq)), converted to metres in its site frame."""
        if self.bead is not None:
            self.bead.simplify(BEAD_TOLERANCE_PX * _pixel_length(
                self.model, self.data, self.renderer, self.camera, qpos, self.bead))

    def update_scene(self, q: np.ndarray) -> None:
        """Pose the model at ``q`` (nq,) and rebuild the renderer's scene for the camera, with
        the settings' shadow and reflection flags."""
        _pose(self.model, self.data, q)
        self.renderer.update_scene(self.data, camera=self.camera)
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.settings.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.settings.reflections

    def paint(self, i: int, q: np.ndarray) -> np.ndarray:
        """Frame ``i`` at joints ``q`` (nq,): scene, the bead laid at frame ``i``, render,
        overlay. Returns the image, which the next call overwrites."""
        self.update_scene(q)
        if self.bead is not None:
            self.bead.add_to_scene(self.data, self.renderer.scene, i, self.settings.height)
        self.renderer.render(out=self.image)
        if self.text is not None:
            if self.labels:
                cams = self.renderer.scene.camera
                at = project(mujoco.mjv_averageCamera(cams[0], cams[1]),
                             self.data.xpos[[b for _, b in self.labels]],
                             self.settings.width, self.settings.height)
                self.text.draw_labels(self.image, [(t, float(x), float(y)) for (t, _), (x, y)
                                                   in zip(self.labels, at)])
            self.text.draw(self.image, *self.overlay.frame(i))
            badge = self.overlay.badge_of(i)
            if badge:
                self.text.draw_badge(self.image, badge)
        return self.image


def _encode(writer: Any, painter: _FramePainter, frames: Frames,
            progress: ProgressFn | None) -> None:
    """Paint every frame and append it to ``writer``; ``progress(done, F)`` after each."""
    n = len(frames)
    for i in range(n):
        writer.append_data(painter.paint(i, frames.qpos[i]))
        if progress is not None:
            progress(i + 1, n)


def _finish(nframes: int, out_path: pathlib.Path, t_start: float) -> RenderStats:
    """The stats of a pass begun at ``t_start`` (``time.perf_counter``, s), logged."""
    seconds = time.perf_counter() - t_start
    stats = RenderStats(frames=nframes, seconds=seconds, fps=nframes / seconds)
    logger.info("rendered %d frames to %s in %.1f s (%.1f frames/s)",
                nframes, out_path, seconds, stats.fps)
    return stats


def render_pass(model: mujoco.MjModel, frames: Frames, out_path: pathlib.Path | str, *,
                bead: BeadPath | Sequence[BeadPath] | None = None,
                overlay: Overlay | None = None,
                settings: VideoSettings = VideoSettings(), progress: ProgressFn | None = None,
                renderer: mujoco.Renderer | None = None) -> RenderStats:
    """Render a joint trajectory to an H.264 MP4, one video frame per row of ``frames.qpos``.

    Per frame: ``data.qpos = qpos[i]``, ``mj_kinematics`` + ``mj_comPos`` + ``mj_camlight``
    (cameras and lights are placed by ``mj_camlight``; no dynamics are computed), scene
    update, the bead laid so far (capsules, or lines where it is at most LINE_BELOW_PX
    pixels across, between the laid ``bead.points`` simplified to BEAD_TOLERANCE_PX, moved
    with ``bead.site``'s current pose), render, overlay text, encode. The MP4 is written to a
    temporary file next to ``out_path`` and moved onto it with ``os.replace`` only on
    success; on any error (or Ctrl-C) the temporary file is removed and an existing
    ``out_path`` is left untouched.

    Args:
        model: the MuJoCo model. Its offscreen buffer (``model.vis.global_.offwidth/offheight``)
            is enlarged in place if smaller than the frame.
        frames: the F frame times (s) and joint positions (F, model.nq); the video plays frame
            ``i`` at ``i / settings.fps`` (a warning is logged when the times are spaced
            otherwise).
        out_path: the ``.mp4`` to write; its directory is created if missing.
        bead: the seam polyline in a site frame and how much of it is laid per frame (F
            counts), or several (each in its own ``rgba``); ``None`` draws no bead.
        overlay: per-frame text lines and status (F entries each); ``None`` draws no text.
        settings: size, camera, flags, bead look and encoder settings.
        progress: called as ``progress(frames_done, frames_total)`` after every frame (see
            :func:`default_progress`).
        renderer: an open renderer of ``model`` at the settings' size (:func:`make_renderer`),
            left open, for rendering several passes without creating a GL context (~0.25 s)
            and compiling its shaders (~0.27 s on the first frame, Mesa llvmpipe) each time.
            ``None``: one is made for this pass and closed after it.

    Returns:
        RenderStats with the frame count, the wall-clock seconds and the throughput (frames/s).

    Raises:
        InputError: bad shapes, unknown camera or site, odd frame size, ...
        RuntimeError: the GL context could not be created (set ``MUJOCO_GL=egl`` before
            importing mujoco on a headless machine) or ffmpeg failed.
    """
    t_start = time.perf_counter()
    _check_pass(model, frames, bead, overlay, settings)
    drawn_bead = _bead_geometry(model, bead, len(frames), settings)
    camera = _resolve_camera(model, settings)
    out_path = pathlib.Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    _ensure_offscreen_buffer(model, settings.width, settings.height)
    with _pass_renderer(model, settings, renderer) as gl:
        painter = _FramePainter(model, gl, camera, settings, drawn_bead, overlay)
        with _staged_file(out_path, ".tmp.mp4") as tmp:
            painter.fit_bead(frames.qpos)
            with _mp4_writer(tmp, settings) as writer:
                _encode(writer, painter, frames, progress)
    return _finish(len(frames), out_path, t_start)


# --------------------------------------------------------------------------------------------
# progress and stills


def default_progress(total: int, *, label: str = "render",
                     stream=None) -> ProgressFn:
    """A ``progress(done, total)`` callback printing a progress bar to stderr.

    On a TTY the bar is redrawn in place (``\\r``, at most ~10 times a second, and at the end);
    otherwise one plain line is written every 10 %. ``total`` is the expected frame count (the
    callback's own ``total`` argument wins if given).
    """
    out = stream if stream is not None else sys.stderr
    tty = bool(getattr(out, "isatty", lambda: False)())
    t0 = time.perf_counter()
    state = {"last_draw": 0.0, "last_decile": -1}

    def _cb(done: int, total_now: int | None = None) -> None:
        n = max(int(total_now or total), 1)
        now = time.perf_counter()
        el = now - t0
        rate = done / el if el > 0 else 0.0
        eta = (n - done) / rate if rate > 0 else float("nan")
        frac = min(max(done / n, 0.0), 1.0)
        if tty:
            if done < n and now - state["last_draw"] < 0.1:
                return
            state["last_draw"] = now
            width = 30
            fill = int(round(frac * width))
            eta_s = f"{eta:5.0f}s" if math.isfinite(eta) else "    ?s"
            out.write(f"\r{label} [{'#' * fill}{'.' * (width - fill)}] {100 * frac:5.1f}% "
                      f"{done}/{n} {rate:5.1f} fps ETA {eta_s}")
            if done >= n:
                out.write("\n")
            out.flush()
        else:
            decile = int(frac * 10)
            if decile > state["last_decile"] or done >= n:
                if done >= n and state["last_decile"] >= 10:
                    return
                state["last_decile"] = 10 if done >= n else decile
                out.write(f"{label}: {100 * frac:.0f}% ({done}/{n} frames, {rate:.1f} frames/s, "
                          f"{el:.1f} s)\n")
                out.flush()

    return _cb


def extract_frames(mp4_path: pathlib.Path | str, times_s: Sequence[float] | np.ndarray,
                   out_dir: pathlib.Path | str) -> list[pathlib.Path]:
    """Write PNG stills of an MP4 at the given video times, for looking at single frames.

    Args:
        mp4_path: the video.
        times_s: video times (s from the first frame); frame ``round(t * fps)`` is taken,
            clamped to the last frame.
        out_dir: directory for ``<stem>_t<time>s_f<frame>.png`` (created if missing).

    Returns:
        The written PNG paths, in the order of ``times_s``.
    """
    import imageio.v2 as imageio
    import imageio.v3 as iio

    mp4_path = pathlib.Path(mp4_path)
    if not mp4_path.is_file():
        raise InputError(f"no such video: {mp4_path}")
    ts = np.atleast_1d(np.asarray(times_s, dtype=float))
    if ts.ndim != 1 or not np.all(np.isfinite(ts)) or np.any(ts < 0):
        raise InputError("times_s must be finite, non-negative seconds")
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    reader = imageio.get_reader(mp4_path, format="FFMPEG")
    try:
        fps = float(reader.get_meta_data().get("fps") or 0.0)
        if fps <= 0:
            raise InputError(f"{mp4_path}: unknown frame rate")
        wanted = np.round(ts * fps).astype(int)
        need = set(wanted.tolist())
        top = max(need)
        got: dict[int, np.ndarray] = {}
        last_i, last = -1, None
        for i, im in enumerate(reader):
            last_i, last = i, im
            if i in need:
                got[i] = np.asarray(im)
            if i >= top:
                break
    finally:
        reader.close()
    if last is None:
        raise InputError(f"{mp4_path}: no frames")

    paths: list[pathlib.Path] = []
    for t, idx in zip(ts, wanted):
        fi = int(idx) if int(idx) <= last_i else last_i
        im = got.get(fi, last if fi == last_i else None)
        p = out_dir / f"{mp4_path.stem}_t{t:.3f}s_f{fi:05d}.png"
        with _staged_file(p, ".tmp.png") as tmp:
            iio.imwrite(tmp, im, extension=".png")
        paths.append(p)
    return paths
