"""Closed-loop inverse kinematics of a redundant robot + positioner chain (My et al., eq. 13).

Joint order: ``q = [robot joints..., positioner joints...]`` -- for the FD-V8 cell J1..J6 then
the positioner angle (Table I's q7; the paper's text numbers the positioner first, its table
last: we follow the table). All tasks live in the positioner table frame W (x along the
positioner axis), metres and radians. The chain is any :class:`chain.RedundantChain`.

One module per job (import from them; this package re-exports nothing):

* :mod:`.chain` -- the chain protocol the solver needs (``robots.fdv8.RedundantCell`` fits it);
* :mod:`.targets` -- torch frames, task targets of a sample or a seam;
* :mod:`.paper_law` -- eq. (13) as published (position-only, pseudo-inverse, Kp, fixed step);
* :mod:`.our_law` -- our default: the 5-D task converged at every sample, downhand and joint
  limits in the null space; its parts :mod:`.options`, :mod:`.tasks` (downhand, limits),
  :mod:`.newton` (the reference step), :mod:`.fast_step` (the same step on floats),
  :mod:`.converge` (one sample), :mod:`.start` (start solving), :mod:`.follow` (any targets);
* :mod:`.results` -- a solved pass and its measurement.
"""
