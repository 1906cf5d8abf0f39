"""Energy, forces, virial stress and the analytic Hessian of a `Cell` (paper Eqs. 1-6).

    U = sum_pp U_pp + sum_pb U_pb + sum_bb U_bb
    Sigma_ab = (1/A) sum over interactions f_a r_b      (positive = compressive; docs/model.md)
    p = (Sigma_xx + Sigma_yy)/2 of the granular (pp + pb) part,   Sigma = -Sigma_xy.

`forces` is the hot kernel FIRE calls: one compiled function, branching only on what the arrays of
the cell hold (no wall terms for pbc, no spring terms when there are no springs).  Stress and
Hessian are built from interaction lists, only when asked for.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import njit

from .pairs import (
    central_hessian,
    central_stress,
    pp_forces_cells,
    pp_forces_pbc,
    pp_list_cells,
    pp_list_pbc,
)
from .springs import bb_forces, bb_list
from .walls import pb_forces, pb_list, segment_hessian


@njit(cache=True)
def forces(x, radii, lattice, cell_start, cell_verts, springs, rest, eps, periodic, n, F):
    """Fill F = -dU/dx; return (U, granular virial trace sum_{pp,pb} f.r, spring virial trace)."""
    F[:] = 0.0
    if periodic:
        U, W = pp_forces_pbc(x, radii, lattice, eps[0], F)
    else:
        U, W = pp_forces_cells(x, radii, cell_start, eps[0], F)
    if len(cell_verts) > 0:
        u, w = pb_forces(x, radii, cell_start, cell_verts, n, eps[1], F)
        U += u
        W += w
    Wb = 0.0
    if len(springs) > 0:
        u, Wb = bb_forces(x, springs, rest, n, eps[2], F)
        U += u
    return U, W, Wb


@njit(cache=True)
def polygon_area(x, cell_verts, n):
    """Sum of the shoelace areas of the cells (walled cells)."""
    A = 0.0
    for c in range(len(cell_verts)):
        s = 0.0
        for i in range(4):
            a = n + cell_verts[c, i]
            b = n + cell_verts[c, (i + 1) % 4]
            s += x[2 * a] * x[2 * b + 1] - x[2 * b] * x[2 * a + 1]
        A += 0.5 * abs(s)
    return A


def energy_forces(cell, x=None):
    """(U, F) of a cell; F over every DOF (clamped ones included)."""
    x = cell.x if x is None else x
    F = np.zeros_like(x)
    U, _, _ = forces(x, *cell.kernel_args(), F)
    return U, F


def energy(cell, x=None) -> float:
    return energy_forces(cell, x)[0]


@dataclass
class Interactions:
    """Every interaction within ``margin`` of touching (margin 0: the overlapping ones).

    pp: ``pp_ij`` disk pairs, ``pp_geo`` (dx, dy, sigma), ``pp_img`` lattice image of k seen by j.
    pb: ``pb_jab`` (disk, vertex a, vertex b) as DOF blocks, ``pb_geo`` (dx, dy, R) with (dx, dy)
        from the contact point to the disk centre, ``pb_wall`` = 4 c + i, ``pb_kind`` 0 interior,
        1/2 corner at a/b.
    bb: ``bb_blocks``, ``bb_geo`` (dx, dy, L0), every spring.
    """
    pp_ij: np.ndarray
    pp_geo: np.ndarray
    pp_img: np.ndarray
    pb_jab: np.ndarray
    pb_geo: np.ndarray
    pb_wall: np.ndarray
    pb_kind: np.ndarray
    bb_blocks: np.ndarray
    bb_geo: np.ndarray

    def without(self, disks) -> "Interactions":
        """The interactions that involve none of ``disks`` (e.g. the rattlers, which are not part of the
        packing: a rattler resting on a neighbour at the minimizer's residual overlap must add no
        stiffness to it); the springs are kept."""
        drop = np.asarray(sorted(disks), dtype=np.int64)
        if not len(drop):
            return self
        pp = ~(np.isin(self.pp_ij[:, 0], drop) | np.isin(self.pp_ij[:, 1], drop))
        pb = ~np.isin(self.pb_jab[:, 0], drop)
        return Interactions(self.pp_ij[pp], self.pp_geo[pp], self.pp_img[pp], self.pb_jab[pb], self.pb_geo[pb],
                            self.pb_wall[pb], self.pb_kind[pb], self.bb_blocks, self.bb_geo)


def interactions(cell, margin: float = 0.0, x=None) -> Interactions:
    x = cell.x if x is None else x
    if cell.periodic:
        ij, geo, img = pp_list_pbc(x, cell.radii, cell.lattice, margin)
    else:
        ij, geo, img = pp_list_cells(x, cell.radii, cell.cell_start, margin)
    if len(cell.cell_verts):
        jab, pgeo, wall, kind = pb_list(x, cell.radii, cell.cell_start, cell.cell_verts, cell.n, margin)
    else:
        jab, pgeo = np.zeros((0, 3), np.int64), np.zeros((0, 3))
        wall, kind = np.zeros(0, np.int64), np.zeros(0, np.int64)
    bblk, bgeo = bb_list(x, cell.springs, cell.rest, cell.n)
    return Interactions(ij, geo, img, jab, pgeo, wall, kind, bblk, bgeo)


def stress_terms(cell, x=None):
    """Virial stress tensors (2x2, divided by the current area) of the pp, pb and bb terms."""
    x = cell.x if x is None else x
    it = interactions(cell, 0.0, x)
    A = _area(cell, x)
    out = {}
    for name, geo, eps, two in (("pp", it.pp_geo, cell.eps_pp, False), ("pb", it.pb_geo, cell.eps_pb, False),
                                ("bb", it.bb_geo, cell.eps_bb, True)):
        S = np.zeros((2, 2))
        central_stress(geo, eps, two, S)
        out[name] = S / A
    return out


def _area(cell, x):
    if cell.periodic:
        return abs(np.linalg.det(cell.lattice))
    return polygon_area(x, cell.cell_verts, cell.n)


def stress(cell, x=None, granular_only: bool = False) -> np.ndarray:
    """Total virial stress (pp + pb + bb), or the granular pp + pb part."""
    t = stress_terms(cell, x)
    S = t["pp"] + t["pb"]
    return S if granular_only else S + t["bb"]


def stresses(cell, x=None) -> dict:
    """From one interaction list: the granular stress (pp + pb) and the total one (with the bb
    springs), and their pressures p = (Sigma_xx + Sigma_yy)/2 (docs/model.md): keys ``granular``,
    ``total`` (2x2), ``pressure`` (granular, the one protocols target) and ``pressure_total``."""
    t = stress_terms(cell, x)
    g = t["pp"] + t["pb"]
    tot = g + t["bb"]
    return {"granular": g, "total": tot, "pressure": 0.5 * float(g[0, 0] + g[1, 1]),
            "pressure_total": 0.5 * float(tot[0, 0] + tot[1, 1])}


def pressure(cell, x=None) -> float:
    """Granular pressure p = (Sigma_xx + Sigma_yy)/2 of the pp + pb terms (docs/model.md; `stresses`)."""
    return stresses(cell, x)["pressure"]


def hessian(cell, x=None, free_only: bool = True, sparse: bool = False, it: Interactions | None = None):
    """The dynamical matrix d2U/dx dx (unit masses), over the free DOFs by default.

    Dense numpy array, or scipy.sparse CSR with ``sparse=True`` (assemblies of many cells).
    """
    x = cell.x if x is None else x
    it = interactions(cell, 0.0, x) if it is None else it
    n = cell.n
    # corner disk-wall contacts are central pairs between the disk and one vertex
    corner = it.pb_kind > 0
    cb = np.empty((int(corner.sum()), 2), dtype=np.int64)
    cb[:, 0] = it.pb_jab[corner, 0]
    cb[:, 1] = np.where(it.pb_kind[corner] == 1, it.pb_jab[corner, 1], it.pb_jab[corner, 2])
    cap = 16 * (len(it.pp_geo) + len(cb) + len(it.bb_geo)) + 36 * int((~corner).sum())
    rows = np.empty(cap, np.int64)
    cols = np.empty(cap, np.int64)
    vals = np.empty(cap)
    q = central_hessian(it.pp_ij, it.pp_geo, cell.eps_pp, False, rows, cols, vals, 0)
    q += central_hessian(cb, it.pb_geo[corner], cell.eps_pb, False, rows, cols, vals, q)
    q += central_hessian(it.bb_blocks, it.bb_geo, cell.eps_bb, True, rows, cols, vals, q)
    q += segment_hessian(x, it.pb_jab, it.pb_geo, it.pb_kind, cell.eps_pb, rows, cols, vals, q)
    nd = 2 * (n + cell.nv)
    H = sp.coo_matrix((vals[:q], (rows[:q], cols[:q])), shape=(nd, nd)).tocsr()
    if free_only:
        idx = np.flatnonzero(cell.free)
        H = H[idx][:, idx]
    return H if sparse else H.toarray()
