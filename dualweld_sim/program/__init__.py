"""Robot programs for the controllers (issue 14): the run's plan reduced to a few targets,
written in each controller's language (a dialect registry: ``program.registry``), read back by a
reader that shares nothing with the writer and re-simulated (``program.check``).

``write_run_outputs`` is the one call ``outputs.write_run`` makes: ``plan.json`` (what export
and check need of the run) and ``program/<dialect>/...``.
"""
from __future__ import annotations

from typing import Any


def write_run_outputs(rec: Any, stage: Any) -> None:
    """Write plan.json and, unless ``[export] write = false``, program/ into the staged run
    (``stage.path``); the program is built from the staged trajectory.csv and seam.csv, so a
    later ``dualweld export`` of the run writes the same files."""
    from . import cells
    from .export import write_programs
    from .runinfo import load_run, plan_info, write_plan_json

    if not cells.supported(rec.kind.name):
        return
    write_plan_json(stage.path("plan.json"), plan_info(rec.scene, rec.kind.name, rec.plan,
                                                       rec.joints))
    if rec.scene.export.write:
        run = load_run(stage.path("plan.json").parent)
        write_programs(run, lambda name: stage.path(f"program/{name}"))
