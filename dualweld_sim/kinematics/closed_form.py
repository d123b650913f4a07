"""The closed-form IK solvers of 6R modified-DH chains, behind one interface with a registry.

Each solver takes a :class:`~dualweld_sim.kinematics.dh.DHChain` whose layout it accepts
(``check`` raises ValueError naming what does not fit) and returns every solution of a batch of
flange poses: ``solve(chain, T (..., 4, 4), free_ref) -> q (..., 8, 6), reachable (..., 8)``.
``free_joint`` is the joint left free at the solver's wrist singularity; ``free_ref`` gives its
value there (joint value, rad). :func:`select` picks the first solver (in registration order)
that accepts a chain; :func:`reasons` says why each refuses one.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import ik_offset_wrist, ik_spherical
from .dh import DHChain


@dataclass(frozen=True)
class ClosedFormSolver:
    """One closed-form IK method for a family of chain layouts."""

    name: str
    #: what ``scene check`` prints, e.g. "closed form, all 8 branches (spherical wrist)"
    description: str
    #: the joint free at the wrist singularity (0-based)
    free_joint: int
    check: Callable[[DHChain], None]
    solve: Callable[[DHChain, np.ndarray, np.ndarray | float], tuple[np.ndarray, np.ndarray]]


_SOLVERS: dict[str, ClosedFormSolver] = {}


def register(solver: ClosedFormSolver) -> None:
    """Add (or replace) a solver; :func:`select` tries solvers in registration order."""
    _SOLVERS[solver.name] = solver


register(ClosedFormSolver(
    name="spherical",
    description="closed form, all 8 branches (ortho-parallel arm, spherical wrist)",
    free_joint=3, check=ik_spherical.check_layout, solve=ik_spherical.ik_all))
register(ClosedFormSolver(
    name="offset_wrist",
    description="closed form, all 8 branches (UR-type offset wrist, Hawkins 2013)",
    free_joint=ik_offset_wrist.FREE_JOINT, check=ik_offset_wrist.check_layout,
    solve=ik_offset_wrist.ik_all))


def names() -> list[str]:
    """Registered solver names, in the order :func:`select` tries them."""
    return list(_SOLVERS)


def get(name: str) -> ClosedFormSolver:
    """The solver registered as ``name`` (KeyError otherwise)."""
    return _SOLVERS[name]


def reasons(chain: DHChain) -> dict[str, str | None]:
    """Per solver: None if it accepts ``chain``, else why not."""
    out: dict[str, str | None] = {}
    for name, s in _SOLVERS.items():
        try:
            s.check(chain)
            out[name] = None
        except ValueError as exc:
            out[name] = str(exc)
    return out


def select(chain: DHChain) -> ClosedFormSolver:
    """The first solver that accepts ``chain``; ValueError listing every solver's reason."""
    why = reasons(chain)
    for name, r in why.items():
        if r is None:
            return _SOLVERS[name]
    raise ValueError("; ".join(why.values()))
