"""Linear solves with the Hessian over the free degrees of freedom, dense or sparse.

Newton polishing and linear response both need z = H_ff^+ b, the pseudo-inverse taken on the
complement of the rigid-body zero modes Q (`enumjam.contacts.rigid_modes`; 2 translations for
pbc, 2 translations + 1 rotation for an flw ring with every vertex free, none when a vertex is
clamped):

    z = B (B^T H_ff B)^-1 B^T b,      B an orthonormal basis of the complement of Q.

Small systems (at most ``SPARSE_DOFS`` free DOFs, every single cell) use the dense reduced matrix,
its eigenvalues (``min_eig``) and a symmetric solve.  Larger ones without rigid modes (assemblies:
the outer vertices are clamped) use a sparse LU factorisation of H_ff (scipy.sparse.linalg.splu) and
one shift-invert Lanczos step for the smallest eigenvalue.  A singular matrix (a floppy mode) raises
an `EnumjamError` with one line, never a bare numpy error; so does a dense system that LAPACK finds
ill-conditioned (rcond below machine precision: the solution would be noise).
"""
from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..contacts import complement, rigid_modes
from ..errors import EnumjamError

SPARSE_DOFS = 100          # above this many free DOFs (and without rigid modes) the solves are sparse:
#                            bench_tessellation: sparse 4-86x faster at 146-610 DOFs, 0.4x at 34


class ReducedSolver:
    """z = H_ff^+ b on the free DOFs ``keep`` (rigid modes projected out); ``kind`` dense / sparse."""

    def __init__(self, cell, H_ff, keep: np.ndarray, min_eig: bool = True):
        m = int(np.count_nonzero(keep))
        self.m = m
        Q = rigid_modes(cell, keep)
        self.n_zero = Q.shape[1]
        self.min_eig = float("nan")
        if m == 0:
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
                scale = float(np.abs(A.diagonal()).max()) or 1.0
                try:
                    w = spla.eigsh(A, k=1, sigma=-1e-9 * scale, which="LM", return_eigenvectors=False)
                    self.min_eig = float(w[0])
                except (RuntimeError, spla.ArpackNoConvergence):
                    pass
            return
        self.kind = "dense"
        self.B = complement(Q, m)
        Hr = self.B.T @ np.asarray(H_ff) @ self.B
        Hr = 0.5 * (Hr + Hr.T)
        if min_eig:
            self.min_eig = float(np.linalg.eigvalsh(Hr)[0]) if len(Hr) else float("nan")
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
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", sla.LinAlgWarning)
                y = sla.solve(self._Hr, self.B.T @ b, assume_a="sym")
        except (sla.LinAlgError, sla.LinAlgWarning, ValueError):
            raise EnumjamError(f"the Hessian over the free DOFs is singular or nearly so (a floppy mode; "
                               f"smallest eigenvalue {self.min_eig:.3g}): no linear response") from None
        return self.B @ y
