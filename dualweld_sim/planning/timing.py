"""Time laws: smooth weld-speed profiles along a seam and rest-to-rest joint moves.

Every profile is C2 (position, velocity and acceleration continuous) and starts and ends at rest,
so joining segments at rest never makes a velocity or acceleration jump (the flaw of Zhang &
Ouyang's Figs. 16-17). Times in s, lengths in m, angles in rad.

Air moves (joint-space moves between welds) are straight lines in joint space,
``q(t) = q0 + s(t) (q1 - q0)``, timed by a time-optimal jerk-limited profile of the path
parameter s in [0, 1] from ruckig (``line_move``): every joint keeps its speed, acceleration and
jerk limit, all joints start and stop together (phase-synchronised), and the path is exactly the
straight line, whatever its timing. A fixed joint-space path (the torch's approach and
retract: the joints that lower the torch along its axis) is timed the same way along its own
parameter (``path_profile``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory

#: peak |ds/dt| and |d2s/dt2| of the quintic smoothstep s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5
QUINTIC_PEAK_VEL = 1.875
QUINTIC_PEAK_ACC = 10.0 / np.sqrt(3.0)


def smoothstep5(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic smoothstep and its first two derivatives in tau (clipped to [0, 1])."""
    x = np.clip(tau, 0.0, 1.0)
    s = x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x)
    ds = 30.0 * x * x * (1.0 - x) ** 2
    dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
    return s, ds, dds


def quintic_duration(delta: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
                     t_min: float = 0.0) -> float:
    """Shortest duration (s) of a quintic rest-to-rest move of ``delta`` within vmax and amax."""
    d = np.abs(np.asarray(delta, dtype=float))
    tv = np.max(QUINTIC_PEAK_VEL * d / vmax)
    ta = np.max(np.sqrt(QUINTIC_PEAK_ACC * d / amax))
    return float(max(tv, ta, t_min))


def round_up(duration: float, dt: float) -> float:
    """``duration`` rounded up to a whole number of samples of ``dt`` (at least one)."""
    return max(1, int(np.ceil(duration / dt - 1e-9))) * dt


#: air moves are timed at this fraction of each limit: ruckig's profile meets a limit to within
#: floating-point rounding (~3e-13 relative), and a sampled second difference (an average of
#: the acceleration) must not read above the limit from that rounding alone
LIMIT_MARGIN = 1.0 - 1e-10
#: a move whose optimum overruns a whole number of samples by less than this (samples) ends on
#: that sample: the margin's own lengthening (<= 1e-10 of the duration) costs no sample
ROUND_TOLERANCE = 1e-6


def _path_limits(delta: np.ndarray, vmax: np.ndarray, amax: np.ndarray, jmax: np.ndarray
                 ) -> tuple[float, float, float]:
    """Limits of the path parameter s of the line q0 + s delta: the largest |ds/dt|,
    |d2s/dt2|, |d3s/dt3| that keep every joint within vmax, amax, jmax (per joint)."""
    d = np.abs(np.asarray(delta, dtype=float)) / LIMIT_MARGIN
    m = d > 1e-12
    return (float(np.min(np.asarray(vmax)[m] / d[m])), float(np.min(np.asarray(amax)[m] / d[m])),
            float(np.min(np.asarray(jmax)[m] / d[m])))


def _ruckig_unit(v: float, a: float, j: float, t_min: float = 0.0) -> Trajectory:
    """ruckig's time-optimal rest-to-rest move of s from 0 to 1 within v, a, j, lasting at
    least t_min (s)."""
    inp = InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [1.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
    if t_min > 0.0:
        inp.minimum_duration = t_min
    traj = Trajectory(1)
    res = Ruckig(1).calculate(inp, traj)
    if res not in (Result.Working, Result.Finished):
        raise ValueError(f"ruckig could not time the move: {res}")
    return traj


@dataclass(frozen=True)
class LineProfile:
    """The path parameter of a timed line move at the sample times t (K,) s: s, ds/dt,
    d2s/dt2 (K,), from 0 at rest to 1 at rest; duration a whole number of samples."""

    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1])


