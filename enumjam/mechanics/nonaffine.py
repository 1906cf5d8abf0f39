"""The non-affine measure of walled cells and assemblies (paper Eq. d2min, after Falk and Langer).

For each cell, r0_i and r_i are its vertex i minus the centroid of its four vertices before and
after the strain gamma (both in the frame rotated by theta).  The best-fit deformation gradient is

    F = X Y^-1,      X = sum_i r_i r0_i^T,      Y = sum_i r0_i r0_i^T,

and the measure reported is F_xy - gamma: zero when the cell's walls follow the imposed simple shear
x += gamma y.  With every vertex clamped it vanishes identically; in an assembly the inner vertices
move non-affinely.  ``nonaffine_linear`` evaluates it on the displacement field of linear response
(`Elastic.displacement`), which is exactly linear in gamma.
"""
from __future__ import annotations

import numpy as np

from ..cell import Cell
from .elastic import Elastic, rotation


def falk_langer(r0: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Best-fit deformation F = X Y^-1 of the point offsets r0 -> r (arrays (k, 2))."""
    X = r.T @ r0
    Y = r0.T @ r0
    return X @ np.linalg.inv(Y)


def cell_vertex_offsets(cell: Cell, verts: np.ndarray | None = None) -> np.ndarray:
    """(C, 4, 2): each cell's vertices minus the centroid of its four vertices."""
    v = cell.verts if verts is None else verts
    q = v[cell.cell_verts]
    return q - q.mean(axis=1, keepdims=True)


def nonaffine(cell: Cell, verts0: np.ndarray, verts: np.ndarray, gamma: float) -> np.ndarray:
    """F_xy - gamma of every cell between the vertex positions verts0 and verts (same frame)."""
    r0 = cell_vertex_offsets(cell, verts0)
    r = cell_vertex_offsets(cell, verts)
    return np.array([falk_langer(r0[c], r[c])[0, 1] - gamma for c in range(cell.n_cells)])


def nonaffine_linear(cell: Cell, el: Elastic, theta: float, gammas) -> np.ndarray:
    """(steps, C): F_xy - gamma predicted by linear response at each gamma, in the frame rotated by theta.

    ``el`` is the `elastic` result of ``cell`` (unrotated); the displacement at strain gamma is
    gamma * response @ vec(M_theta), and the vertex positions are rotated clockwise by theta.
    """
    R = rotation(theta)
    n2 = 2 * cell.n
    v0 = cell.verts @ R.T
    out = []
    for g in np.atleast_1d(gammas):
        d = el.displacement(theta, g)[n2:].reshape(-1, 2)
        out.append(nonaffine(cell, v0, (cell.verts + d) @ R.T, g))
    return np.array(out)
