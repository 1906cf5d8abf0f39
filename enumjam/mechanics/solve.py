"""Linear solves with the Hessian over the free degrees of freedom, dense or sparse.

Newton polishing and linear response both need z = H_ff^+ b, the pseudo-inverse taken on the
complement of the rigid-body zero modes Q (`enumjam.contacts.rigid_modes`; 2 translations for
pbc, 2 translations + 1 rotation for an flw ring with every vertex free, none when a vertex is
clamped):

    z = B (B^T H_ff B)^-1 B^T b,      B an orthonormal basis of the complement of Q.

Small systems (at most ``SPARSE_DOFS`` free DOFs, every single cell) use the dense reduced matrix:
its eigen-decomposition (``min_eig``, the singularity test |w| <= ``SINGULAR`` max |w|, and the
solve) for linear response, a plain LU solve for Newton steps.  Larger ones without rigid modes (assemblies:
the outer vertices are clamped) use a sparse LU factorisation of H_ff (scipy.sparse.linalg.splu) and
`sparse_min_eig` for the smallest eigenvalue.  A singular matrix (a floppy mode) raises an
`EnumjamError` with one line, never a bare numpy error.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..contacts import complement, rigid_modes
from ..errors import EnumjamError

SINGULAR = 1e-15           # |eigenvalue| below this times the largest one: singular (float64 noise ~1e-16)
SPARSE_DOFS = 100          # above this many free DOFs (and without rigid modes) the solves are sparse:
#                            bench_tessellation: sparse 4-86x faster at 146-610 DOFs, 0.4x at 34


def sparse_min_eig(A) -> float:
    """The smallest eigenvalue of a sparse symmetric matrix A (csc).

    Shift-invert Lanczos (scipy eigsh, sigma = s = -1e-9 max |A_ii|) finds the eigenvalue nearest s,
    which is the smallest only when no eigenvalue lies below s: a saddle with eigenvalues {-1e-3, 1e-4,
    ...} would read 1e-4.  So first the inertia of A - s I: by Sylvester's law the number of its negative
    eigenvalues is the number of negative pivots of a symmetric factorisation P (A - s I) P^T = L D L^T,
    here SuperLU in symmetric mode with diagonal pivots (perm_r == perm_c, D = diag U).  None: the
    Lanczos value.  Some (or a factorisation that pivoted off the diagonal or broke down): the dense
    spectrum's smallest, exact."""
    scale = float(np.abs(A.diagonal()).max()) or 1.0
    s = -1e-9 * scale
    shifted = sp.csc_matrix(A - s * sp.identity(A.shape[0], format="csc"))
    try:
        lu = spla.splu(shifted, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        below = int(np.count_nonzero(lu.U.diagonal() < 0.0)) if np.array_equal(lu.perm_r, lu.perm_c) else -1
    except RuntimeError:            # an exactly singular A - s I: let the dense spectrum say
        below = -1
    if below == 0:
        try:
            return float(spla.eigsh(A, k=1, sigma=s, which="LM", return_eigenvectors=False)[0])
        except (RuntimeError, spla.ArpackNoConvergence):
            pass
    return float(np.linalg.eigvalsh(A.toarray())[0])


class ReducedSolver:
    """z = H_ff^+ b on the free DOFs ``keep`` (rigid modes projected out); ``kind`` dense / sparse."""

    def __init__(self, cell, H_ff, keep: np.ndarray, min_eig: bool = True):
        m = int(np.count_nonzero(keep))
        self.m = m
        Q = rigid_modes(cell, keep)
        self.n_zero = Q.shape[1]
        self.min_eig = float("nan")
        if m == self.n_zero:            # no free DOF, or only rigid-body motions: H^+ b = 0
            self.kind = "none"
            return
        if sp.issparse(H_ff) and (m <= SPARSE_DOFS or self.n_zero):
            H_ff = H_ff.toarray()
        if sp.issparse(H_ff):
            self.kind = "sparse"
            A = sp.csc_matrix(H_ff)
            try:
                self._lu = spla.splu(A)
            except RuntimeError:
                raise EnumjamError("the Hessian over the free DOFs is singular (a floppy mode): "
                                   "no linear response") from None
            if min_eig:
                self.min_eig = sparse_min_eig(A)
            return
        self.kind = "dense"
        H = np.asarray(H_ff)
        self.B = complement(Q, m) if self.n_zero else None      # None: the identity
        Hr = self.B.T @ H @ self.B if self.B is not None else H
        Hr = 0.5 * (Hr + Hr.T)
        self._eig = None
        if min_eig:           # the eigen-decomposition gives min_eig, the singularity test and the solve
            w, U = np.linalg.eigh(Hr)
            self.min_eig = float(w[0])
            if np.abs(w).min() <= SINGULAR * np.abs(w).max():
                raise EnumjamError(f"the Hessian over the free DOFs is singular (a floppy mode; eigenvalue "
                                   f"{w[np.abs(w).argmin()]:.3g} of {len(w)}): no linear response")
            self._eig = (w, U)
        self._Hr = Hr

    def solve(self, b: np.ndarray) -> np.ndarray:
        """H_ff^+ b for b of shape (m,) or (m, k)."""
        b = np.asarray(b, dtype=float)
        if self.kind == "none":
            return np.zeros_like(b)
        if self.kind == "sparse":
            z = self._lu.solve(b)
            if not np.all(np.isfinite(z)):
                raise EnumjamError("the sparse Hessian solve gave non-finite values (a floppy mode)")
            return z
        rhs = self.B.T @ b if self.B is not None else b
        if self._eig is not None:
            w, U = self._eig
            y = U @ ((U.T @ rhs) / (w[:, None] if rhs.ndim == 2 else w))
        else:
            try:
                y = np.linalg.solve(self._Hr, rhs)
            except np.linalg.LinAlgError:
                raise EnumjamError("the Hessian over the free DOFs is singular (a floppy mode): "
                                   "no Newton step") from None
        return self.B @ y if self.B is not None else y
