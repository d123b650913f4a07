"""Seams from point sequences: a smoothing spline through measured or computed points.

:class:`PolylineSeam` turns an ordered point sequence (a touch-sensing or laser scan, a mesh
intersection, a mesh edge loop) into a :class:`~dualweld_sim.seams.base.Seam` with a continuous
moving frame:

- points: a parametric cubic B-spline in the chord-length parameter v (periodic for closed
  loops). ``smoothing=0`` interpolates (FITPACK ``splprep``, s = 0: exact data such as mesh
  vertices). ``smoothing=sigma > 0`` (the points' noise per coordinate, metres) fits a penalised
  spline (P-spline: uniform knots, third-difference penalty, so constant-curvature stretches and
  the ends are not pulled straight) whose weight minimises the expected squared error for that
  noise (Mallows' C_p / UBRE); ``smoothing=None`` picks the weight by generalised
  cross-validation (:func:`fit_smoothing_curve`). FITPACK's own smoothing (``splprep`` with
  s = 3 N sigma^2) was tried first: it places too few knots (8 coefficients for 246 points of a
  saddle arc), 0.07 mm RMS bias at 0.1 mm noise, against 0.03 mm for the P-spline;
- parameter: ``u`` is the arc length of that spline in metres (``u_range = (0, length)``):
  v(s) is the inverse of the Gauss-Legendre-integrated arc length, a C2 cubic spline;
- tangent: the unit derivative of the point spline (continuous because the spline is C2 and its
  speed never vanishes -- checked);
- normal, one of:
  * measured / surface normals at the points (array (N, 3) or a callable of the points): projected
    off the tangent, oriented consistently (each flipped to agree with its neighbour, the overall
    sign by majority with the input), fitted with a spline of their own (``normal_smoothing`` =
    their angular noise per axis, rad, as for the points), then projected off the tangent again
    at every query;
  * a reference direction (3,) -- e.g. "up" for a fillet on a horizontal plate: the reference's
    component normal to the tangent. Where the reference comes within ``min_angle_deg`` of the
    tangent this is undefined and an InputError says where;
  * ``transport=True`` with a reference direction: the reference at the start, parallel-transported
    along the curve (rotation-minimising frame, double-reflection method); on a closed loop the
    transport's holonomy is spread evenly over the loop so the frame closes.

Every projection keeps the normal orthogonal to the tangent and of unit length; no step flips it.

CSV (``load_csv``): a header line with columns ``x_mm,y_mm,z_mm`` and optionally all three of
``nx,ny,nz`` (unit or not, normalised on reading), one point per line, in seam order; blank lines
and lines starting with ``#`` are skipped; other columns are ignored. Millimetres in the file,
metres inside. Every problem raises :class:`~dualweld_sim.errors.InputError` naming the file and
the line.
"""
from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.interpolate import BSpline, CubicSpline, splprep

from ..errors import InputError
from ..textfiles import read_data_lines
from .base import SeamFrames, resample_arclength
from .blas_threads import one_blas_thread

log = logging.getLogger(__name__)

#: columns of a seam point CSV (millimetres) and its optional normal columns
POINT_COLUMNS = ("x_mm", "y_mm", "z_mm")
NORMAL_COLUMNS = ("nx", "ny", "nz")
MAX_CSV_BYTES = 50_000_000
#: how far (mm) a seam point may lie from the part frame's origin (as scene positions: 100 m)
MAX_COORD_MM = 100_000.0

_GAUSS3_X = np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
_GAUSS3_W = np.array([5.0, 8.0, 5.0]) / 9.0

NormalsArg = np.ndarray | Callable[[np.ndarray], np.ndarray] | None


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


