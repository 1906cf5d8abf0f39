"""Linear response of a relaxed cell: the relaxed modulus tensor D, the Green-strain stiffness C(0)
and the shear modulus G(theta) (paper Methods and Appendix B; docs/model.md protocol 3).

Conventions (docs/mechanics.md):

* Deformation x -> c + F (x - c), F = I + eps, applied to disks, vertices and, for ``pbc``, the
  lattice.  ``eps`` has the 4 components (xx, xy, yx, yy), index i = 2a + b for eps_ab = e_a e_b^T.
* W(eps) = min over the free DOFs of U at the deformed clamped boundary.  Its Hessian at eps = 0 is

      D_ij = (M_i x)^T H (M_j x)  -  Xi_i^T H_ff^+ Xi_j,      Xi_i = H[free, :] M_i x          (1)

  (affine minus non-affine term; rattlers removed, rigid-body zero modes projected out).  For
  ``pbc`` the image shifts deform with the lattice, so the affine term and Xi are summed per contact:
  sum_c (M_i d_c)^T K_c (M_j d_c),  K_c = U'' n n^T + (U'/r)(I - n n^T).
* Simple shear by gamma after a clockwise rotation Q(theta) is F = Q^T (I + gamma e_x e_y^T) Q,
  linear in gamma, so exactly  G(theta) = M_theta : D : M_theta / A,  M_theta = Q^T e_x e_y^T Q.   (2)
* U is rotation invariant, so W = w(E) with E = (F^T F - I)/2 and
      D_abcd = C^E_abcd + delta_ac S_bd,     S = dw/dE = -A Sigma  (Sigma the total virial stress,
  positive compressive).  C(0) = C^E / A in Voigt order (xx, yy, xy) with engineering shear
  (strain vector (E_xx, E_yy, 2 E_xy)).  It rotates exactly as the paper's Appendix B,
  C(theta) = R^T(theta) C(0) R(theta), and                                                     (3)
      G(theta) = C_33(theta) - Sigma'_yy(theta),  Sigma' = Q Sigma Q^T  (the prestress term).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import potentials as P
from ..cell import Cell
from ..contacts import EIG_TOL, analyze, complement, rigid_modes
from ..errors import EnumjamError
from ..potentials.pairs import central_blocks
from .solve import SPARSE_DOFS, ReducedSolver

# the four unit displacement gradients e_a e_b^T, i = 2a + b
UNIT_GRADIENTS = np.array([[[1.0, 0.0], [0.0, 0.0]], [[0.0, 1.0], [0.0, 0.0]],
                           [[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [0.0, 1.0]]])
VOIGT = ((0, 0), (1, 1), (0, 1))   # xx, yy, xy


# ------------------------------------------------------------------ preparing a cell
def strip_rattlers(cell: Cell, rattlers=None, allow_loaded: bool = False) -> Cell:
    """A copy of a cell or an assembly without its rattler disks (docs/model.md: N' = N - N_r).

    ``cell_start`` is recounted per cell, so an assembly keeps its cells.  A rattler that overlaps
    something above the contact-force floor carries load (a chain between two walls): the state is
    not a packing and the moduli of the stripped cell would be wrong, so it is refused with an
    `EnumjamError` unless ``allow_loaded`` (with ``rattlers`` given, the caller vouches for them).
    """
    if rattlers is None:
        net = analyze(cell, with_hessian=False)
        rattlers = net.rattlers
        if net.loaded_rattlers and not allow_loaded:
            raise EnumjamError(f"rattler disk(s) {net.loaded_rattlers} carry load (a force chain, not a "
                               f"packing): refusing to strip them")
    c = cell.copy()
    if not len(rattlers):
        return c
    drop = np.zeros(cell.n, dtype=bool)
    drop[np.asarray(rattlers, dtype=int)] = True
    keep = np.flatnonzero(~drop)
    free_v = cell.free[2 * cell.n:]
    c.radii = cell.radii[keep].copy()
    c.pos = np.ascontiguousarray(cell.pos[keep])
    kept = [int((~drop[a:b]).sum()) for a, b in zip(cell.cell_start[:-1], cell.cell_start[1:])]
    c.cell_start = np.concatenate([[0], np.cumsum(kept)]).astype(np.int64)
    c.free = np.concatenate([cell.free[:2 * cell.n].reshape(-1, 2)[keep].ravel(), free_v])
    return c


def mechanics_cell(cell: Cell, rattlers=None, clamp: bool | None = None) -> Cell:
    """The cell that shear and linear response act on: rattlers removed (loaded ones refused, see
    `strip_rattlers`), disks free, and every vertex clamped (``clamp``; docs/model.md protocols 2, 3).

    ``clamp=None`` clamps every vertex of a single cell and keeps the vertex mask of an assembly
    (outer vertices clamped unless released, inner ones free: protocol 4).  A walled cell is
    translated so that its vertex centroid is the origin (U is translation invariant; small
    coordinates lower the float64 force floor from ~1e-14 to ~1e-16).
    """
    c = strip_rattlers(cell, rattlers)
    if not c.periodic and c.nv:
        ctr = c.center()
        c.pos = np.ascontiguousarray(c.pos - ctr)
        c.verts = np.ascontiguousarray(c.verts - ctr)
    if clamp or (clamp is None and c.n_cells == 1):
        c.clamp_vertices()
    c.free[:2 * c.n] = True
    return c


def _reduced_basis(cell: Cell) -> np.ndarray:
    """Orthonormal basis of the free DOFs without the rigid-body zero modes (contacts.rigid_modes)."""
    keep = cell.free.copy()
    Q = rigid_modes(cell, keep)
    return complement(Q, int(keep.sum()))


# ------------------------------------------------------------------ Newton refinement
def newton_polish(cell: Cell, max_iter: int = 4, ftol: float = 0.0) -> float:
    """Newton steps u -= H_ff^+ F on the free DOFs with the analytic Hessian, contact network fixed.

    Rattler disks are held (their DOFs left out of the step).  Stops when max |F| no longer
    decreases (float64 floor ~1e-16) or after ``max_iter`` steps; a step that changes the set of
    overlapping interactions is undone.  Returns the final max |F| over the free DOFs.
    """
    free = cell.free.copy()
    if not free.any():
        return 0.0
    rat = analyze(cell, with_hessian=False).rattlers
    for j in rat:
        free[2 * j:2 * j + 2] = False
    fidx = np.flatnonzero(free)
    x = cell.x
    _, F = P.energy_forces(cell, x)
    fmax = float(np.abs(F[free]).max()) if len(fidx) else 0.0
    it = P.interactions(cell, 0.0, x)
    sig0 = _signature(cell, x, it)
    big = len(fidx) > SPARSE_DOFS
    for _ in range(max_iter):
        if fmax <= ftol or not len(fidx):
            break
        H = P.hessian(cell, x, free_only=False, sparse=big, it=it)
        H = H[fidx][:, fidx] if big else H[np.ix_(fidx, fidx)]
        try:
            du = ReducedSolver(cell, H, free, min_eig=False).solve(F[free])
        except EnumjamError:
            break
        xn = x.copy()
        xn[free] += du
        _, Fn = P.energy_forces(cell, xn)
        fn = float(np.abs(Fn[free]).max())
        itn = P.interactions(cell, 0.0, xn)      # one list per state: signature and next Hessian
        if fn >= fmax or _signature(cell, xn, itn) != sig0:
            break
        x, F, fmax, it = xn, Fn, fn, itn
    cell.set_x(x)
    return float(np.abs(F[cell.free]).max())


def _signature(cell: Cell, x, it=None) -> tuple:
    """Which interactions overlap (pp image pairs, pb pairs): a change means a new contact network.

    ``it`` (`potentials.interactions(cell, 0.0, x)`) is reused when given."""
    it = P.interactions(cell, 0.0, x) if it is None else it
    return (tuple(map(tuple, np.c_[it.pp_ij, it.pp_img])), tuple(map(tuple, np.c_[it.pb_jab, it.pb_wall])))


def relax(cell: Cell, fire=None, newton: int = 4) -> float:
    """FIRE (enumjam.fire.minimize) then Newton polishing; returns the final max |F| over free DOFs."""
    from ..fire import minimize
    steps, fmax, _, ok = minimize(cell, fire)
    if not ok:
        raise EnumjamError(f"FIRE did not converge (max |F| = {fmax:.2e} after {steps} steps)")
    return newton_polish(cell, newton) if newton else fmax


# ------------------------------------------------------------------ the modulus tensor
@dataclass
class Elastic:
    """Linear response of one relaxed cell or assembly at its current orientation.

    D: (4, 4) relaxed d2W/d eps_i d eps_j (Eq. 1); D_affine the affine part; S: (2, 2) dW/d eps = -A Sigma;
    area; stress: total virial stress Sigma (2, 2, positive compressive); C: (3, 3) Voigt Green-strain
    stiffness C(0) / A (Eq. 3); min_eig: smallest eigenvalue of the reduced H_ff (``stable``: above
    ``EIG_TOL``, a minimum and not a saddle); asym: relative violation of the minor symmetry of C^E (a
    check of rotation invariance, ~1e-16); response: (2N + 2V, 4) relaxed displacement of every DOF per
    unit gradient e_a e_b^T, affine plus non-affine (walled cells; None for pbc); solver: dense / sparse.
    """
    D: np.ndarray
    D_affine: np.ndarray
    S: np.ndarray
    area: float
    stress: np.ndarray
    C: np.ndarray
    min_eig: float
    asym: float
    response: np.ndarray | None = None
    solver: str = "dense"

    @property
    def stable(self) -> bool:
        """min_eig > EIG_TOL.  `elastic` always computes min_eig when a DOF is free beyond the rigid-body
        motions (`ReducedSolver`); it is NaN only when none is (nothing can deform: the empty reduced
        Hessian is vacuously positive definite, True)."""
        return bool(self.min_eig > EIG_TOL) if np.isfinite(self.min_eig) else True

    def G(self, theta) -> np.ndarray:
        """G(theta) = M_theta : D : M_theta / A (Eq. 2), for an array of angles."""
        return shear_modulus_from_D(self.D, self.area, theta)

    def G_from_C(self, theta) -> np.ndarray:
        """G(theta) = [R^T C(0) R]_33 - Sigma'_yy(theta) (Eq. 3, paper Eq. B1 + prestress)."""
        return shear_modulus_from_C(self.C, self.stress, theta)

    def displacement(self, theta: float, gamma: float) -> np.ndarray:
        """Relaxed displacement of every DOF (unrotated frame) under simple shear gamma at angle theta."""
        return gamma * (self.response @ shear_gradient(theta).ravel())


def _affine_fields(cell: Cell) -> np.ndarray:
    """M_i (x - c) for the four unit gradients, over every DOF (walled cells): shape (4, 2N + 2V)."""
    X = (cell.x.reshape(-1, 2) - cell.center())
    return np.array([(X @ M.T).ravel() for M in UNIT_GRADIENTS])


def _pbc_terms(cell: Cell, it):
    """Per-contact affine term sum_c (M_i d_c)^T K_c (M_j d_c) and Xi of a periodic cell."""
    geo, ij = it.pp_geo, it.pp_ij
    d = geo[:, :2]
    K = central_blocks(np.ascontiguousarray(geo, dtype=float), cell.eps_pp, False)   # (contacts, 2, 2)
    Md = np.einsum("iab,cb->cia", UNIT_GRADIENTS, d)       # (contacts, 4, 2)
    KMd = np.einsum("cab,cib->cia", K, Md)
    Daff = np.einsum("cia,cja->ij", Md, KMd)
    Xi = np.zeros((4, cell.ndof_total))
    for c_, (j, k) in enumerate(ij):
        if j == k:
            continue
        Xi[:, 2 * j:2 * j + 2] += KMd[c_]
        Xi[:, 2 * k:2 * k + 2] -= KMd[c_]
    return Daff, Xi


def elastic(cell: Cell, prepared: bool = False) -> Elastic:
    """The linear response of a relaxed cell or assembly (Eqs. 1-3), rattlers removed.

    Single cells have every vertex clamped, assemblies keep their vertex mask (`mechanics_cell`).
    With ``prepared`` the cell is used as is (already from `mechanics_cell` and relaxed).  One
    interaction list serves the Hessian and the affine terms; above ``SPARSE_DOFS`` free DOFs the
    Hessian stays sparse (mechanics/solve.py).  A loaded rattler or a singular Hessian raises
    `EnumjamError`; a saddle (``min_eig`` <= ``EIG_TOL``) is returned with ``stable`` False.
    """
    c = cell if prepared else mechanics_cell(cell)
    it = P.interactions(c, 0.0)
    free = c.free
    big = int(free.sum()) > SPARSE_DOFS
    H = P.hessian(c, free_only=False, sparse=True, it=it)
    V = None
    if c.periodic:
        Daff, Xi_full = _pbc_terms(c, it)
        Xi = Xi_full[:, free]
    else:
        V = _affine_fields(c)
        HV = np.asarray((H @ V.T).T)
        Daff = HV @ V.T
        Xi = HV[:, free]
    H_ff = H[free][:, free] if big else H.toarray()[np.ix_(free, free)]
    solver = ReducedSolver(c, H_ff, free)
    Z = solver.solve(Xi.T) if solver.m else np.zeros((0, 4))
    Dna = Xi @ Z if solver.m else np.zeros((4, 4))
    D = Daff - Dna
    D = 0.5 * (D + D.T)
    A = c.area()
    Sig = P.stress(c)
    S = -A * Sig
    CE = D.reshape(2, 2, 2, 2) - np.einsum("ac,bd->abcd", np.eye(2), S)
    C, asym = voigt(CE)
    resp = None
    if V is not None:
        resp = V.T.copy()
        resp[free] -= Z
    return Elastic(D, 0.5 * (Daff + Daff.T), S, A, Sig, C / A, solver.min_eig, asym, resp, solver.kind)


def voigt(CE: np.ndarray):
    """Voigt (xx, yy, xy) 3x3 form of a 2x2x2x2 stiffness (engineering shear) and its minor asymmetry."""
    sym = 0.25 * (CE + CE.transpose(1, 0, 2, 3) + CE.transpose(0, 1, 3, 2) + CE.transpose(1, 0, 3, 2))
    asym = float(np.abs(CE - sym).max() / max(np.abs(CE).max(), 1e-300))
    C = np.array([[sym[a, b, c, d] for (c, d) in VOIGT] for (a, b) in VOIGT])
    return 0.5 * (C + C.T), asym


# ------------------------------------------------------------------ angles
def rotation(theta: float) -> np.ndarray:
    """Q(theta): the clockwise rotation of `Cell.rotate`, [[cos, sin], [-sin, cos]]."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, s], [-s, c]])


def shear_gradient(theta: float) -> np.ndarray:
    """M_theta = Q^T e_x e_y^T Q = a b^T with a = (cos, sin), b = (-sin, cos) (Eq. 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.outer([c, s], [-s, c])


def shear_modulus_from_D(D: np.ndarray, area: float, theta) -> np.ndarray:
    """G(theta) = vec(M_theta)^T D vec(M_theta) / A (Eq. 2)."""
    th = np.atleast_1d(np.asarray(theta, dtype=float))
    m = np.array([shear_gradient(t).ravel() for t in th])
    return np.einsum("ti,ij,tj->t", m, D, m) / area


def paper_R(theta: float) -> np.ndarray:
    """The paper's Voigt rotation matrix R(theta) (Appendix B, Eq. rc_matrix)."""
    c2, s2 = np.cos(theta) ** 2, np.sin(theta) ** 2
    s2t, c2t = np.sin(2 * theta), np.cos(2 * theta)
    return np.array([[c2, s2, -0.5 * s2t], [s2, c2, 0.5 * s2t], [s2t, -s2t, c2t]])


def rotate_C(C: np.ndarray, theta: float) -> np.ndarray:
    """C(theta) = R^T(theta) C(0) R(theta) (paper Appendix B)."""
    R = paper_R(theta)
    return R.T @ C @ R


def C33_closed_form(C: np.ndarray, theta) -> np.ndarray:
    """Paper Eq. (c33_rot): (C11 + C22 - 2 C12)/4 sin^2 2t + (C23 - C13)/2 sin 4t + C33 cos^2 2t."""
    t = np.asarray(theta, dtype=float)
    return (0.25 * (C[0, 0] + C[1, 1] - 2 * C[0, 1]) * np.sin(2 * t) ** 2
            + 0.5 * (C[1, 2] - C[0, 2]) * np.sin(4 * t) + C[2, 2] * np.cos(2 * t) ** 2)


def rotated_stress_yy(stress: np.ndarray, theta) -> np.ndarray:
    """Sigma'_yy(theta) of Sigma' = Q Sigma Q^T: Sxx sin^2 + Syy cos^2 - 2 Sxy sin cos."""
    t = np.asarray(theta, dtype=float)
    s, c = np.sin(t), np.cos(t)
    return stress[0, 0] * s * s + stress[1, 1] * c * c - 2.0 * stress[0, 1] * s * c


def shear_modulus_from_C(C: np.ndarray, stress: np.ndarray, theta) -> np.ndarray:
    """G(theta) = C_33(theta) - Sigma'_yy(theta) (Eq. 3)."""
    th = np.atleast_1d(np.asarray(theta, dtype=float))
    return np.array([rotate_C(C, t)[2, 2] for t in th]) - rotated_stress_yy(stress, th)


def G_theta(cell: Cell, theta) -> np.ndarray:
    """Linear-response G(theta) of a relaxed cell (the ``linear`` method), every vertex clamped."""
    return elastic(cell).G(theta)
