"""``[weave]``, read the same in every cell (planning/weave.py): shape, amplitude, wavelength or
frequency, left / centre / right dwell; None without the table."""
from __future__ import annotations

from ..planning.weave import (AMPLITUDE_MM, DWELL_S, FREQUENCY_HZ, SHAPES, WAVELENGTH_MM,
                              WeaveSpec)
from .reader import SceneReader

#: the keys of [weave]
WEAVE_KEYS = {"shape", "amplitude_mm", "wavelength_mm", "frequency_hz", "dwell_left_s",
              "dwell_centre_s", "dwell_right_s"}


def read_weave(r: SceneReader, table: str = "weave", wv: dict | None = None
               ) -> WeaveSpec | None:
    """``[weave]`` as a WeaveSpec (SI), or None if the scene has no such table; with ``wv``,
    that dict read as table ``table`` (e.g. a pass's ``[passes.weave]``)."""
    if wv is None:
        if "weave" not in r.data:
            return None
        wv = r.table("weave")
    else:
        r.check_keys(table, wv, WEAVE_KEYS)
    shape = r.choice(table, wv, "shape", "zigzag", sorted(SHAPES), "shape")
    if ("wavelength_mm" in wv) == ("frequency_hz" in wv):
        raise r.fail(table, "give exactly one of wavelength_mm and frequency_hz",
                     "wavelength_mm" if "wavelength_mm" in wv else None)
    return WeaveSpec(
        shape=shape,
        amplitude=r.number(table, wv, "amplitude_mm", lo=AMPLITUDE_MM[0],
                           hi=AMPLITUDE_MM[1]) * 1e-3,
        wavelength=r.number(table, wv, "wavelength_mm", lo=WAVELENGTH_MM[0],
                            hi=WAVELENGTH_MM[1]) * 1e-3 if "wavelength_mm" in wv else None,
        frequency=r.number(table, wv, "frequency_hz", lo=FREQUENCY_HZ[0], hi=FREQUENCY_HZ[1])
        if "frequency_hz" in wv else None,
        dwell_left=r.number(table, wv, "dwell_left_s", 0.0, lo=DWELL_S[0], hi=DWELL_S[1]),
        dwell_centre=r.number(table, wv, "dwell_centre_s", 0.0, lo=DWELL_S[0], hi=DWELL_S[1]),
        dwell_right=r.number(table, wv, "dwell_right_s", 0.0, lo=DWELL_S[0], hi=DWELL_S[1]))
