"""The one state type: a `Cell` of disks, wall vertices, wall springs and a free/clamped mask.

A single periodic cell, a single walled cell and an n x n assembly of walled cells are all a `Cell`;
they differ only in what the arrays hold (see docs/model.md and the paper's Methods):

* ``pbc``  -- no vertices; a periodic lattice ``lattice`` (columns are the two lattice vectors).
* ``fxw``  -- four clamped vertices per cell, no springs.
* ``flw``  -- four vertices per cell joined in a ring by double-sided springs of rest length L0;
  the vertices are free during the jamming-onset protocol (docs/model.md, protocol 1).

The degrees of freedom are packed as ``x = [pos.ravel(), verts.ravel()]`` (length 2N + 2V) and
``free`` masks the ones that minimization may move.  Disks of cell ``c`` are
``cell_start[c]:cell_start[c+1]``; they interact with each other and with the four walls
``(cell_verts[c, i], cell_verts[c, (i+1) % 4])`` of their own cell only.  Vertices of a cell are
listed counter-clockwise.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .errors import EnumjamError

BOUNDARIES = ("pbc", "fxw", "flw")


@dataclass
class Cell:
    """Disks, wall vertices, wall springs and the free/clamped mask of one cell or an assembly.

    N disks, V vertices, C cells, S springs; lengths in sigma_s, energies in eps_pp (docs/model.md).

    Fields:
        bc          ``"pbc"``, ``"fxw"`` or ``"flw"``.
        radii       (N,) disk radii.
        pos         (N, 2) disk centres.
        verts       (V, 2) wall vertices (V = 0 for pbc), counter-clockwise within each cell.
        lattice     (2, 2) periodic lattice, columns the lattice vectors (pbc; zeros otherwise).
        cell_start  (C + 1,) disks of cell c are ``cell_start[c]:cell_start[c + 1]``.
        cell_verts  (C, 4) vertex indices of each cell's four walls (C x 0 rows for pbc).
        springs     (S, 2) vertex index pairs joined by a wall spring (flw; S = 0 otherwise).
        rest        (S,) spring rest lengths L0.
        free        (2N + 2V,) bool mask of the DOFs of ``x`` that minimization may move.
        eps_pp, eps_pb, eps_bb   energy scales of paper Eqs. 1-3 (disk-disk, disk-wall, spring).
    """
    bc: str
    radii: np.ndarray
    pos: np.ndarray
    verts: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    lattice: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    cell_start: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=np.int64))
    cell_verts: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=np.int64))
    springs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    rest: np.ndarray = field(default_factory=lambda: np.zeros(0))
    free: np.ndarray | None = None
    eps_pp: float = 1.0
    eps_pb: float = 1.0
    eps_bb: float = 1.0

    def __post_init__(self):
        self.radii = np.ascontiguousarray(self.radii, dtype=np.float64)
        self.pos = np.ascontiguousarray(np.reshape(self.pos, (-1, 2)), dtype=np.float64)
        self.verts = np.ascontiguousarray(np.reshape(self.verts, (-1, 2)), dtype=np.float64)
        self.lattice = np.ascontiguousarray(self.lattice, dtype=np.float64)
        self.cell_start = np.ascontiguousarray(self.cell_start, dtype=np.int64)
        self.cell_verts = np.ascontiguousarray(np.reshape(self.cell_verts, (-1, 4)), dtype=np.int64)
        self.springs = np.ascontiguousarray(np.reshape(self.springs, (-1, 2)), dtype=np.int64)
        self.rest = np.ascontiguousarray(self.rest, dtype=np.float64)
        if self.free is None:
            self.free = np.ones(self.ndof_total, dtype=np.bool_)
        self.free = np.ascontiguousarray(self.free, dtype=np.bool_)

    # ---------------------------------------------------------------- sizes
    @property
    def n(self) -> int:
        return len(self.radii)

    @property
    def nv(self) -> int:
        return len(self.verts)

    @property
    def n_cells(self) -> int:
        return len(self.cell_start) - 1

    @property
    def ndof_total(self) -> int:
        return 2 * (self.n + self.nv)

    @property
    def periodic(self) -> bool:
        return self.bc == "pbc"

    # ---------------------------------------------------------------- state vector
    @property
    def x(self) -> np.ndarray:
        return np.concatenate([self.pos.ravel(), self.verts.ravel()])

    def set_x(self, x: np.ndarray) -> None:
        n2 = 2 * self.n
        self.pos = np.ascontiguousarray(x[:n2].reshape(-1, 2))
        self.verts = np.ascontiguousarray(x[n2:].reshape(-1, 2))

    def copy(self) -> "Cell":
        return replace(self, radii=self.radii.copy(), pos=self.pos.copy(), verts=self.verts.copy(),
                       lattice=self.lattice.copy(), cell_start=self.cell_start.copy(),
                       cell_verts=self.cell_verts.copy(), springs=self.springs.copy(),
                       rest=self.rest.copy(), free=self.free.copy())

    def kernel_args(self):
        """The plain arrays every Numba kernel of `enumjam.potentials` takes, in order."""
        eps = np.array([self.eps_pp, self.eps_pb, self.eps_bb], dtype=np.float64)
        return (self.radii, self.lattice, self.cell_start, self.cell_verts, self.springs,
                self.rest, eps, np.int64(self.periodic), np.int64(self.n))

    # ---------------------------------------------------------------- geometry
    def cell_areas(self) -> np.ndarray:
        """Area of each cell: |det lattice| for pbc, the shoelace polygon area for walled cells."""
        if self.periodic:
            return np.array([abs(np.linalg.det(self.lattice))])
        p = self.verts[self.cell_verts]             # (C, 4, 2)
        q = np.roll(p, -1, axis=1)
        return 0.5 * np.abs(np.sum(p[..., 0] * q[..., 1] - q[..., 0] * p[..., 1], axis=1))

    def area(self) -> float:
        return float(np.sum(self.cell_areas()))

    def encloses_disks(self) -> bool:
        """Every disk centre inside its own cell's wall polygon (even-odd ray casting; pbc: always).
        A flexible ring can collapse around part of the disks and leave the others outside: such a
        state is not a packing of the cell, whatever its contact network."""
        if self.periodic or self.nv == 0:
            return True
        for c in range(self.n_cells):
            P = self.pos[self.cell_start[c]:self.cell_start[c + 1]]
            V = self.verts[self.cell_verts[c]]
            inside = np.zeros(len(P), dtype=bool)
            for i in range(len(V)):
                a, b = V[i], V[(i + 1) % len(V)]
                crosses = (a[1] > P[:, 1]) != (b[1] > P[:, 1])
                dy = np.where(crosses, b[1] - a[1], 1.0)
                inside ^= crosses & (P[:, 0] < a[0] + (P[:, 1] - a[1]) * (b[0] - a[0]) / dy)
            if not inside.all():
                return False
        return True

    def disk_area(self) -> float:
        return float(np.pi * np.sum(self.radii ** 2))

    def phi(self) -> float:
        """Packing fraction: total disk area over total cell area."""
        return self.disk_area() / self.area()

    def center(self) -> np.ndarray:
        """Centre of the affine maps: the vertex centroid (walled) or the origin (pbc)."""
        if self.periodic or self.nv == 0:
            return np.zeros(2)
        return self.verts.mean(axis=0)

    def translate(self, d) -> None:
        """Move every disk and vertex by d (2,): U, forces and stress are translation invariant."""
        d = np.asarray(d, dtype=np.float64)
        self.pos = np.ascontiguousarray(self.pos + d)
        if self.nv:
            self.verts = np.ascontiguousarray(self.verts + d)

    def affine(self, F: np.ndarray, center: np.ndarray | None = None, scale_rest: bool = False) -> None:
        """Apply x -> c + F (x - c) to disks, vertices and the periodic lattice (Lees-Edwards for pbc).

        With ``scale_rest`` the spring rest lengths are multiplied by sqrt(det F) (isotropic compression
        of a flexible-walled cell shrinks L0 with the walls, docs/model.md protocols 1 and 2).
        """
        F = np.asarray(F, dtype=np.float64)
        c = self.center() if center is None else np.asarray(center, dtype=np.float64)
        self.pos = np.ascontiguousarray((self.pos - c) @ F.T + c)
        if self.nv:
            self.verts = np.ascontiguousarray((self.verts - c) @ F.T + c)
        if self.periodic:
            self.lattice = np.ascontiguousarray(F @ self.lattice)
        if scale_rest and len(self.rest):
            self.rest = self.rest * np.sqrt(abs(np.linalg.det(F)))

    def rotate(self, theta: float) -> None:
        """Rotate the cell clockwise by theta (the paper's convention for the shear angle)."""
        c, s = np.cos(theta), np.sin(theta)
        self.affine(np.array([[c, s], [-s, c]]))

    def shear(self, gamma: float) -> None:
        """Simple shear x += gamma * y about the centre (paper Methods)."""
        self.affine(np.array([[1.0, gamma], [0.0, 1.0]]))

    def clamp_vertices(self, release=()) -> None:
        """Clamp every vertex (docs/model.md protocols 2-4) except those listed in ``release``."""
        self.free[2 * self.n:] = False
        for v in release:
            self.free[2 * self.n + 2 * v: 2 * self.n + 2 * v + 2] = True

    def n_free(self) -> int:
        return int(self.free.sum())


# -------------------------------------------------------------------- construction
def bidisperse_radii(n: int, ratio: float = 1.4) -> np.ndarray:
    """N/2 small disks (diameter 1) then N/2 large ones (diameter ``ratio``); ratio 1: monodisperse."""
    if ratio == 1.0:
        return np.full(n, 0.5)
    return np.concatenate([np.full(n // 2, 0.5), np.full(n - n // 2, 0.5 * ratio)])


RATIO_RANGE = (1e-2, 1e2)          # diameter ratios the model is run at (the paper's 1.4; 1 monodisperse)
STIFFNESS_RANGE = (1e-6, 1e6)      # eps_pb, eps_bb in units of eps_pp (the studies use 1e-2 .. 1e2)


def validate(bc: str, n: int, ratio: float = 1.4, eps_pb: float = 1.0, eps_bb: float = 1.0,
             p_target: float | None = None) -> None:
    """Raise EnumjamError with a one-line message for input the model does not define."""
    if bc not in BOUNDARIES:
        raise EnumjamError(f"unknown boundary {bc!r}: choose one of {', '.join(BOUNDARIES)}")
    if int(n) != n or n < 2:
        raise EnumjamError(f"N must be an integer >= 2, got {n}")
    if not (RATIO_RANGE[0] <= ratio <= RATIO_RANGE[1]):
        raise EnumjamError(f"diameter ratio must lie in [{RATIO_RANGE[0]:g}, {RATIO_RANGE[1]:g}], got {ratio}")
    if n % 2 == 1 and ratio != 1.0:
        raise EnumjamError(f"odd N={n} is only valid for a monodisperse cell (--ratio 1), got ratio {ratio}")
    for name, val in (("eps-pb", eps_pb), ("eps-bb", eps_bb)):
        if not (STIFFNESS_RANGE[0] <= val <= STIFFNESS_RANGE[1]):
            raise EnumjamError(f"stiffness {name} must lie in [{STIFFNESS_RANGE[0]:g}, {STIFFNESS_RANGE[1]:g}] "
                               f"(units eps_pp), got {val}")
    if p_target is not None and not (0.0 < p_target < 1.0):
        raise EnumjamError(f"target pressure must lie in (0, 1), got {p_target}")
    if p_target is not None and p_target < 1e-14:
        raise EnumjamError(f"target pressure {p_target} is below the float64 force floor (use >= 1e-14)")


def square_cell(bc: str, radii: np.ndarray, pos: np.ndarray, L: float, eps_pb=1.0, eps_bb=1.0,
                eps_pp=1.0) -> Cell:
    """A square cell of side L with corner (0, 0): periodic, fixed walls or flexible walls."""
    n = len(radii)
    if bc == "pbc":
        return Cell("pbc", radii, pos, lattice=np.eye(2) * L, cell_start=[0, n],
                    eps_pp=eps_pp, eps_pb=eps_pb, eps_bb=eps_bb)
    verts = np.array([[0.0, 0.0], [L, 0.0], [L, L], [0.0, L]])
    cell = Cell(bc, radii, pos, verts=verts, cell_start=[0, n], cell_verts=[[0, 1, 2, 3]],
                eps_pp=eps_pp, eps_pb=eps_pb, eps_bb=eps_bb)
    if bc == "flw":
        cell.springs = np.array([[0, 1], [1, 2], [2, 3], [3, 0]], dtype=np.int64)
        cell.rest = np.full(4, float(L))
    else:
        cell.clamp_vertices()
    return cell


def random_cell(bc: str, n: int, ratio: float = 1.4, seed: int = 0, phi0: float = 5e-4,
                eps_pb: float = 1.0, eps_bb: float = 1.0) -> Cell:
    """Random disk centres in a square cell at packing fraction phi0 (docs/model.md protocol 1).

    Walled cells draw centres uniformly in the inner square where no disk touches a wall.
    """
    validate(bc, n, ratio, eps_pb, eps_bb)
    rng = np.random.default_rng(seed)
    radii = bidisperse_radii(n, ratio)
    L = np.sqrt(np.pi * np.sum(radii ** 2) / phi0)
    if bc == "pbc":
        pos = rng.uniform(0.0, L, size=(n, 2))
    else:
        rmax = radii.max()
        pos = rng.uniform(rmax, L - rmax, size=(n, 2))
    return square_cell(bc, radii, pos, L, eps_pb=eps_pb, eps_bb=eps_bb)