def line_profile(delta: np.ndarray, vmax: np.ndarray, amax: np.ndarray, jmax: np.ndarray,
                 dt: float, min_duration: float = 0.0) -> LineProfile:
    """Time-optimal jerk-limited timing of the joint-space line q0 -> q0 + delta within the
    per-joint limits vmax (rad/s), amax (rad/s^2), jmax (rad/s^3), lasting at least
    ``min_duration`` (s; a programmed move time), its duration rounded up to whole samples of
    dt (the profile is recomputed for that duration, so it still ends at rest on the sample)."""
    v, a, j = _path_limits(delta, vmax, amax, jmax)
    return _sampled_unit(v, a, j, dt, min_duration)


def _sampled_unit(v: float, a: float, j: float, dt: float, min_duration: float = 0.0
                  ) -> LineProfile:
    """ruckig's rest-to-rest s: 0 -> 1 within v, a, j (path units), lasting at least
    ``min_duration`` (s), its duration rounded up to whole samples of dt, sampled every dt."""
    traj = _ruckig_unit(v, a, j, t_min=min_duration)
    # whole samples; where the optimum overruns them by < ROUND_TOLERANCE, the profile is
    # sampled to the last whole sample and ends there (s = 1; the rest of the optimum moves s
    # by ~ j (4e-10 s)^3, nothing)
    steps = max(1, int(np.ceil(traj.duration / dt - ROUND_TOLERANCE)))
    T = steps * dt
    if T > traj.duration:
        traj = _ruckig_unit(v, a, j, t_min=T)
    K = steps + 1
    t = np.arange(K) * dt
    s, sd, sdd = np.empty(K), np.empty(K), np.empty(K)
    for i, ti in enumerate(t):
        p, vv, aa = traj.at_time(min(ti, traj.duration))
        s[i], sd[i], sdd[i] = p[0], vv[0], aa[0]
    s[0], s[-1] = 0.0, 1.0
    sd[[0, -1]] = 0.0
    sdd[[0, -1]] = 0.0
    return LineProfile(t=t, s=s, sd=sd, sdd=sdd)


