"""Tuning of our converged law, and its damping rule."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class OurLawOptions:
    """Tuning of ``our_law`` and ``follow``.

    ``tol_pos`` (m) and ``tol_axis`` (rad): convergence of every sample. ``max_iter``: Newton
    iterations allowed per sample before ``ClikNotConverged``. Damping: ``lambda_max``
    (m) reached when the smallest singular value of the (row-scaled) task Jacobian falls to 0,
    none above ``sigma_min`` (m). ``axis_length`` (m) scales the axis rows to metres for the
    damping. ``k_limits`` (rad/s per unit gradient): joint-limit avoidance speed.
    ``downhand_gain`` (0..1): fraction of the downhand error removed per Newton iteration.
    ``extrapolation``: order of the polynomial through the last converged samples that gives
    each sample's initial guess (0: the previous sample; 1: linear; 2: quadratic).
    """

    tol_pos: float = 1e-9
    tol_axis: float = 1e-9
    max_iter: int = 30
    sigma_min: float = 0.05
    lambda_max: float = 0.05
    axis_length: float = 0.475
    k_limits: float = 2.0
    downhand_gain: float = 1.0
    extrapolation: int = 2


def damping2(smin: float, opts: OurLawOptions) -> float:
    """lambda^2 (m^2) of the damped pseudo-inverse for a smallest singular value smin: 0 above
    ``sigma_min``, rising to ``lambda_max^2`` at smin = 0."""
    if smin < opts.sigma_min:
        return opts.lambda_max ** 2 * (1.0 - (smin / opts.sigma_min) ** 2)
    return 0.0
