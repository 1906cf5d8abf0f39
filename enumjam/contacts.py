"""Contact network, rattlers, Maxwell counting and mechanical stability (docs/model.md, paper App. A).

* A contact is an overlapping pair (r < sigma_jk for pp, h < R_j for pb); each periodic image pair
  is its own contact.  Springs are not contacts (they enter N_d through N_B).
* Rattlers: a disk with fewer than 3 contacts (walls count) or whose contact normals do not
  positively span the plane (some half-plane holds them all: largest angular gap >= pi) is a
  rattler; it is removed with its contacts and the test repeated until none is left.
  Self-image contacts of a periodic disk exert no force on it and do not count for this test.
* N_c counts pp and pb contacts among non-rattlers; N_d = `enumjam.analytic.maxwell.n_dof`.
* Mechanically stable: with rattlers removed and the rigid-body zero modes (pbc: 2 translations;
  flw with free vertices: 2 translations + 1 rotation; clamped cells: none) projected out, the
  Hessian over the free DOFs has smallest eigenvalue > ``eig_tol``, and no rattler overlaps anything
  (a disk whose contacts do not span the plane but carry force is a load-bearing chain, e.g. two disks
  in a row between opposite walls: it reaches the target pressure but buckles, so it is rejected).
  "Carry force" means a contact force f = eps delta / s (`potentials.law`) above 1e-3 of the median
  force of the non-rattler contacts: a genuine rattler can rest on a neighbour with a force at the FIRE
  residual level (~1e-13 against ~1e-8 at p = 1e-7).  Forces, not overlaps, are compared: with stiff
  walls (eps_pb = 100) a wall contact carries the same force as a disk contact at a 100x smaller
  overlap, and a median of overlaps would call a residual touch of a rattler a load.  A force at most
  10x the largest net force left on any disk is residual too (a touch the minimizer has not resolved),
  up to 0.1 of the median force (a state that far from balance is not relaxed): a chain carries forces
  far above the net forces that balance it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import potentials as P
from .analytic.maxwell import n_dof as maxwell_n_dof
from .analytic.maxwell import stability as maxwell_stability
from .potentials import law

LOADED_FRACTION = 1e-3   # a rattler contact force above this fraction of the median contact force is load
RESIDUAL_FACTOR = 10.0   # ... and above this multiple of the largest net force on a disk (the residual),
RESIDUAL_CAP = 0.1       # ... the residual bound itself capped at this fraction of the median force


@dataclass
class ContactNetwork:
    pp: list            # (j, k, n1, n2, overlap) with overlap = 1 - r/sigma > 0
    pb: list            # (j, wall, kind, overlap), wall = 4 c + i, kind 0 interior / 1, 2 corner
    rattlers: list
    n_contacts: int
    n_dof: int
    stability: str
    min_overlap: float  # smallest overlap of any non-rattler contact
    min_gap: float      # smallest gap r/sigma - 1 of a non-touching non-rattler pair within the margin
    eigenvalues: np.ndarray = field(default=None, repr=False)
    n_zero: int = 0
    stable: bool = False
    loaded_rattlers: list = field(default_factory=list)  # rattlers that overlap something

    @property
    def ambiguous(self) -> bool:
        """A near-contact is as close to touching as the weakest contact overlaps: the network is then
        a matter of threshold (min_gap < max(1e-9, 0.1 min_overlap))."""
        return bool(self.min_gap < max(1e-9, 0.1 * self.min_overlap))

    @property
    def n_rattlers(self) -> int:
        return len(self.rattlers)

    def edges(self) -> list:
        """Contact edges as name pairs; disks are their index, walls 'w0'..'w3' (cell c: 'c.w<i>')."""
        out = [[int(j), int(k)] for j, k, *_ in self.pp]
        for j, wall, *_ in self.pb:
            c, i = divmod(int(wall), 4)
            out.append([int(j), f"w{i}" if c == 0 else f"{c}.w{i}"])
        return out


def _spans_plane(normals: list) -> bool:
    """The contact normals (x, y) of a disk positively span the plane: at least three, and no angular gap
    between neighbouring directions of pi or more (less 1e-12).  Plain floats: a disk has a handful of
    contacts, and numpy's per-call overhead was most of `analyze` (a NaN normal spans nothing)."""
    if len(normals) < 3:
        return False
    ang = sorted(math.atan2(y, x) for x, y in normals)
    if any(a != a for a in ang):
        return False
    gap = (ang[0] + 2.0 * math.pi) - ang[-1]
    for a, b in zip(ang, ang[1:]):
        if b - a > gap:
            gap = b - a
    return gap < math.pi - 1e-12