def line_move(q0: np.ndarray, q1: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
              jmax: np.ndarray, dt: float) -> np.ndarray | None:
    """Samples (K, n) rad of the jerk-limited straight joint-space move q0 -> q1 (both ends
    included, every dt s, at rest at both) within vmax, amax, jmax per joint, or None if there
    is nothing to move."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    if np.max(np.abs(q1 - q0)) < 1e-12:
        return None
    prof = line_profile(q1 - q0, vmax, amax, jmax, dt)
    q = q0 + prof.s[:, None] * (q1 - q0)
    q[-1] = q1
    return q


#: a fixed path's parameter limits leave this share of each joint's acceleration and jerk limit
#: to the path's curvature terms (q'' = q_s s'' + q_ss s'^2); the rest bounds s'' and s'''
PATH_CURVATURE_SHARE = 0.5


def path_profile(q_path: np.ndarray, vmax: np.ndarray, amax: np.ndarray, jmax: np.ndarray,
                 dt: float, v_path: float = np.inf) -> LineProfile:
    """Time-optimal jerk-limited timing (ruckig) of a fixed joint-space path q(s), given at
    evenly spaced s in [0, 1] (q_path (K, n) rad, K >= 3), from rest to rest: |ds/dt| <=
    v_path (1/s; e.g. a tool speed over the path's length) and every joint within vmax, amax,
    jmax, the path's curvature taking at most PATH_CURVATURE_SHARE of a joint's acceleration
    and jerk (q'' = q_s s'' + q_ss s'^2: s' is lowered until it does). The path itself is not
    changed, only when each of its points is reached."""
    q_path = np.asarray(q_path, float)
    h = 1.0 / (len(q_path) - 1)
    d = [q_path]
    for _ in range(3):
        d.append(np.gradient(d[-1], h, axis=0, edge_order=2))
    d1, d2, d3 = (np.abs(x).max(axis=0) for x in d[1:])
    m = d1 > 1e-12
    if not np.any(m):
        return _sampled_unit(1.0, 1.0, 1.0, dt)
    c = PATH_CURVATURE_SHARE
    v = min(v_path, float(np.min(vmax[m] / d1[m])) * LIMIT_MARGIN)
    curved = d2 > 1e-12
    if np.any(curved):   # s'^2 |q_ss| within the curvature's share of the acceleration
        v = min(v, float(np.min(np.sqrt(c * amax[curved] / d2[curved]))))
    a = float(np.min((1.0 - c) * amax[m] / d1[m]))
    j = float(np.min((1.0 - c) * jmax[m] / d1[m]))
    # jerk: q''' = q_s s''' + 3 q_ss s' s'' + q_sss s'^3; the last two within the share
    extra = 3.0 * d2 * v * a + d3 * v ** 3
    k = float(np.min(np.where(extra > 0, c * jmax / np.maximum(extra, 1e-300), np.inf)))
    if k < 1.0:
        v, a = v * k ** (1 / 3), a * k ** (1 / 3)
    return _sampled_unit(v, a, j, dt)


def quintic_move(q0: np.ndarray, q1: np.ndarray, t: np.ndarray, duration: float) -> np.ndarray:
    """Joint positions (N, n) of the quintic rest-to-rest move q0 -> q1 at times t (s from start)."""
    s, _, _ = smoothstep5(np.asarray(t, dtype=float) / duration)
    return q0 + s[:, None] * (q1 - q0)


@dataclass(frozen=True)
class WeldProfile:
    """Arc length along the seam vs time: ramp up, constant speed, ramp down (C2, rest to rest).

    s(t) m, v(t) m/s at the sample times t (s, from the segment start).
    """

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    speed: float
    ramp: float
    constant_from: float
    constant_to: float


def weld_profile(length: float, speed: float, ramp: float, dt: float) -> WeldProfile:
    """Travel ``length`` (m) at ``speed`` (m/s) with smooth ramps of ``ramp`` s at both ends.

    During a ramp v = speed * smoothstep5(tau), so each ramp covers speed * ramp / 2; the speed
    is constant in between. If the seam is shorter than one ramp length the ramps shorten.
    """
    if length <= 0.0 or speed <= 0.0:
        raise ValueError("weld length and speed must be positive")
    ramp = min(ramp, length / speed)
    # total = ramp + length / speed, rounded up to whole samples by lengthening the ramps
    steps = int(np.ceil((ramp + length / speed) / dt - 1e-9))
    total = steps * dt
    ramp = min(total - length / speed, length / speed)
    t_const = total - 2.0 * ramp
    n = steps + 1
    t = np.arange(n) * dt
    s = np.empty(n)
    v = np.empty(n)
    if ramp > 0.0:
        up = t < ramp
        tau = t[up] / ramp
        s[up] = speed * ramp * (2.5 * tau ** 4 - 3.0 * tau ** 5 + tau ** 6)
        v[up] = speed * smoothstep5(tau)[0]
        down = t > ramp + t_const
        tau = (total - t[down]) / ramp
        s[down] = length - speed * ramp * (2.5 * tau ** 4 - 3.0 * tau ** 5 + tau ** 6)
        v[down] = speed * smoothstep5(tau)[0]
        mid = ~(up | down)
    else:
        mid = np.ones(n, dtype=bool)
    s[mid] = speed * ramp / 2.0 + speed * (t[mid] - ramp)
    v[mid] = speed
    return WeldProfile(t=t, s=np.clip(s, 0.0, length), v=v, speed=speed, ramp=ramp,
                       constant_from=ramp, constant_to=ramp + t_const)
