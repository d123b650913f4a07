"""Time laws: smooth weld-speed profiles along a seam and rest-to-rest joint moves.

Every profile is C2 (position, velocity and acceleration continuous) and starts and ends at rest,
so joining segments at rest never makes a velocity or acceleration jump (the flaw of Zhang &
Ouyang's Figs. 16-17). Times in s, lengths in m, angles in rad.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
