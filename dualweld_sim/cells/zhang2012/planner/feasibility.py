"""Whether a scene's own placement can plan at all, by kinematics alone (``scene check``): the
planner's first steps (r1's branch at the spot, r2's tracks of the arcs) without the clearance
probe, the model or the simulation. Its own module so that the cell does not import the
placement search (which builds the cell's model)."""
from __future__ import annotations

from .context import pass_context
from .failure import r1_failure, r2_failure
from .tracks import choose_r1_branch, r2_track_options


def placement_problem(sc) -> str | None:
    """What keeps the scene's own placement from a pass, by kinematics alone (the planner's
    first steps without the clearance probe: no model, no simulation): the torch robot cannot
    hold the torch at the spot, or the part robot has no continuous track of some arc. One
    line, or None when both are fine (a run can still fail on clearance or speed)."""
    if getattr(sc, "passes", ()):  # [[passes]]: each pass's own scene, in order
        from .passes import pass_scene

        for p in sc.passes:
            why = placement_problem(pass_scene(sc, p))
            if why is not None:
                return f"pass {p.name}: {why}"
        return None
    arm, arm2 = sc.arms
    ctx = pass_context(sc, arm, arm2)
    r1 = choose_r1_branch(ctx, arm, None, arm2)
    if r1 is None:
        return r1_failure(ctx, arm).detail
    if len(r2_track_options(ctx, arm2, None, r1.q[-1])) < len(ctx.arcs):
        f, _ = r2_failure(ctx, arm2, sc.seam_index)
        return f"planning stops at {f.time:.2f} s of welding ({f.segment}, {f.cause}): {f.detail}"
    return None
