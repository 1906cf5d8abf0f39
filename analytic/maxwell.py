"""Maxwell counting of the degrees of freedom N_d of a single cell (paper Appendix A).

    pbc:         N_d = 2 N' - 2 + 1                      (2 translations, +1 size DOF)
    fxw, flw:    N_d = 2 N' + 2 N_v - N_B - 3 + 1        (rigid body -3, +1 size DOF)
                 N_v = 4 vertices; N_B = 4 (flw: four spring lengths) or 5 (fxw: lengths + one angle)

so fxw: N_d = 2N' + 1 and flw: N_d = 2N' + 2.  N' = N - N_r counts the non-rattler disks.  These are
the one source of truth for enumjam's classifier (`enumjam.contacts`).
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

Np, Nv, NB = sp.symbols("N' N_v N_B", integer=True, nonnegative=True)

N_B = {"fxw": 5, "flw": 4}
N_V = 4


def n_dof_symbolic(bc: str) -> sp.Expr:
    """N_d as a sympy expression in N', N_v and N_B."""
    if bc == "pbc":
        return 2 * Np - 2 + 1
    if bc in ("fxw", "flw"):
        return 2 * Np + 2 * Nv - NB - 3 + 1
    raise ValueError(f"unknown boundary {bc!r}")


@lru_cache(maxsize=None)
def n_dof(bc: str, n_prime: int) -> int:
    """N_d for a cell with ``n_prime`` non-rattler disks."""
    expr = n_dof_symbolic(bc)
    if bc == "pbc":
        return int(expr.subs(Np, n_prime))
    return int(expr.subs({Np: n_prime, Nv: N_V, NB: N_B[bc]}))


#: the pieces of the count (Appendix A): positions of the non-rattler disks, wall vertices, wall
#: constraints, rigid-body motions, and the size degree of freedom (fixed diameter ratio)
def components(bc: str) -> dict:
    """Symbolic pieces of the Maxwell count for one cell: {name: contribution}.

    pbc: 2N' disk coordinates, -2 rigid translations (no vertices, no walls), +1 size.
    fxw, flw: 2N' disk coordinates, 2N_v vertex coordinates, -N_B wall constraints (flw: the four
    spring lengths; fxw: the four lengths and one angle, which with the lengths fixes the shape),
    -3 rigid-body motions (two translations, one rotation), +1 size.
    """
    if bc == "pbc":
        return {"disks": 2 * Np, "vertices": sp.Integer(0), "wall_constraints": sp.Integer(0),
                "rigid_body": sp.Integer(-2), "size": sp.Integer(1)}
    if bc in ("fxw", "flw"):
        return {"disks": 2 * Np, "vertices": 2 * Nv, "wall_constraints": -NB,
                "rigid_body": sp.Integer(-3), "size": sp.Integer(1)}
    raise ValueError(f"unknown boundary {bc!r}")


def n_dof_from_components(bc: str, substitute: bool = True) -> sp.Expr:
    """Sum of `components`; with ``substitute`` N_v = 4 and N_B of the boundary are inserted, giving
    pbc 2N' - 1, fxw 2N' + 1, flw 2N' + 2 (the closed forms of Appendix A)."""
    expr = sum(components(bc).values())
    if substitute and bc in N_B:
        expr = expr.subs({Nv: N_V, NB: N_B[bc]})
    return sp.expand(expr)


def stability(bc: str, n_prime: int, n_contacts: int) -> str:
    """'isostatic' (N_c = N_d), 'hypostatic' (N_c < N_d) or 'hyperstatic' (N_c > N_d)."""
    nd = n_dof(bc, n_prime)
    if n_contacts == nd:
        return "isostatic"
    return "hypostatic" if n_contacts < nd else "hyperstatic"