class PolylineSeam:
    """A seam through an ordered point sequence, arc-length parametrised (metres, work_frame).

    Build it with :meth:`from_points` or :meth:`load_csv`. Attributes: ``name``, ``u_range``
    (0, length), ``closed``, ``length`` (m), ``data_points`` (N, 3) the points used (consecutive
    duplicates and a repeated closing point removed), ``data_normals`` (N, 3) or None: the input
    normals after projection and orientation, ``data_s`` (N,) the arc length of each point's fitted
    position, ``fit_rms`` / ``fit_max`` (m) the residuals |point - spline| at the data points,
    ``fit`` the point smoother's figures (:class:`SmoothingFit`, None when interpolating),
    ``normal_fit`` the same for the normals, ``flipped`` the number of input normals whose sign
    was corrected.
    """

    def __init__(self, *, name, closed, curve, length, v_of_s, s_of_v, normal_raw,
                 data_points, data_normals, data_v, fit_residual, fit, normal_fit, flipped,
                 settings):
        self.name: str = name
        self.closed: bool = bool(closed)
        self.length: float = float(length)
        self.u_range: tuple[float, float] = (0.0, float(length))
        self._curve = curve
        self._dcurve = curve.derivative()
        self._v_of_s = v_of_s
        self._normal_raw = normal_raw
        self.data_points: np.ndarray = data_points
        self.data_normals: np.ndarray | None = data_normals
        self.data_s: np.ndarray = np.asarray(s_of_v(data_v), dtype=float)
        self.fit_rms: float = float(np.sqrt(np.mean(fit_residual ** 2)))
        self.fit_max: float = float(np.max(fit_residual))
        self.fit: SmoothingFit | None = fit
        self.normal_fit: SmoothingFit | None = normal_fit
        self.flipped: int = int(flipped)
        self._settings = settings

    # ------------------------------------------------------------------ Seam protocol
    def _s(self, u: np.ndarray) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        return np.mod(u, self.length) if self.closed else np.clip(u, 0.0, self.length)

    def point(self, u: np.ndarray) -> np.ndarray:
        """Points (N, 3) at arc lengths u (m), work_frame, metres."""
        return self._curve(self._v_of_s(self._s(u)))

    def tangent(self, u: np.ndarray) -> np.ndarray:
        """Unit tangents (N, 3): the direction of increasing u."""
        return _unit(self._dcurve(self._v_of_s(self._s(u))))

    def normal(self, u: np.ndarray) -> np.ndarray:
        """Unit normals (N, 3), orthogonal to the tangent (pointing out of the part)."""
        s = self._s(u)
        t = self.tangent(s)
        n = np.array(self._normal_raw(s, t), dtype=float)
        n -= np.sum(n * t, axis=1, keepdims=True) * t
        return _unit(n)

    def frames(self, spacing: float) -> SeamFrames:
        """Arc-length samples every ``spacing`` m (see :func:`resample_arclength`)."""
        return resample_arclength(self, spacing=spacing)

    # ------------------------------------------------------------------ variants
    def reversed(self) -> "PolylineSeam":
        """The same seam traversed the other way (same points and normals, tangent negated)."""
        kw = dict(self._settings)
        normals = kw.pop("normals")
        P = self.data_points[::-1]
        per_point = isinstance(normals, np.ndarray) and normals.shape == self.data_points.shape
        if per_point:
            normals = self.data_normals[::-1]
        if self.closed:   # keep the start point
            P = np.roll(P, 1, axis=0)
            if per_point:
                normals = np.roll(normals, 1, axis=0)
        return PolylineSeam.from_points(P, normals, **kw)

    def transformed(self, T: np.ndarray, name: str | None = None) -> "PolylineSeam":
        """The seam moved by the rigid transform T (4, 4): points and normals (or a reference
        direction) mapped into T's parent frame, e.g. from a mesh's frame to work_frame."""
        T = np.asarray(T, dtype=float)
        if T.shape != (4, 4):
            raise InputError(f"transform must be 4x4, got {T.shape}")
        R, p = T[:3, :3], T[:3, 3]
        kw = dict(self._settings)
        normals = kw.pop("normals")
        if callable(normals):
            normals = self.data_normals
        elif isinstance(normals, np.ndarray) and normals.shape == self.data_points.shape:
            normals = self.data_normals
        normals = np.asarray(normals, dtype=float) @ R.T
        if name is not None:
            kw["name"] = name
        return PolylineSeam.from_points(self.data_points @ R.T + p, normals, **kw)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_points(cls, points: np.ndarray, normals: NormalsArg = None, *,
                    smoothing: float | None = 0.0, normal_smoothing: float | None = 0.0,
                    closed: bool = False, transport: bool = False, name: str = "polyline",
                    min_angle_deg: float = 10.0) -> "PolylineSeam":
        """A seam through ``points`` (N, 3), metres, in seam order.

        normals: (N, 3) normals at the points; or a callable ``f(points (M, 3)) -> (M, 3)``
        (a surface's normal field), evaluated at the points; or a reference direction (3,)
        (see the module notes; ``transport`` parallel-transports it instead of projecting).
        smoothing: 0 interpolates the points (exact data: mesh vertices, computed curves); a
        positive value is the standard deviation of the points' noise per coordinate (m) and
        fits a penalised smoothing spline whose smoothing minimises the expected error for that
        noise (:func:`fit_smoothing_curve`); None chooses it by generalised cross-validation.
        normal_smoothing: the same for the normals, as their angular noise per axis (rad).
        closed: the points form a loop (the last point connects back to the first; a repeated
        first point at the end is dropped): periodic splines, the frame closes.
        min_angle_deg: smallest accepted angle between a normal (or reference) and the tangent.
        """
        P = np.asarray(points, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3:
            raise InputError(f"seam {name!r}: points must be (N, 3), got shape {P.shape}")
        if not np.all(np.isfinite(P)):
            raise InputError(f"seam {name!r}: points contain NaN or infinite values")
        for what, val in (("smoothing", smoothing), ("normal_smoothing", normal_smoothing)):
            if val is not None and not (math.isfinite(val) and val >= 0):
                raise InputError(f"seam {name!r}: {what} {val} must be None or finite and >= 0")
        settings = dict(normals=normals, smoothing=smoothing, normal_smoothing=normal_smoothing,
                        closed=closed, transport=transport, name=name,
                        min_angle_deg=min_angle_deg)
        mode, N_data = _normal_mode(normals, P, name, transport)
        # drop consecutive duplicates (and the repeated closing point of a loop)
        extent = float(np.ptp(P, axis=0).max()) if len(P) else 0.0
        tol = 1e-12 + 1e-9 * extent
        keep = np.r_[True, np.linalg.norm(np.diff(P, axis=0), axis=1) > tol]
        if closed and len(P) > 1:
            keep[-1] &= np.linalg.norm(P[-1] - P[0]) > tol
        if not np.all(keep):
            log.debug("seam %s: %d duplicate points dropped", name, int(np.sum(~keep)))
        P = P[keep]
        if mode == "data":
            N_data = N_data[keep]
        N = len(P)
        if N < (3 if closed else 2):
            kind = "closed" if closed else "open"
            raise InputError(f"seam {name!r}: {N} distinct points; a {kind} seam needs at least "
                             f"{3 if closed else 2}")
        chords = np.linalg.norm(np.diff(P, axis=0), axis=1)
        if closed:
            chords = np.r_[chords, np.linalg.norm(P[0] - P[-1])]
        v = np.r_[0.0, np.cumsum(chords)]            # (N,) open, (N + 1,) closed
        V = float(v[-1])
        v_data = v[:N]
        curve, fit = _fit_curve(v, P, closed, smoothing, name, "points")

        # arc length: Gauss-Legendre (3 points) on the knot spans, each cut in 4
        knots = np.unique(np.r_[curve.t[(curve.t >= 0) & (curve.t <= V)], 0.0, V, v_data])
        knots = knots[np.r_[True, np.diff(knots) > 1e-9 * V]]
        knots[-1] = V
        sub = np.linspace(0.0, 1.0, 5)[:-1]
        vb = np.r_[(knots[:-1, None] + np.diff(knots)[:, None] * sub).ravel(), V]
        h = np.diff(vb)
        mid = 0.5 * (vb[1:] + vb[:-1])
        vq = (mid[:, None] + 0.5 * h[:, None] * _GAUSS3_X).ravel()
        dcurve = curve.derivative()
        speed = np.linalg.norm(dcurve(vq), axis=1)
        if np.min(speed) < 1e-6:
            raise InputError(f"seam {name!r}: the fitted curve stops (cusp) near chord "
                             f"parameter {vq[np.argmin(speed)]:.6g} m; reduce the smoothing or "
                             "check the point order")
        sb = np.r_[0.0, np.cumsum(0.5 * h * (speed.reshape(-1, 3) @ _GAUSS3_W))]
        L = float(sb[-1])
        if closed:
            w = vb - sb * (V / L)
            w[-1] = 0.0
            w_sp = CubicSpline(sb, w, bc_type="periodic")
            v_of_s = lambda s: w_sp(s) + np.asarray(s) * (V / L)  # noqa: E731
            z = sb - vb * (L / V)
            z[-1] = 0.0
            z_sp = CubicSpline(vb, z, bc_type="periodic")
            s_of_v = lambda vv: z_sp(vv) + np.asarray(vv) * (L / V)  # noqa: E731
        else:
            v_of_s = CubicSpline(sb, vb)
            s_of_v = CubicSpline(vb, sb)
        residual = np.linalg.norm(P - curve(v_data), axis=1)

        def tangent_at_v(vv):
            return _unit(dcurve(vv))

        cos_min = math.sin(math.radians(min_angle_deg))
        flipped = 0
        data_normals = None
        normal_fit = None
        if mode == "data":
            t_data = tangent_at_v(v_data)
            n = N_data - np.sum(N_data * t_data, axis=1, keepdims=True) * t_data
            size = np.linalg.norm(n, axis=1) / np.linalg.norm(N_data, axis=1)
            bad = np.flatnonzero(size < cos_min)
            if len(bad):
                raise InputError(f"seam {name!r}: the normal at point {int(bad[0])} is within "
                                 f"{min_angle_deg} deg of the seam tangent")
            n = _unit(n)
            n, flipped = _orient(n, N_data, closed, name)
            data_normals = n
            # angular noise per axis (2 axes) -> per-coordinate deviation of the unit vector
            sig_n = None if normal_smoothing is None else normal_smoothing * math.sqrt(2.0 / 3.0)
            ncurve, normal_fit = _fit_curve(v, n, closed, sig_n, name, "normals")

            def normal_raw(s, t):
                return ncurve(v_of_s(s))
        elif mode == "reference":
            ref = _unit(N_data)
            s_chk = np.linspace(0.0, L, max(2001, 8 * N))
            t_chk = tangent_at_v(v_of_s(s_chk))
            sin_a = np.linalg.norm(np.cross(t_chk, ref), axis=1)
            if np.min(sin_a) < cos_min:
                i = int(np.argmin(sin_a))
                raise InputError(
                    f"seam {name!r}: the reference direction {ref.round(4).tolist()} comes within "
                    f"{math.degrees(math.asin(min(1.0, sin_a[i]))):.2f} deg of the seam tangent at "
                    f"s = {s_chk[i] * 1e3:.1f} mm (limit {min_angle_deg} deg): give normals, or "
                    "transport=True to parallel-transport it from the start")

            def normal_raw(s, t):
                return np.broadcast_to(ref, t.shape)
        else:  # transport
            normal_raw = _transported(N_data, L, v_of_s, curve, closed, cos_min,
                                      max(2001, 16 * N), name, min_angle_deg)

        seam = cls(name=name, closed=closed, curve=curve, length=L, v_of_s=v_of_s,
                   s_of_v=s_of_v, normal_raw=normal_raw, data_points=P,
                   data_normals=data_normals, data_v=v_data, fit_residual=residual, fit=fit,
                   normal_fit=normal_fit, flipped=flipped, settings=settings)
        if flipped:
            log.warning("seam %s: %d of %d normals flipped to agree with their neighbours",
                        name, flipped, N)
        return seam

    @classmethod
    def load_csv(cls, path: str | Path, normals: NormalsArg = None, **kw) -> "PolylineSeam":
        """A seam from a point CSV (see the module notes); ``kw`` as for :meth:`from_points`.

        The file's normal columns are used when present; otherwise ``normals`` (a reference
        direction or a callable) must be given. ``name`` defaults to the file's stem.
        """
        path = Path(path)
        P, N_file = read_points_csv(path)
        if N_file is not None:
            if normals is not None:
                log.info("%s: normals from the file's nx,ny,nz columns (argument ignored)", path)
            normals = N_file
        elif normals is None:
            raise InputError(f"{path}: no nx,ny,nz columns; give a reference normal direction "
                             "(or a normal callable) for this seam")
        kw.setdefault("name", path.stem)
        try:
            return cls.from_points(P, normals, **kw)
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from None


# ---------------------------------------------------------------------------- helpers
def _normal_mode(normals: NormalsArg, P: np.ndarray, name: str, transport: bool
                 ) -> tuple[str, np.ndarray]:
    if normals is None:
        raise InputError(f"seam {name!r}: give normals (N, 3), a normal callable or a reference "
                         "direction (3,)")
    if callable(normals):
        N = np.asarray(normals(P), dtype=float)
        if N.shape != P.shape:
            raise InputError(f"seam {name!r}: the normal callable returned shape {N.shape}, "
                             f"expected {P.shape}")
        mode = "data"
    else:
        N = np.asarray(normals, dtype=float)
        if N.shape == (3,):
            mode = "transport" if transport else "reference"
        elif N.shape == P.shape:
            mode = "data"
        else:
            raise InputError(f"seam {name!r}: normals must be (N, 3) = {P.shape} or a reference "
                             f"direction (3,), got shape {N.shape}")
    if transport and mode != "transport":
        raise InputError(f"seam {name!r}: transport=True needs a single reference direction (3,)")
    if not np.all(np.isfinite(N)):
        raise InputError(f"seam {name!r}: normals contain NaN or infinite values")
    size = np.linalg.norm(np.atleast_2d(N), axis=1)
    if np.any(size < 1e-12):
        raise InputError(f"seam {name!r}: zero-length normal at point "
                         f"{int(np.argmax(size < 1e-12))}")
    return mode, N


def _fit_curve(v: np.ndarray, X: np.ndarray, closed: bool, sigma: float | None, name: str,
               what: str) -> tuple[BSpline, "SmoothingFit | None"]:
    """Interpolating (sigma == 0) or smoothing cubic B-spline of X (N, d) over v (N or N + 1)."""
    N = len(X)
    if sigma == 0.0 or N < 8:
        if sigma != 0.0:
            log.info("seam %s: %d points are too few to smooth; the %s are interpolated", name,
                     N, what)
        k = int(min(3, N - 1))
        x = np.vstack([X, X[:1]]).T if closed else X.T
        try:
            tck, _ = splprep(x, u=v, k=k, s=0.0, per=int(closed), quiet=1)
        except (ValueError, TypeError) as exc:
            raise InputError(f"seam {name!r}: cannot fit a spline to the {what} ({exc})") from None
        t, c, k = tck
        return BSpline(t, np.column_stack(c), k,
                       extrapolate="periodic" if closed else True), None
    return fit_smoothing_curve(v, X, closed, sigma)


@dataclass(frozen=True)
class SmoothingFit:
    """Figures of a penalised smoothing-spline fit (:func:`fit_smoothing_curve`).

    lam: the smoothing weight chosen; criterion: "ubre" (noise sigma given) or "gcv";
    edf: effective degrees of freedom per coordinate, tr(H); max_leverage: max_i H_ii (each
    fitted coordinate's noise part has standard deviation <= sigma sqrt(H_ii)); n_coef: number of
    B-spline coefficients; sigma: the noise given (m), or the GCV estimate
    sqrt(RSS / (d (N - edf))).
    """

    lam: float
    criterion: str
    edf: float
    max_leverage: float
    n_coef: int
    sigma: float


@one_blas_thread
def fit_smoothing_curve(v: np.ndarray, X: np.ndarray, closed: bool = False,
                        sigma: float | None = None, lam: float | None = None,
                        n_coef: int | None = None) -> tuple[BSpline, SmoothingFit]:
    """Penalised cubic B-spline fit (P-spline, Eilers & Marx 1996) of X (N, d) over v.

    Uniform knots (``n_coef`` coefficients, default min(N // 2, 600)), periodic for ``closed``
    (v then has N + 1 entries, the last the period); the penalty is lam times the sum of squared
    third differences of the coefficients, so straight lines and, for an open curve, constant-
    curvature (quadratic) stretches are not shrunk and the ends are not pulled straight. lam
    minimises the unbiased risk RSS + 2 d sigma^2 tr(H) when ``sigma`` is given (Mallows' C_p /
    UBRE: the expected squared error of the fit for that noise), otherwise the generalised
    cross-validation score N RSS / (N - tr(H))^2; ``lam`` fixes it. The whole lam search works on
    one eigen-decomposition (Demmler-Reinsch), so it costs little.
    """
    from scipy.linalg import cholesky, eigh, solve_triangular
    from scipy.optimize import minimize_scalar

    X = np.asarray(X, dtype=float)
    N, d = X.shape
    # constants are not penalised (B-splines sum to one), so fitting X - mean and adding the
    # mean back changes nothing but keeps the residual formula below free of cancellation
    mean = X.mean(axis=0)
    X = X - mean
    v = np.asarray(v, dtype=float)
    vd = v[:N]
    v0, v1 = float(v[0]), float(v[-1])
    n = int(n_coef) if n_coef is not None else max(8, min(N // 2, 600))
    if closed:
        h = (v1 - v0) / n
        t = v0 + h * np.arange(-3, n + 4)
        B = BSpline.design_matrix(vd, t, 3).toarray()     # (N, n + 3)
        B[:, :3] += B[:, n:]
        B = B[:, :n]
        D = np.eye(n) - 3 * np.roll(np.eye(n), 1, axis=1) + 3 * np.roll(np.eye(n), 2, axis=1) \
            - np.roll(np.eye(n), 3, axis=1)
    else:
        n_seg = n - 3
        h = (v1 - v0) / n_seg
        t = v0 + h * np.arange(-3, n_seg + 4)
        B = BSpline.design_matrix(np.clip(vd, t[3], t[-4]), t, 3).toarray()   # (N, n)
        D = np.diff(np.eye(n), 3, axis=0)
    G = B.T @ B
    G += np.eye(n) * 1e-12 * np.trace(G) / n
    L = cholesky(G, lower=True)
    Li_Dt = solve_triangular(L, D.T, lower=True)            # L^-1 D^T
    mu, U = eigh(Li_Dt @ Li_Dt.T)
    mu = np.clip(mu, 0.0, None)
    W = solve_triangular(L, np.eye(n), lower=True).T @ U    # coefficients = W diag(f) Z
    Q = B @ W                                               # (N, n), Q^T Q = I
    Z = Q.T @ X                                             # (n, d)
    z2 = np.sum(Z * Z, axis=1)
    xx = float(np.sum(X * X))

    def parts(ll):
        f = 1.0 / (1.0 + ll * mu)
        rss = max(xx - float(np.sum((2.0 * f - f * f) * z2)), 0.0)
        return f, rss, float(np.sum(f))

    if lam is None:
        scale = float(np.median(mu[mu > 1e-12 * mu.max()])) if np.any(mu > 0) else 1.0

        def score(loglam):
            _, rss, edf = parts(math.exp(loglam) / scale)
            if sigma is not None:
                return rss + 2.0 * d * sigma * sigma * edf
            return N * rss / max(N - edf, 1e-9) ** 2

        grid = np.linspace(-25.0, 25.0, 101)
        vals = [score(g) for g in grid]
        i = int(np.argmin(vals))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        res = minimize_scalar(score, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-4})
        lam = math.exp(float(res.x)) / scale
    f, rss, edf = parts(lam)
    C = W @ (f[:, None] * Z) + mean
    lev = np.sum(Q * Q * f, axis=1)
    sig = sigma if sigma is not None else math.sqrt(rss / max(d * (N - edf), 1e-12))
    if closed:
        curve = BSpline(t, np.vstack([C, C[:3]]), 3, extrapolate="periodic")
    else:
        curve = BSpline(t, C, 3)
    return curve, SmoothingFit(lam=float(lam), criterion="ubre" if sigma is not None else "gcv",
                               edf=edf, max_leverage=float(lev.max()), n_coef=n, sigma=float(sig))


def _orient(n: np.ndarray, n_in: np.ndarray, closed: bool, name: str) -> tuple[np.ndarray, int]:
    """Flip normals to agree with their predecessors; overall sign by majority with the input."""
    dots = np.sum(n[1:] * n[:-1], axis=1)
    sign = np.r_[1.0, np.cumprod(np.where(dots < 0.0, -1.0, 1.0))]
    m = n * sign[:, None]
    if closed and len(m) > 2 and float(m[-1] @ m[0]) < 0.0:
        raise InputError(f"seam {name!r}: the normals turn over around the closed loop "
                         "(non-orientable normal field); check their signs")
    if np.sum(np.sum(m * n_in, axis=1)) < 0.0:
        m = -m
    flipped = int(np.sum(np.sum(m * n_in, axis=1) < 0.0))
    return m, flipped


def _transported(ref: np.ndarray, L: float, v_of_s, curve, closed: bool, cos_min: float,
                 count: int, name: str, min_angle_deg: float):
    """Rotation-minimising normal field from ``ref`` at s = 0 (double reflection, Wang et al.
    2008, ACM TOG 27(1)), sampled at ``count`` arc lengths and interpolated by a C2 spline."""
    s = np.linspace(0.0, L, count)
    vv = v_of_s(s)
    x = curve(vv)
    t = _unit(curve.derivative()(vv))
    d = ref / np.linalg.norm(ref)
    r0 = d - (d @ t[0]) * t[0]
    if np.linalg.norm(r0) < cos_min:
        raise InputError(f"seam {name!r}: the reference direction is within {min_angle_deg} deg "
                         "of the tangent at the start")
    r = np.empty_like(t)
    r[0] = r0 / np.linalg.norm(r0)
    for i in range(count - 1):
        v1 = x[i + 1] - x[i]
        c1 = v1 @ v1
        rl = r[i] - (2.0 / c1) * (v1 @ r[i]) * v1
        tl = t[i] - (2.0 / c1) * (v1 @ t[i]) * v1
        v2 = t[i + 1] - tl
        c2 = v2 @ v2
        rn = rl - (2.0 / c2) * (v2 @ rl) * v2 if c2 > 1e-30 else rl
        rn = rn - (rn @ t[i + 1]) * t[i + 1]
        r[i + 1] = rn / np.linalg.norm(rn)
    if closed:
        b0 = np.cross(t[0], r[0])
        holonomy = math.atan2(float(r[-1] @ b0), float(r[-1] @ r[0]))
        ang = -holonomy * s / L
        b = np.cross(t, r)
        r = np.cos(ang)[:, None] * r + np.sin(ang)[:, None] * b
        r[-1] = r[0]
        sp = CubicSpline(s, r, axis=0, bc_type="periodic")
    else:
        sp = CubicSpline(s, r, axis=0)

    def normal_raw(q, tq):
        return sp(np.mod(q, L) if closed else q)
    return normal_raw


def read_points_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Points (N, 3) in metres and unit normals (N, 3) or None from a seam point CSV."""
    path = Path(path)
    lines = read_data_lines(path, MAX_CSV_BYTES, "seam CSV",
                            "a header line x_mm,y_mm,z_mm[,nx,ny,nz] and data rows")
    try:
        rows = list(csv.reader([t for _, t in lines]))
    except csv.Error as exc:
        raise InputError(f"{path}: not a readable CSV file ({exc})") from None
    header = [h.strip() for h in rows[0]]
    hline = lines[0][0]
    missing = [c for c in POINT_COLUMNS if c not in header]
    dup = sorted({h for h in header if h and header.count(h) > 1})
    have_n = [c for c in NORMAL_COLUMNS if c in header]
    problems = []
    if missing:
        problems.append("missing column(s) " + ", ".join(missing))
    if dup:
        problems.append("duplicated column(s) " + ", ".join(dup))
    if have_n and len(have_n) != 3:
        problems.append("normal columns need all of nx,ny,nz (found " + ",".join(have_n) + ")")
    if problems:
        raise InputError(f"{path}: line {hline}: bad header: {'; '.join(problems)} (expected "
                         "x_mm,y_mm,z_mm and optionally nx,ny,nz)")
    cols = list(POINT_COLUMNS) + (list(NORMAL_COLUMNS) if have_n else [])
    index = [header.index(c) for c in cols]
    values = np.empty((len(rows) - 1, len(cols)))
    for r, (row, (lineno, _)) in enumerate(zip(rows[1:], lines[1:])):
        if len(row) != len(header):
            raise InputError(f"{path}: line {lineno}: expected {len(header)} fields, "
                             f"got {len(row)}")
        for k, (col, i) in enumerate(zip(cols, index)):
            cell = row[i].strip()
            where = f"{path}: line {lineno}, column {col}"
            if not cell:
                raise InputError(f"{where}: empty value")
            try:
                x = float(cell)
            except ValueError:
                raise InputError(f"{where}: {cell!r} is not a number") from None
            if not math.isfinite(x):
                raise InputError(f"{where}: {cell!r} is not a finite number")
            if k < 3 and abs(x) > MAX_COORD_MM:
                raise InputError(f"{where}: {cell!r} mm is beyond {MAX_COORD_MM:g} mm (100 m) "
                                 "from the part frame's origin")
            values[r, k] = x
        with np.errstate(over="ignore"):
            size = float(np.linalg.norm(values[r, 3:])) if have_n else 1.0
        if not math.isfinite(size):
            raise InputError(f"{path}: line {lineno}: normal (nx,ny,nz) too large to normalise")
        if size < 1e-9:
            raise InputError(f"{path}: line {lineno}: zero normal (nx,ny,nz = 0)")
    if len(values) < 2:
        raise InputError(f"{path}: {len(values)} data row(s); a seam needs at least 2 points")
    P = values[:, :3] * 1e-3
    N = _unit(values[:, 3:]) if have_n else None
    return P, N