def rattlers_of(n: int, pp_ij, pp_geo, pb_j, pb_geo) -> list:
    """Iteratively remove disks whose contact normals do not positively span the plane (`_spans_plane`)."""
    alive = [True] * n
    pp = [(int(j), int(k), g[0], g[1]) for (j, k), g in zip(np.asarray(pp_ij).tolist(), np.asarray(pp_geo).tolist())]
    pb = [(int(j), g[0], g[1]) for j, g in zip(np.asarray(pb_j).tolist(), np.asarray(pb_geo).tolist())]
    while True:
        normals = [[] for _ in range(n)]
        for j, k, gx, gy in pp:
            if j == k or not (alive[j] and alive[k]):
                continue
            normals[j].append((gx, gy))
            normals[k].append((-gx, -gy))
        for j, gx, gy in pb:
            if alive[j]:
                normals[j].append((gx, gy))
        new = [j for j in range(n) if alive[j] and not _spans_plane(normals[j])]
        if not new:
            return [j for j in range(n) if not alive[j]]
        for j in new:
            alive[j] = False


def rigid_modes(cell, keep: np.ndarray) -> np.ndarray:
    """Orthonormal rigid-body zero modes over the kept DOFs (columns)."""
    free_verts = cell.nv > 0 and bool(cell.free[2 * cell.n:].all())
    if not (cell.periodic or free_verts):
        return np.zeros((int(keep.sum()), 0))
    x = cell.x
    idx = np.flatnonzero(keep)
    tx = (idx % 2 == 0).astype(float)
    ty = (idx % 2 == 1).astype(float)
    modes = [tx, ty]
    if free_verts:
        c = cell.center()
        rot = np.where(idx % 2 == 0, -(x[np.minimum(idx + 1, len(x) - 1)] - c[1]), x[np.maximum(idx - 1, 0)] - c[0])
        modes.append(rot)
    Q, _ = np.linalg.qr(np.array(modes).T)
    return Q


def complement(Q: np.ndarray, m: int) -> np.ndarray:
    """Orthonormal basis (columns) of the complement of the column space of Q in R^m."""
    if Q.shape[1] == 0:
        return np.eye(m)
    full, _ = np.linalg.qr(np.hstack([Q, np.eye(m)]))
    return full[:, Q.shape[1]:m]


EIG_TOL = 1e-12     # a packing's smallest Hessian eigenvalue beyond the rigid modes must exceed this


def is_stable(n_prime: int, loaded_rattlers, eigenvalues, eig_tol: float = EIG_TOL) -> bool:
    """Mechanically stable (paper Appendix A): some disk is not a rattler, no rattler carries load, and
    the packing's Hessian (`packing_eigenvalues`) has no eigenvalue <= ``eig_tol``."""
    return bool(n_prime > 0 and not loaded_rattlers and (len(eigenvalues) == 0 or eigenvalues[0] > eig_tol))


def packing_eigenvalues(cell, rattlers, it=None) -> tuple[np.ndarray, int]:
    """The packing's Hessian spectrum: d2U/dx dx over the free DOFs of the non-rattlers, the rigid-body
    zero modes (`rigid_modes`) projected out; returns (eigenvalues ascending, number of rigid modes).

    Built from ``it`` (default: every overlapping interaction except the rattlers', `Interactions.without`).
    Rattlers leave with their contacts: a harmonic contact adds its full stiffness eps / sigma^2 at any
    positive overlap, so a rattler resting on a disk at the FIRE residual would stiffen that disk and can
    hide a negative mode of the backbone (docs/model.md, "Mechanically stable")."""
    keep = cell.free.copy()
    for j in rattlers:
        keep[2 * j: 2 * j + 2] = False
    it = P.interactions(cell, 0.0).without(rattlers) if it is None else it
    H = P.hessian(cell, free_only=False, it=it)[np.ix_(keep, keep)]
    Q = rigid_modes(cell, keep)
    B = complement(Q, len(H))
    return np.linalg.eigvalsh(B.T @ H @ B), Q.shape[1]


