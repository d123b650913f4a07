"""The layers of a multi-pass plan as the checks, the report, the MP4 and the view read them.

A multi-pass plan (``[[passes]]``, scenefile/passes.py) welds the seam several times, each pass
offset in the seam frame and with its own torch angles. ``Plan.passes`` is then a
:class:`PassLayout`; a single-pass plan has none.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: one colour per pass (RGBA in [0, 1]), cycled: the MP4's and the view's beads
PASS_RGBA = ((1.0, 0.55, 0.1, 1.0), (0.2, 0.65, 1.0, 1.0), (0.3, 0.85, 0.35, 1.0),
             (0.9, 0.3, 0.75, 1.0), (0.95, 0.9, 0.2, 1.0), (0.6, 0.45, 1.0, 1.0))


def pass_rgba(k: int) -> tuple[float, float, float, float]:
    """The bead colour of pass k (0-based)."""
    return PASS_RGBA[k % len(PASS_RGBA)]


@dataclass(frozen=True)
class PassLayout:
    """Per pass (P) and per seam sample of the plan (M, the order of ``Plan.seam_p``).

    names (P,) pass names; offsets (P, 2) m the scene's lateral and vertical offset; angles
    (P, 2) rad the work and travel angle planned (the scene's plus the pass's shift); axis_S
    (P, 3) the torch axis in the seam frame; lateral_S (P, 3) the unit direction across the
    groove in the seam frame (``planning.weave.lateral_in_seam_frame``). pass_of (M,) the pass of
    each seam sample; seam_p / seam_t / seam_n (M, 3) the seam itself at that sample (the seam
    model at the sample's arc length, no offset, no weave) in the work frame; weave (M, 2) m the
    weave planned there, along the seam's tangent (x) and across the groove (y; 0 without a
    weave).
    """

    names: tuple[str, ...]
    offsets: np.ndarray
    angles: np.ndarray
    axis_S: np.ndarray
    lateral_S: np.ndarray
    pass_of: np.ndarray
    seam_p: np.ndarray
    seam_t: np.ndarray
    seam_n: np.ndarray
    weave: np.ndarray

    def seam_axis(self, idx: np.ndarray) -> np.ndarray:
        """The set torch axis in the seam frame (K, 3) at seam samples idx (K,)."""
        return self.axis_S[self.pass_of[np.asarray(idx, dtype=int)]]
