"""Sweeps, tolerance studies and placement searches of a scene, run on Dask (``dualweld sweep``).

A sweep file names a base scene and what varies, by dotted scene key (``spec``); every case is
resolved into a scene TOML of its own (``scenetoml``, ``cases``) whose hash is its id and cache
key; the cases run in-process on Dask workers through ``pipeline.run`` with one thread each
(``worker``, ``engine``); ``results`` writes results.csv, summary.md and the plots; ``search``
is the placement search of the two-robot cell (formerly scripts/place_seam.py).
"""
