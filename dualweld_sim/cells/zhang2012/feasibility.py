"""Whether a two-robot scene's own placement can plan, by kinematics alone (``scene check``):
the planner's first steps (``planner.plan_pass``) without the clearance probe, no MuJoCo model,
no simulation."""
from __future__ import annotations


def placement_problem(sc) -> str | None:
    """What keeps the scene's own placement from a pass, by kinematics alone (the planner's
    first steps without the clearance probe: no model, no simulation): the torch robot cannot
    hold the torch at the spot, or the part robot has no continuous track of some arc. One
    line, or None when both are fine (a run can still fail on clearance or speed)."""
    from .planner import choose_r1_branch, pass_context, r2_track_options
    from .planner.failure import r1_failure, r2_failure

    arm, arm2 = sc.arms
    ctx = pass_context(sc, arm, arm2)
    r1 = choose_r1_branch(ctx, arm, None, arm2)
    if r1 is None:
        return r1_failure(ctx, arm).detail
    if len(r2_track_options(ctx, arm2, None, r1.q[-1])) < len(ctx.arcs):
        f, _ = r2_failure(ctx, arm2, sc.seam_index)
        return f"planning stops at {f.time:.2f} s of welding ({f.segment}, {f.cause}): {f.detail}"
    return None
