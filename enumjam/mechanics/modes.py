"""Vibrational analysis at jamming onset and quartic modes (paper Appendix A, Fig. quarticmodes).

* The dynamical matrix (unit masses) over the free DOFs of the packing as jammed (flw vertices free,
  fxw vertices clamped), rattlers removed; the rigid-body zero modes (`enumjam.contacts.rigid_modes`:
  2 translations for pbc, 2 translations + 1 rotation for a free flw cell) are projected out and
  the rest diagonalized:  M = B^T H B,  M v = lambda v.
* Along a unit eigenvector u (in all DOFs), Delta U(delta) = U(R0 + delta u) - U(R0) (paper Eq. A1)
  is evaluated in mpmath (``dps`` digits) after Newton-polishing R0 in mpmath, so that the residual
  force (~1e-30) and rounding do not mask the quadratic regime: float64 loses Delta U ~ lambda delta^2
  below delta ~ 1e-8 at p = 1e-7.
* Local exponent alpha(delta) = d ln Delta U / d ln delta; the fit Delta U = a delta^2 + b delta^4
  gives the crossover delta_c = sqrt(a / b) (where alpha = 3).  A mode is quartic when alpha rises
  from ~2 to above 3.5 inside the scanned range.  The paper: hypostatic packings have N_d - N_c of
  them, isostatic and hyperstatic packings none.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mpmath as mp
import numpy as np

from .. import potentials as P
from ..cell import Cell
from ..contacts import analyze, complement, rigid_modes
from ..errors import EnumjamError
from ..potentials.law import energy, force_over_r, overlap
from ..potentials.pairs import add_pair_force
from ..potentials.walls import add_lever_force, closest_on_segment
from .elastic import newton_polish, strip_rattlers


@dataclass
class Modes:
    eigenvalues: np.ndarray      # non-trivial, ascending
    vectors: np.ndarray          # (n_dof_total, k) unit eigenvectors over all DOFs (zeros where clamped)
    n_zero: int                  # rigid-body zero modes projected out
    zero_eigenvalues: np.ndarray  # their Rayleigh quotients (~1e-16: exact zero modes)
    cell: Cell                   # the polished cell without rattlers
    n_contacts: int
    n_dof: int
    stability: str
    rattlers: list = field(default_factory=list)


def vibrational_modes(cell: Cell, polish: bool = True) -> Modes:
    """Eigenvalues and eigenvectors of the dynamical matrix over the free DOFs (rattlers removed,
    rigid-body zero modes projected out; paper Appendix A)."""
    net = analyze(cell, with_hessian=False)
    c = strip_rattlers(cell, net.rattlers)
    if not c.periodic and c.nv:                       # small coordinates: float64 force floor 1e-16
        ctr = c.center()
        c.pos = np.ascontiguousarray(c.pos - ctr)
        c.verts = np.ascontiguousarray(c.verts - ctr)
    if polish:
        newton_polish(c)
    keep = c.free
    H = P.hessian(c, free_only=True)
    Q = rigid_modes(c, keep)
    B = complement(Q, int(keep.sum()))
    lam, V = np.linalg.eigh(B.T @ H @ B)
    vec = np.zeros((c.ndof_total, len(lam)))
    vec[keep] = B @ V
    zq = np.einsum("ij,ik,kj->j", Q, H, Q) if Q.shape[1] else np.zeros(0)
    return Modes(lam, vec, Q.shape[1], zq, c, net.n_contacts, net.n_dof, net.stability, net.rattlers)


# ------------------------------------------------------------------ energy in mpmath
class MpEnergy:
    """U and -grad U of a cell in mpmath over a fixed list of candidate interactions.

    The list holds every pp image pair and pb pair within ``margin`` (relative) of touching and
    every spring, so contacts that open or close along the scanned path are accounted for; U itself
    keeps the Heaviside cut-offs of Eqs. 1-3.  The law (`potentials.law`), the closest point of a wall
    segment (`potentials.walls.closest_on_segment`), the lever rule (`add_lever_force`) and Newton's
    third law (`potentials.pairs.add_pair_force`) are the plain-Python functions whose Numba twins
    the float64 kernels inline, run here on mpf numbers.
    """

    def __init__(self, cell: Cell, margin: float = 0.25, dps: int = 50):
        self.cell = cell
        self.dps = dps
        it = P.interactions(cell, margin)
        with mp.workdps(dps):
            L = [[mp.mpf(float(v)) for v in row] for row in cell.lattice]
            self.pp = []
            for (j, k), (a, b), g in zip(it.pp_ij, it.pp_img, it.pp_geo):
                sx = L[0][0] * int(a) + L[0][1] * int(b)
                sy = L[1][0] * int(a) + L[1][1] * int(b)
                self.pp.append((int(j), int(k), sx, sy, mp.mpf(float(g[2]))))
            n = cell.n
            self.pb = []
            for c in range(len(cell.cell_verts)):
                for i in range(4):
                    va = n + int(cell.cell_verts[c, i])
                    vb = n + int(cell.cell_verts[c, (i + 1) % 4])
                    for j in range(cell.cell_start[c], cell.cell_start[c + 1]):
                        self.pb.append((int(j), va, vb, mp.mpf(float(cell.radii[j]))))
            self.bb = [(n + int(a), n + int(b), mp.mpf(float(L0))) for (a, b), L0 in zip(cell.springs, cell.rest)]
            self.eps = [mp.mpf(float(e)) for e in (cell.eps_pp, cell.eps_pb, cell.eps_bb)]
        # check that the image shifts reproduce the float64 separations
        x = cell.x
        for (j, k, sx, sy, _), g in zip(self.pp, it.pp_geo):
            if (abs(x[2 * j] - x[2 * k] + float(sx) - g[0]) > 1e-9
                    or abs(x[2 * j + 1] - x[2 * k + 1] + float(sy) - g[1]) > 1e-9):
                raise EnumjamError("internal: periodic image shifts do not match the interaction list")

    def to_mp(self, x):
        with mp.workdps(self.dps):
            return [mp.mpf(float(v)) for v in x]

    def energy(self, X, grad=False):
        """U(X) (and F = -dU/dX when ``grad``) for a list of mpf coordinates X."""
        with mp.workdps(self.dps):
            U = mp.mpf(0)
            F = [mp.mpf(0)] * len(X) if grad else None
            for j, k, sx, sy, sig in self.pp:
                dx = X[2 * j] - X[2 * k] + sx
                dy = X[2 * j + 1] - X[2 * k + 1] + sy
                r = mp.sqrt(dx * dx + dy * dy)
                if r < sig:
                    d = overlap(r, sig)
                    U += energy(self.eps[0], d)
                    if grad and j != k:
                        add_pair_force(F, j, k, force_over_r(self.eps[0], d, sig, r), dx, dy)
            for j, a, b, R in self.pb:
                px, py = X[2 * j], X[2 * j + 1]
                qx, qy, t = closest_on_segment(px, py, X[2 * a], X[2 * a + 1], X[2 * b], X[2 * b + 1])
                dx, dy = px - qx, py - qy
                h = mp.sqrt(dx * dx + dy * dy)
                if h < R:
                    d = overlap(h, R)
                    U += energy(self.eps[1], d)
                    if grad:
                        fm = force_over_r(self.eps[1], d, R, h)
                        add_lever_force(F, j, a, b, fm * dx, fm * dy, t)
            for a, b, L0 in self.bb:
                dx = X[2 * a] - X[2 * b]
                dy = X[2 * a + 1] - X[2 * b + 1]
                r = mp.sqrt(dx * dx + dy * dy)
                d = overlap(r, L0)
                U += energy(self.eps[2], d)
                if grad:
                    add_pair_force(F, a, b, force_over_r(self.eps[2], d, L0, r), dx, dy)
            return (U, F) if grad else U


def mp_polish(E: MpEnergy, modes: Modes, n_iter: int = 4):
    """Newton steps in mpmath with the float64 Hessian: X -= B (B^T H B)^-1 B^T grad U(X).

    Returns (X, max |F| over free DOFs as float)."""
    c = modes.cell
    keep = c.free
    H = P.hessian(c, free_only=True)
    Q = rigid_modes(c, keep)
    B = complement(Q, int(keep.sum()))
    Hr = B.T @ H @ B
    X = E.to_mp(c.x)
    idx = np.flatnonzero(keep)
    fmax = np.inf
    with mp.workdps(E.dps):
        for _ in range(n_iter):
            _, F = E.energy(X, grad=True)
            Ff = np.array([float(F[i]) for i in idx])
            fmax = float(np.abs(Ff).max()) if len(Ff) else 0.0
            du = B @ np.linalg.solve(Hr, B.T @ Ff)
            for i, d in zip(idx, du):
                X[i] = X[i] + mp.mpf(float(d))
        _, F = E.energy(X, grad=True)
        fmax = float(max(abs(F[i]) for i in idx)) if len(idx) else 0.0
    return X, fmax


@dataclass
class QuarticScan:
    eigenvalue: float
    deltas: np.ndarray
    dU: np.ndarray
    alpha: np.ndarray          # local exponent at the inner points (central differences)
    exponent_small: float      # slope of ln dU vs ln delta over the first decade
    exponent_large: float      # largest local exponent beyond the crossover
    delta_c: float             # sqrt(a/b) of dU = a delta^2 + b delta^4 (nan if b <= 0)
    quartic: bool
    resolved: np.ndarray       # the amplitudes whose Delta U is above the working precision's rounding


def scan_mode(E: MpEnergy, X0, U0, u: np.ndarray, lam: float, deltas: np.ndarray,
              f_res: float = 0.0) -> QuarticScan:
    """Delta U(delta) = U(X0 + delta u) - U(X0) along the unit vector u (paper Eq. A1), the local
    exponents d ln Delta U / d ln delta, the crossover delta_c of Delta U = a delta^2 + b delta^4.

    Only resolved amplitudes enter the fits.  With eps = 10^(3 - dps) and x = max(1, |X0|_max): a
    displacement the coordinates can hold, delta > eps x; a Delta U above what rounding the coordinates
    by eps x does to the energy, |Delta U| > eps (U0 + x sqrt(2 m e U0) / s) (a harmonic term
    U_c = eps_c/2 delta_c^2 has the force f_c = sqrt(2 eps_c U_c) / s_c, and the m candidate terms sum
    to at most sqrt(2 m e U0) / s, e the largest eps, s the smallest contact distance); and above the
    linear term of the residual force f_res = max |F(X0)|, |Delta U| > 100 f_res delta.  Below any of
    them Delta U is 0, rounding noise or the residual's slope, not the mode's curvature.
    The first decade of the resolved amplitudes gives the small-delta exponent."""
    dU = np.empty(len(deltas))
    with mp.workdps(E.dps):
        U_ = [mp.mpf(float(v)) for v in u]
        for i, dl in enumerate(deltas):
            dm = mp.mpf(float(dl))
            X = [x + dm * w for x, w in zip(X0, U_)]
            dU[i] = float(E.energy(X) - U0)
    eps = 10.0 ** (3 - E.dps)
    x_max = max(1.0, max(abs(float(x)) for x in X0))
    u0 = abs(float(U0))
    terms = (*E.pp, *E.pb, *E.bb)
    e_max = max(float(v) for v in E.eps)
    s_min = min([float(t[-1]) for t in terms] or [1.0])
    floor = eps * (u0 + x_max * np.sqrt(2.0 * max(len(terms), 1) * e_max * u0) / s_min)
    ok = np.isfinite(dU) & (deltas > eps * x_max) & (np.abs(dU) > floor) & (np.abs(dU) > 100.0 * f_res * deltas)
    alpha = np.full(len(deltas), np.nan)
    ld = np.log(deltas)
    lu = np.full(len(deltas), np.nan)
    lu[ok] = np.log(np.abs(dU[ok]))
    if ok.sum() >= 2:
        alpha[ok] = np.gradient(lu[ok], ld[ok])
    first = ok & (deltas <= deltas[ok][0] * 10.0) if ok.any() else ok
    if first.sum() < 2:
        first = ok & (np.cumsum(ok) <= 2)
    exp_small = float(np.polyfit(ld[first], lu[first], 1)[0]) if first.sum() >= 2 else float("nan")
    # dU / delta^2 = a + b delta^2, weighted by 1/dU (relative residuals)
    a = b = float("nan")
    if ok.sum() >= 2:
        w = 1.0 / np.abs(dU[ok])
        A = np.c_[deltas[ok] ** 2, deltas[ok] ** 4] * w[:, None]
        (a, b), *_ = np.linalg.lstsq(A, dU[ok] * w, rcond=None)
    dc = float(np.sqrt(a / b)) if a > 0 and b > 0 else float("nan")
    fin = np.isfinite(alpha)
    beyond = fin & (deltas > dc) if np.isfinite(dc) else np.zeros(len(deltas), bool)
    exp_large = (float(alpha[beyond].max()) if beyond.any()
                 else float(alpha[fin].max()) if fin.any() else float("nan"))
    quartic = bool(abs(exp_small - 2.0) < 0.25 and fin.any() and alpha[fin].max() > 3.5
                   and np.all(dU[ok] > 0))
    return QuarticScan(float(lam), deltas, dU, alpha, exp_small, exp_large, dc, quartic, ok)


def quartic_analysis(cell: Cell, deltas=None, small: float = 1e-3, scan_all: bool = False,
                     dps: int = 50) -> dict:
    """The `enumjam modes` record: eigenvalues, n_zero, and the Delta U scans of the small modes.

    Modes with eigenvalue < ``small`` (units eps_pp / sigma_s^2; quartic eigenvalues are ~p, the
    quadratic ones ~1e-2..1) are scanned, every non-trivial mode with ``scan_all``.
    """
    deltas = np.geomspace(1e-10, 1e-2, 41) if deltas is None else np.asarray(deltas, dtype=float)
    m = vibrational_modes(cell)
    E = MpEnergy(m.cell, dps=dps)
    X0, fres = mp_polish(E, m)
    with mp.workdps(dps):
        U0 = E.energy(X0)
    scans = []
    for i, lam in enumerate(m.eigenvalues):
        if scan_all or lam < small:
            s = scan_mode(E, X0, U0, m.vectors[:, i], lam, deltas, f_res=fres)
            scans.append((i, s))
    n_quartic = sum(s.quartic for _, s in scans)
    expected = max(m.n_dof - m.n_contacts, 0)
    return {
        "bc": cell.bc, "n": cell.n, "rattlers": m.rattlers, "n_contacts": m.n_contacts, "n_dof": m.n_dof,
        "stability": m.stability, "n_zero": m.n_zero, "zero_eigenvalues": m.zero_eigenvalues.tolist(),
        "eigenvalues": m.eigenvalues.tolist(), "n_quartic": int(n_quartic), "expected_quartic": expected,
        "residual_force_mp": fres, "deltas": deltas.tolist(),
        "scanned": [{"mode": i, "eigenvalue": s.eigenvalue, "quartic": s.quartic,
                     "exponent_small": s.exponent_small, "exponent_large": s.exponent_large,
                     "delta_c": s.delta_c, "dU": s.dU.tolist(), "alpha": s.alpha.tolist(),
                     "resolved": s.resolved.tolist()}
                    for i, s in scans],
        "quartic_modes": [{"mode": i, "eigenvalue": s.eigenvalue, "exponent_small": s.exponent_small,
                           "exponent_large": s.exponent_large, "delta_c": s.delta_c}
                          for i, s in scans if s.quartic],
    }
