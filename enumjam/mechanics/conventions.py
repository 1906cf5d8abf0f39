"""The paper's spring-stress convention, beside the signed one of docs/model.md (flw cells).

Paper Eq. (stress_bb): Sigma^bb = (1/A) sum_i f_i (x) r_i with r_i "the vector with the same length as
wall i pointing in the same direction as f_i", so every spring term is |f_i| L_i n_i n_i^T: compressive
whether the spring is compressed or stretched.  docs/model.md takes the signed branch vector
r_i - r_{i+1}, the one for which Sigma = -(1/A) dU/d(strain); a stretched spring's term is then tensile.
The two differ only in the sign of the stretched springs' terms:  T^paper_s = |T_s| = sgn(s) T_s.

With every vertex clamped (docs/model.md protocols 2, 3) the springs deform affinely under simple shear,
F = I + gamma M_theta, and no spring touches a free DOF, so spring s adds to G(theta) exactly

    g_s(theta) = (1/A) (M_theta d_s)^T K_s (M_theta d_s),   K_s = U'' n n^T + (U'/r)(I - n n^T),

and the shear modulus the paper's convention measures is

    G_paper(theta) = G(theta) - 2 sum_{s stretched} g_s(theta).

`spring_terms_paper_literal` evaluates the paper's formula as printed, for the finite-difference check
in tests/test_mechanics.py.
"""
from __future__ import annotations

import numpy as np

from .. import potentials as P
from ..potentials.pairs import central_blocks, central_terms
from .elastic import shear_gradient


def spring_shear_moduli(cell, thetas) -> np.ndarray:
    """g_s(theta) for every spring s: array (n_springs, n_theta)."""
    it = P.interactions(cell)
    A = cell.area()
    out = np.zeros((len(it.bb_geo), len(np.atleast_1d(thetas))))
    K = central_blocks(np.ascontiguousarray(it.bb_geo, dtype=float), cell.eps_bb, True)
    for s, (dx, dy, _) in enumerate(it.bb_geo):
        for t, th in enumerate(np.atleast_1d(thetas)):
            v = shear_gradient(th) @ np.array([dx, dy])
            out[s, t] = v @ K[s] @ v / A
    return out


def stretched(cell) -> np.ndarray:
    """Which springs are longer than their rest length."""
    it = P.interactions(cell)
    return np.hypot(it.bb_geo[:, 0], it.bb_geo[:, 1]) > it.bb_geo[:, 2]


def paper_G(cell, thetas, G) -> np.ndarray:
    """G(theta) under the paper's unsigned spring stress, from the signed-convention G(theta) of the same state."""
    if not len(cell.springs):
        return np.asarray(G, dtype=float)
    g = spring_shear_moduli(cell, thetas)
    return np.asarray(G, dtype=float) - 2.0 * g[stretched(cell)].sum(axis=0)


def spring_terms_paper_literal(cell) -> np.ndarray:
    """Sigma^bb of paper Eq. (stress_bb) as printed: (1/A) sum_i f_i (x) r_i, r_i along f_i, |r_i| = L_i."""
    it = P.interactions(cell)
    S = np.zeros((2, 2))
    for dx, dy, L0 in it.bb_geo:
        _, du, _, r = central_terms(dx, dy, L0, cell.eps_bb, True)
        f = -du * np.array([dx, dy]) / r            # force on the first vertex of the spring
        nf = np.linalg.norm(f)
        if nf > 0:
            S += np.outer(f, r * f / nf)
    return S / cell.area()
