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


def stability(bc: str, n_prime: int, n_contacts: int) -> str:
    """'isostatic' (N_c = N_d), 'hypostatic' (N_c < N_d) or 'hyperstatic' (N_c > N_d)."""
    nd = n_dof(bc, n_prime)
    if n_contacts == nd:
        return "isostatic"
    return "hypostatic" if n_contacts < nd else "hyperstatic"