def analyze(cell, margin: float = 0.05, eig_tol: float = EIG_TOL, with_hessian: bool = True) -> ContactNetwork:
    """Contacts, rattlers, N_c, N_d, iso/hypo/hyperstatic and the stability test of a relaxed cell."""
    it = P.interactions(cell, margin)
    r_pp = np.hypot(it.pp_geo[:, 0], it.pp_geo[:, 1])
    ov_pp = law.overlap(r_pp, it.pp_geo[:, 2]) if len(r_pp) else np.zeros(0)
    r_pb = np.hypot(it.pb_geo[:, 0], it.pb_geo[:, 1])
    ov_pb = law.overlap(r_pb, it.pb_geo[:, 2]) if len(r_pb) else np.zeros(0)
    cpp = ov_pp > 0
    cpb = ov_pb > 0
    rat = rattlers_of(cell.n, it.pp_ij[cpp], it.pp_geo[cpp], it.pb_jab[cpb, 0], it.pb_geo[cpb])
    rset = set(rat)
    pp = [(int(j), int(k), int(im[0]), int(im[1]), float(o))
          for (j, k), im, o in zip(it.pp_ij[cpp], it.pp_img[cpp], ov_pp[cpp]) if j not in rset and k not in rset]
    pb = [(int(j), int(w), int(kd), float(o))
          for j, w, kd, o in zip(it.pb_jab[cpb, 0], it.pb_wall[cpb], it.pb_kind[cpb], ov_pb[cpb]) if j not in rset]
    nc = len(pp) + len(pb)
    n_prime = cell.n - len(rat)
    if cell.n_cells == 1:
        nd = maxwell_n_dof(cell.bc, n_prime)
        stab = maxwell_stability(cell.bc, n_prime, nc)
    else:
        nd, stab = -1, "assembly"
    overl = [o for *_, o in pp] + [o for *_, o in pb]
    f_pp = -law.dudr(cell.eps_pp, ov_pp, it.pp_geo[:, 2]) if len(r_pp) else np.zeros(0)   # contact forces
    f_pb = -law.dudr(cell.eps_pb, ov_pb, it.pb_geo[:, 2]) if len(r_pb) else np.zeros(0)
    alive_pp = np.array([j not in rset and k not in rset for j, k in it.pp_ij], dtype=bool).reshape(-1)
    alive_pb = np.array([j not in rset for j in it.pb_jab[:, 0]], dtype=bool).reshape(-1)
    gaps = np.concatenate([-ov_pp[~cpp & alive_pp], -ov_pb[~cpb & alive_pb]])
    net = ContactNetwork(pp, pb, rat, nc, nd, stab, float(min(overl)) if overl else 0.0,
                         float(gaps.min()) if len(gaps) else float("inf"))
    # a "rattler" that overlaps something carries load (a chain between walls): not a packing
    # ... but a rattler resting on a neighbour with a force at the FIRE residual level (~1e-13, six
    # orders below the contact forces at p_t) carries no load: only forces above LOADED_FRACTION x
    # the median force of the non-rattler contacts make a rattler load-bearing
    # ... and nothing at or below the force residual the minimizer left (a few times the largest net
    # force on a disk: with stiff walls FIRE's state-scaled tolerance is ~1e-3 of the contact forces)
    alive_f = np.concatenate([f_pp[cpp & alive_pp], f_pb[cpb & alive_pb]])
    floor = LOADED_FRACTION * float(np.median(alive_f)) if len(alive_f) else 0.0
    if rat:
        F = P.energy_forces(cell)[1][: 2 * cell.n].reshape(-1, 2)
        residual = RESIDUAL_FACTOR * float(np.hypot(F[:, 0], F[:, 1]).max())
        floor = max(floor, min(residual, RESIDUAL_CAP * floor / LOADED_FRACTION))
    lp = cpp & (f_pp > floor)
    lb = cpb & (f_pb > floor)
    net.loaded_rattlers = sorted({int(j) for (j, k) in it.pp_ij[lp] for j in (j, k) if j in rset}
                                 | {int(j) for j in it.pb_jab[lb, 0] if j in rset})
    if with_hessian:
        ev, net.n_zero = packing_eigenvalues(cell, rat)
        net.eigenvalues = ev
        net.stable = is_stable(n_prime, net.loaded_rattlers, ev, eig_tol)
    return net
