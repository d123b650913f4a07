"""Target reduction: as few targets along a planned path as keep the controller's interpolation
between them within tolerance of the plan.

The controller moves the TCP on a straight line (or on the circle through a via point) in the
work object frame at constant speed, so a move's time fraction is the fraction of its path;
orientation is slerped between the end orientations (on a circle, relative to the path frame,
which turns with the circle: ABB's CirPathMode PathFrame, KUKA's $CIRC_TYPE #PATH). The part
robot (or the positioner axes) moves at the same time fraction on its own straight line (axes:
linearly). A candidate move a -> b is accepted when every planned sample between a and b is
within ``tol`` (m) and ``tol_angle`` (rad) of that interpolation, the torch and the carrier
alike. Targets are chosen greedily, each move as long as it fits (doubling, then bisection).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation



def quats(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (K, 4) (x, y, z, w) of rotations (K, 3, 3)."""
    return Rotation.from_matrix(R).as_quat()


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a b of quaternions (..., 4) (x, y, z, w)."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 1] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 2] = aw * bz + ax * by - ay * bx + az * bw
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (3,) (numpy's np.cross is slow on one pair)."""
    u0, u1, u2 = float(u[0]), float(u[1]), float(u[2])
    v0, v1, v2 = float(v[0]), float(v[1]), float(v[2])
    return np.array([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0])


def qconj(a: np.ndarray) -> np.ndarray:
    return a * np.array([-1.0, -1.0, -1.0, 1.0])


def qexp(v: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) of rotation vectors (..., 3)."""
    th = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(th > 1e-12, np.sin(th / 2) / np.where(th > 1e-12, th, 1.0), 0.5)
    return np.concatenate([k * v, np.cos(th / 2)], axis=-1)


def qlog(a: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) of unit quaternions (..., 4) (the short way round)."""
    a = np.where(a[..., 3:4] < 0, -a, a)
    s = np.linalg.norm(a[..., :3], axis=-1, keepdims=True)
    th = 2.0 * np.arctan2(s, a[..., 3:4])
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(s > 1e-12, th / np.where(s > 1e-12, s, 1.0), 2.0)
    return k * a[..., :3]


def qangle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (rad) between the rotations of unit quaternions a and b (..., 4)."""
    r = qmul(qconj(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(r[..., :3], axis=-1), np.abs(r[..., 3]))


def qslerp(qa: np.ndarray, qb: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Quaternions (K, 4) from qa (lam = 0) to qb (lam = 1) at constant angular rate."""
    rv = qlog(qmul(qconj(qa), qb))
    return qmul(qa, qexp(np.asarray(lam)[:, None] * rv))


@dataclass(frozen=True)
class Circle:
    """The circle through three points: centre, unit normal (right-handed a -> via -> b),
    radius, the unit vector to the start point and the angle from start to end (rad)."""

    centre: np.ndarray
    normal: np.ndarray
    radius: float
    e1: np.ndarray
    angle: float

    def angle_of(self, p: np.ndarray) -> np.ndarray:
        """Angle (K,) of points p (K, 3) from the start, around the normal, in [0, 2 pi)."""
        e2 = _cross(self.normal, self.e1)
        d = p - self.centre
        return np.mod(np.arctan2(d @ e2, d @ self.e1), 2.0 * np.pi)

    def point(self, phi: np.ndarray) -> np.ndarray:
        e2 = _cross(self.normal, self.e1)
        phi = np.asarray(phi)[:, None]
        return self.centre + self.radius * (np.cos(phi) * self.e1 + np.sin(phi) * e2)


def circle_through(pa: np.ndarray, pv: np.ndarray, pb: np.ndarray) -> Circle | None:
    """The circle through pa, pv, pb (m), or None when they are (nearly) collinear."""
    u, v = pv - pa, pb - pa
    w = _cross(u, v)
    ww = float(w @ w)
    if ww < 1e-24 or ww < 1e-12 * float(u @ u) * float(v @ v):
        return None
    c = pa + (_cross(w, u) * float(v @ v) + _cross(v, w) * float(u @ u)) / (2.0 * ww)
    n = w / np.sqrt(ww)
    r = float(np.linalg.norm(pa - c))
    circ = Circle(c, n, r, (pa - c) / r, 0.0)
    return Circle(c, n, r, circ.e1, float(circ.angle_of(pb[None])[0]))


def linear_fraction(P: np.ndarray, pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """Fraction (K,) of the chord pa -> pb at the projection of points P (K, 3), in [0, 1]."""
    d = pb - pa
    dd = float(d @ d)
    if dd < 1e-30:
        return np.linspace(0.0, 1.0, len(P) + 2)[1:-1]
    return np.clip((P - pa) @ d / dd, 0.0, 1.0)


def circular_orientation(normal: np.ndarray, angle: float, qa: np.ndarray, qb: np.ndarray,
                         lam: np.ndarray) -> np.ndarray:
    """Orientations (K, 4) on a circular move at fractions lam (K,): the start orientation
    relative to the path frame slerped to the end's, the path frame turning with the circle
    (``angle`` rad about the unit ``normal``)."""
    qb_back = qmul(qexp(-angle * normal), qb)
    return qmul(qexp(lam[:, None] * angle * normal), qslerp(qa, qb_back, lam))


@dataclass(frozen=True)
class PathSamples:
    """A planned path to reduce: torch poses T (K, 4, 4) in the work object, the carrier (the
    part robot's TCP poses (K, 4, 4) in its base, or None) and axes (K, k) rad (positioner
    axes, k may be 0); quaternions of both computed once."""

    T: np.ndarray
    carrier: np.ndarray | None
    axes: np.ndarray

    @property
    def Q(self) -> np.ndarray:
        return self._q("_Q", self.T)

    @property
    def CQ(self) -> np.ndarray:
        return self._q("_CQ", self.carrier)

    def _q(self, key: str, T: np.ndarray) -> np.ndarray:
        d = self.__dict__
        if key not in d:
            object.__setattr__(self, key, quats(T[:, :3, :3]))
        return d[key]


def _line_ok(P: np.ndarray, a: int, b: int, lam: np.ndarray, tol: float) -> bool:
    """Positions P of samples a+1..b-1 within ``tol`` of the straight move a -> b at lam."""
    line = P[a] + lam[:, None] * (P[b] - P[a])
    return not np.any(np.sum((P[a + 1:b] - line) ** 2, axis=1) > tol * tol)


def _slerp_ok(Q: np.ndarray, a: int, b: int, lam: np.ndarray, tol_angle: float) -> bool:
    """Quaternions Q of samples a+1..b-1 within ``tol_angle`` of the slerp a -> b at lam."""
    return not np.any(qangle(qslerp(Q[a], Q[b], lam), Q[a + 1:b]) > tol_angle)


def _circle_fit(P: np.ndarray, a: int, v: int, b: int, lam: np.ndarray | None, tol: float
                ) -> tuple[Circle, np.ndarray] | None:
    """The circle through samples a, v, b of positions P and the fractions of samples a+1..b-1
    on it (lam given: those time fractions; None: their own angle fractions), if every one of
    them is within ``tol`` of its point on the circle at its fraction; else None."""
    circ = circle_through(P[a], P[v], P[b])
    if circ is None or circ.angle > 1.9 * np.pi:
        return None
    pts = P[a + 1:b]
    if lam is None:
        phi = circ.angle_of(pts)
        if np.any(phi > circ.angle + 1e-9):
            return None
        lam = phi / circ.angle
        if np.any(np.diff(lam) < -1e-12):
            return None
    else:
        phi = lam * circ.angle
    if np.any(np.sum((pts - circ.point(phi)) ** 2, axis=1) > tol * tol):
        return None
    return circ, lam


def _circle_turn_ok(circ: Circle, Q: np.ndarray, a: int, b: int, lam: np.ndarray,
                    tol_angle: float) -> bool:
    """Orientations of samples a+1..b-1 within ``tol_angle`` of the circular move's."""
    R = circular_orientation(circ.normal, circ.angle, Q[a], Q[b], lam)
    return not np.any(qangle(R, Q[a + 1:b]) > tol_angle)


def _axes_ok(path: PathSamples, a: int, b: int, lam: np.ndarray, tol_angle: float) -> bool:
    if not path.axes.shape[1]:
        return True
    A = path.axes
    # the work object turns by at most the sum of the axes' errors
    err = np.sum(np.abs(A[a + 1:b] - (A[a] + lam[:, None] * (A[b] - A[a]))), axis=1)
    return not np.any(err > tol_angle)


def fits_linear(path: PathSamples, a: int, b: int, tol: float, tol_angle: float) -> bool:
    """Does the straight move a -> b keep every sample between within tolerance (the carrier
    on its own straight line at the same time fraction); positions tested first."""
    if b - a < 2:
        return True
    P = path.T[:, :3, 3]
    lam = linear_fraction(P[a + 1:b], P[a], P[b])
    two = path.carrier is not None
    return (_line_ok(P, a, b, lam, tol)
            and (not two or _line_ok(path.carrier[:, :3, 3], a, b, lam, tol))
            and _axes_ok(path, a, b, lam, tol_angle)
            and _slerp_ok(path.Q, a, b, lam, tol_angle)
            and (not two or _slerp_ok(path.CQ, a, b, lam, tol_angle)))


def fits_circular(path: PathSamples, a: int, b: int, tol: float, tol_angle: float
                  ) -> int | None:
    """The via sample of a circular move a -> b that keeps every sample between within
    tolerance (the carrier on its own circle through the same via sample), or None. The
    positions (the cheaper test) of both are tested before the orientations."""
    if b - a < 4:
        return None
    v = (a + b) // 2
    fit = _circle_fit(path.T[:, :3, 3], a, v, b, None, tol)
    if fit is None:
        return None
    circ, lam = fit
    fit_c = None
    if path.carrier is not None:
        fit_c = _circle_fit(path.carrier[:, :3, 3], a, v, b, lam, tol)
        if fit_c is None:
            return None
    if not _axes_ok(path, a, b, lam, tol_angle):
        return None
    if not _circle_turn_ok(circ, path.Q, a, b, lam, tol_angle):
        return None
    if fit_c is not None and not _circle_turn_ok(fit_c[0], path.CQ, a, b, lam, tol_angle):
        return None
    return v


def _longest(fits, a: int, last: int, guess: int = 1) -> int:
    """The largest b in (a, last] with fits(b), assuming fits is monotone: from a + guess
    (the previous move's length), growing or shrinking by a quarter, then bisection."""
    b = min(a + max(1, guess), last)
    if fits(b):
        good = b
        while good < last:
            b = min(last, good + max(1, (good - a) // 4))
            if not fits(b):
                break
            good = b
        else:
            return good
        lo, hi = good, b
    else:
        hi = b
        lo = a + 1
        while hi - a > 4:
            b = a + max(1, (hi - a) * 3 // 4)
            if fits(b):
                lo = b
                break
            hi = b
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if fits(mid):
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class Piece:
    """A chosen move: from sample a to b (indices into the path), circular through via."""

    a: int
    b: int
    via: int | None


def reduce_path(path: PathSamples, tol: float, tol_angle: float, circular: bool = True
                ) -> list[Piece]:
    """The moves that cover samples 0..K-1 (see the module docstring)."""
    last = len(path.T) - 1
    pieces: list[Piece] = []
    a = 0
    g_lin, g_circ = 1, 8
    while a < last:
        best = None
        if circular and last - a >= 4:
            b_c = _longest(lambda b: b < a + 4 or fits_circular(path, a, b, tol, tol_angle)
                           is not None, a, last, g_circ)
            if b_c >= a + 4:
                g_circ = b_c - a
                best = Piece(a, b_c, fits_circular(path, a, b_c, tol, tol_angle))
        b_lin = _longest(lambda b: fits_linear(path, a, b, tol, tol_angle), a,
                         last, g_lin) if best is None or best.b - a < 16 else a + 1
        g_lin = max(1, b_lin - a)
        if best is None or b_lin >= best.b:
            best = Piece(a, b_lin, None)
        pieces.append(best)
        a = best.b
    return pieces
