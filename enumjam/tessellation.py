"""Tessellated granular metamaterials: n_rows x n_cols flexible-walled cells sharing walls.

MODEL.md protocol 4 and the paper's Methods ("We build large-scale tessellated granular
metamaterials by joining multiple copies of a given cell with flexible walls at jamming onset").
An assembly is the *same* `enumjam.cell.Cell` as a single cell, with C = n_rows * n_cols cells:
``cell_start`` (C+1), ``cell_verts`` (C, 4) counter-clockwise indices into one shared vertex array,
every spring listed once.  The Numba kernels need nothing new: disks of cell c interact with each
other and with the four walls of cell c only.

Construction (`build`)
----------------------
A flexible-walled cell at jamming onset is a general quadrilateral q_0..q_3 (ccw, as listed in its
``cell_verts``), so translated copies do not tile the plane.  We use its mean edge vectors

    a = (q_1 - q_0 + q_2 - q_3) / 2,        b = (q_3 - q_0 + q_2 - q_1) / 2,

(averaged over the packing types of a mixed assembly) as lattice vectors: cell (r, c) (row r from
the bottom, column c from the left) is the copy of its packing translated so that its vertex centroid
sits at c a + r b.  Grid vertex (i, j) is corner 0 of cell (i, j), corner 1 of (i, j-1), corner 2 of
(i-1, j-1) and corner 3 of (i-1, j); it is placed at the *mean* of the positions that these (up to four)
copies give it.  The disks of each cell are carried along by the bilinear map of their cell,

    X(s, t) = (1-s)(1-t) q_0 + s(1-t) q_1 + s t q_2 + (1-s) t q_3,

inverted on the translated copy (Newton, (s, t) of each centre) and evaluated on the snapped
quadrilateral, so each disk keeps its place relative to its own four walls.  For a parallelogram cell
the snap is the identity; an assembly of one cell is the cell itself translated so that its vertex
centroid is at the origin (every assembly is centred there: at coordinates ~50, where protocol 1
leaves a cell, the overlaps of order 1e-7 would lose two more digits).  The rest length of
each spring is that of the corresponding spring of the single cell (the mean of the two cells'
springs for a shared wall of a mixed assembly).  Then the outer vertices are clamped, the inner
vertices and all disks relax with FIRE, and the assembly is brought to the target pressure 1e-7 by
the jamming protocol itself (affine compression or dilation of disks, vertices and rest lengths,
FIRE, bisection), with the outer vertices clamped.

Numbering and release
---------------------
Vertex id of grid point (i, j) is i (n_cols + 1) + j.  The outer vertices are numbered
counter-clockwise around the boundary, 0 = the bottom-left corner, then along the bottom row to the
right, up the right column, left along the top row and down the left column (2 (n_rows + n_cols)
outer vertices).  `release` takes these boundary numbers; `side_midpoints` gives the four midpoints
of the bottom, right, top and left sides (our reading of the paper's mobile endpoints 1-4).

Stress and pressure of an assembly
----------------------------------
Sigma = (1/A) sum over all cells' pp and pb interactions of f r  +  (1/A) sum over every spring
*once* of f r, A = total area (the sum of the cell polygons).  As for single cells the pressure that
protocols target and report is the granular one, p = tr(Sigma_pp + Sigma_pb) / 2; the total
p_tot = tr(Sigma) / 2 is reported beside it (it does not vanish: the clamped outer vertices carry
load).  The shear stress is Sigma = -Sigma_xy of the total stress, and G = d Sigma / d gamma.

Shear modulus
-------------
`linear` (MODEL.md protocol 3, linear response): with u the affine displacement field of every DOF,
    G(theta) = (1/A) (u^T H u - Xi^T H_ff^+ Xi),   Xi = H_{f,all} u,
f the free DOFs.  Rotating clockwise by theta and shearing x += gamma y equals deforming the unrotated
assembly by x -> x + gamma E_theta x with E_theta = R^T E R, E = [[0, 1], [0, 0]],
R = [[cos, sin], [-sin, cos]]; so with the four elementary gradient fields u_k = B_k (x - c),
B_k in (E_xx, E_xy, E_yx, E_yy), the 4x4 matrix
    M_kl = (1/A) (u_k^T H u_l - Xi_k^T H_ff^+ Xi_l)
gives G(theta) = e_theta^T M e_theta, e_theta = vec(E_theta), exactly, for every angle from one
factorisation.  `shear`: the paper's protocol (rotate, steps d gamma with minimisation of disks and
inner vertices, linear fit of Sigma(gamma), 1 - R^2).

Non-affine measure (paper Eq. d2min, Falk & Langer)
---------------------------------------------------
For each cell, r0_i / r_i = its vertex i minus the centroid of its four vertices before / after the
strain gamma (both in the rotated frame): X = sum_i r_i r0_i^T, Y = sum_i r0_i r0_i^T,
F = X Y^{-1}; reported as F_xy - gamma.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from .cell import Cell
from .errors import EnumjamError
from .fire import FireParams, minimize
from . import potentials as P

P_JAM = 1e-7


def assembly_fire() -> FireParams:
    """FIRE defaults for assemblies: those of single cells but 5e6 steps at most (a compressed
    assembly with released outer vertices buckles through slow, nearly floppy modes)."""
    return FireParams(max_steps=5_000_000)


# ====================================================================== numbering
def grid_id(i: int, j: int, n_cols: int) -> int:
    """Vertex id of grid point (row i, column j), rows from the bottom."""
    return i * (n_cols + 1) + j


def boundary_vertices(n_rows: int, n_cols: int) -> np.ndarray:
    """Vertex ids of the outer vertices, counter-clockwise from the bottom-left corner."""
    ids = [grid_id(0, j, n_cols) for j in range(n_cols)]
    ids += [grid_id(i, n_cols, n_cols) for i in range(n_rows)]
    ids += [grid_id(n_rows, j, n_cols) for j in range(n_cols, 0, -1)]
    ids += [grid_id(i, 0, n_cols) for i in range(n_rows, 0, -1)]
    return np.array(ids, dtype=np.int64)


def side_midpoints(n_rows: int, n_cols: int) -> list:
    """Boundary numbers of the midpoints of the bottom, right, top and left sides (paper's 1-4).

    For an odd number of cells along a side the vertex just left of / below the middle is taken.
    """
    return [n_cols // 2, n_cols + n_rows // 2, n_cols + n_rows + (n_cols - n_cols // 2),
            2 * n_cols + n_rows + (n_rows - n_rows // 2)]


def parse_release(text, n_rows: int, n_cols: int) -> list:
    """'1,3' (boundary numbers), 'm1'..'m4' (side midpoints), 'all', or '' -> boundary numbers."""
    if text is None or str(text).strip() == "":
        return []
    nb = 2 * (n_rows + n_cols)
    out = []
    for tok in str(text).split(","):
        tok = tok.strip().lower()
        if tok == "all":
            out.extend(range(nb))
        elif tok in ("m1", "m2", "m3", "m4"):
            out.append(side_midpoints(n_rows, n_cols)[int(tok[1]) - 1])
        else:
            try:
                b = int(tok)
            except ValueError:
                raise EnumjamError(f"--release: {tok!r} is not a boundary vertex number, m1..m4 or all") from None
            if not 0 <= b < nb:
                raise EnumjamError(f"--release: boundary vertex {b} out of range 0..{nb - 1} "
                                   f"(numbered ccw from the bottom-left corner)")
            out.append(b)
    return sorted(set(out))


def position_types(n_rows: int, n_cols: int) -> np.ndarray:
    """Cell type by distance to the outer walls (paper Fig. 1): sorted pair of the row and column
    distances to the nearest outer wall, numbered in order of first appearance of the sorted pairs."""
    keys = {}
    out = np.zeros((n_rows, n_cols), dtype=np.int64)
    pairs = sorted({tuple(sorted((min(r, n_rows - 1 - r), min(c, n_cols - 1 - c))))
                    for r in range(n_rows) for c in range(n_cols)})
    for k, p in enumerate(pairs):
        keys[p] = k
    for r in range(n_rows):
        for c in range(n_cols):
            out[r, c] = keys[tuple(sorted((min(r, n_rows - 1 - r), min(c, n_cols - 1 - c))))]
    return out


# ====================================================================== assembly
@dataclass
class Assembly:
    """An n_rows x n_cols assembly: the `Cell` plus its bookkeeping."""
    cell: Cell
    n_rows: int
    n_cols: int
    layout: np.ndarray                 # (n_rows, n_cols) packing index of each cell
    keys: list                         # packing label of each index
    release: list = field(default_factory=list)   # released boundary numbers
    build_info: dict = field(default_factory=dict)

    @property
    def boundary(self) -> np.ndarray:
        return boundary_vertices(self.n_rows, self.n_cols)

    def cell_index(self, r: int, c: int) -> int:
        return r * self.n_cols + c

    def outer_mask(self) -> np.ndarray:
        m = np.zeros(self.cell.nv, dtype=bool)
        m[self.boundary] = True
        return m

    def released_vertices(self) -> np.ndarray:
        return self.boundary[np.asarray(self.release, dtype=np.int64)] if self.release else np.zeros(0, np.int64)

    def apply_clamps(self) -> None:
        """Clamp the outer vertices except the released ones; inner vertices and disks free."""
        c = self.cell
        c.free[:] = True
        for v in self.boundary:
            c.free[2 * c.n + 2 * v: 2 * c.n + 2 * v + 2] = False
        for v in self.released_vertices():
            c.free[2 * c.n + 2 * v: 2 * c.n + 2 * v + 2] = True

    def counts(self) -> dict:
        c = self.cell
        return {"n_cells": c.n_cells, "n_rows": self.n_rows, "n_cols": self.n_cols, "n_disks": c.n,
                "n_vertices": c.nv, "n_springs": len(c.springs),
                "n_outer_vertices": int(len(self.boundary)), "n_released": len(self.release),
                "n_free_dof": c.n_free()}

    def copy(self) -> "Assembly":
        return Assembly(self.cell.copy(), self.n_rows, self.n_cols, self.layout.copy(), list(self.keys),
                        list(self.release), dict(self.build_info))


def _check_flw(cell: Cell, name) -> None:
    if cell.bc != "flw":
        raise EnumjamError(f"tessellation needs flexible-walled (flw) cells; packing {name} is {cell.bc}")
    if cell.n_cells != 1 or cell.nv != 4 or len(cell.springs) != 4:
        raise EnumjamError(f"packing {name} is not a single flw cell with 4 vertices and 4 springs")


def _corner_rest(cell: Cell) -> np.ndarray:
    """Rest length of the spring on edge (q_i, q_{i+1}) of the cell, i = 0..3."""
    cv = cell.cell_verts[0]
    out = np.zeros(4)
    for i in range(4):
        a, b = cv[i], cv[(i + 1) % 4]
        hit = [k for k, (s, t) in enumerate(cell.springs) if {int(s), int(t)} == {int(a), int(b)}]
        if not hit:
            raise EnumjamError("flw cell has no spring on one of its walls")
        out[i] = cell.rest[hit[0]]
    return out


def _bilinear(q, s, t):
    return ((1 - s) * (1 - t) * q[0] + s * (1 - t) * q[1] + s * t * q[2] + (1 - s) * t * q[3])


def _bilinear_inverse(q, p, iters: int = 50):
    """(s, t) with X(s, t) = p for the quadrilateral q (4, 2), by Newton from the centre."""
    s, t = 0.5, 0.5
    for _ in range(iters):
        r = _bilinear(q, s, t) - p
        ds = (1 - t) * (q[1] - q[0]) + t * (q[2] - q[3])
        dt = (1 - s) * (q[3] - q[0]) + s * (q[2] - q[1])
        J = np.column_stack([ds, dt])
        d = np.linalg.solve(J, r)
        s, t = s - d[0], t - d[1]
        if abs(d[0]) + abs(d[1]) < 1e-15:
            break
    return s, t


def build(cells, n_rows: int, n_cols: int | None = None, layout=None, release=(),
          eps_pb: float | None = None, eps_bb: float | None = None, relax: bool = True,
          p_target: float | None = P_JAM, p_tol: float = 1e-4, fire: FireParams | None = None,
          keys=None) -> Assembly:
    """Assemble n_rows x n_cols flw cells (see the module docstring for the construction).

    ``cells``: one `Cell` (every position the same packing) or a list/dict of cells; ``layout``
    (n_rows, n_cols) picks the packing of each position (index into the list, key of the dict).
    ``release``: boundary numbers of outer vertices left free.  ``eps_pb``/``eps_bb`` override the
    stiffnesses of the packings (which must otherwise agree).  ``relax``: FIRE with the outer
    vertices clamped; ``p_target``: then bring the granular pressure to it (None: leave as relaxed).
    """
    n_cols = n_rows if n_cols is None else n_cols
    if int(n_rows) != n_rows or int(n_cols) != n_cols or n_rows < 1 or n_cols < 1:
        raise EnumjamError(f"assembly size must be positive integers, got {n_rows} x {n_cols}")
    n_rows, n_cols = int(n_rows), int(n_cols)
    if isinstance(cells, Cell):
        types = [cells]
        keys = [keys[0] if keys else 0]
    elif isinstance(cells, dict):
        keys = list(cells.keys())
        types = [cells[k] for k in keys]
    else:
        types = list(cells)
        keys = list(keys) if keys is not None else list(range(len(types)))
    if not types:
        raise EnumjamError("no packing given for the assembly")
    if layout is None:
        lay = np.zeros((n_rows, n_cols), dtype=np.int64)
    else:
        raw = np.asarray(layout, dtype=object)
        if raw.shape != (n_rows, n_cols):
            raise EnumjamError(f"layout has shape {raw.shape}, expected ({n_rows}, {n_cols})")
        index = {k: i for i, k in enumerate(keys)}
        try:
            lay = np.array([[index[v] if v in index else int(v) for v in row] for row in raw], dtype=np.int64)
        except (TypeError, ValueError):
            raise EnumjamError("layout entries must name packings of the assembly") from None
        if lay.min() < 0 or lay.max() >= len(types):
            raise EnumjamError("layout refers to a packing that was not given")
    for k, c in zip(keys, types):
        _check_flw(c, k)
    eps_pp = types[0].eps_pp
    e_pb = types[0].eps_pb if eps_pb is None else float(eps_pb)
    e_bb = types[0].eps_bb if eps_bb is None else float(eps_bb)
    if eps_pb is None and any(c.eps_pb != e_pb for c in types):
        raise EnumjamError("packings of a mixed assembly differ in eps_pb: give eps_pb explicitly")
    if eps_bb is None and any(c.eps_bb != e_bb for c in types):
        raise EnumjamError("packings of a mixed assembly differ in eps_bb: give eps_bb explicitly")
    for name, v in (("eps-pb", e_pb), ("eps-bb", e_bb)):
        if not v > 0 or not np.isfinite(v):
            raise EnumjamError(f"stiffness {name} must be > 0, got {v}")

    # each packing centred on its vertex centroid
    quads, cents, rests = [], [], []
    for c in types:
        q = c.verts[c.cell_verts[0]].copy()
        cents.append(q.mean(axis=0))
        quads.append(q - q.mean(axis=0))
        rests.append(_corner_rest(c))
        s = 0.5 * np.sum(q[:, 0] * np.roll(q[:, 1], -1) - np.roll(q[:, 0], -1) * q[:, 1])
        if s <= 0:
            raise EnumjamError("flw cell vertices are not counter-clockwise")
    used = np.unique(lay)
    a = np.mean([0.5 * (quads[k][1] - quads[k][0] + quads[k][2] - quads[k][3]) for k in used], axis=0)
    b = np.mean([0.5 * (quads[k][3] - quads[k][0] + quads[k][2] - quads[k][1]) for k in used], axis=0)
    # centred on the origin: coordinates ~ 50 sigma_s (where protocol 1 leaves a cell) would cost
    # two digits of the overlaps at p = 1e-7
    origin = -0.5 * ((n_cols - 1) * a + (n_rows - 1) * b)

    nvr, nvc = n_rows + 1, n_cols + 1
    acc = np.zeros((nvr * nvc, 2))
    cnt = np.zeros(nvr * nvc)
    corner_of = ((0, 0), (0, 1), (1, 1), (1, 0))     # corner k of cell (r, c) is grid (r+di, c+dj)
    trans = np.zeros((n_rows, n_cols, 2))
    for r in range(n_rows):
        for c in range(n_cols):
            trans[r, c] = origin + c * a + r * b
            q = quads[lay[r, c]] + trans[r, c]
            for k, (di, dj) in enumerate(corner_of):
                g = grid_id(r + di, c + dj, n_cols)
                acc[g] += q[k]
                cnt[g] += 1
    verts = acc / cnt[:, None]

    cell_verts = np.zeros((n_rows * n_cols, 4), dtype=np.int64)
    pos, radii, start = [], [], [0]
    for r in range(n_rows):
        for c in range(n_cols):
            t = types[lay[r, c]]
            cv = [grid_id(r + di, c + dj, n_cols) for di, dj in corner_of]
            cell_verts[r * n_cols + c] = cv
            q_old = quads[lay[r, c]] + trans[r, c]
            q_new = verts[cv]
            shift = trans[r, c] - cents[lay[r, c]]
            for p in t.pos:
                p_old = p + shift
                if np.array_equal(q_old, q_new):
                    pos.append(p_old)
                else:
                    s, tt = _bilinear_inverse(q_old, p_old)
                    pos.append(_bilinear(q_new, s, tt))
            radii.extend(t.radii.tolist())
            start.append(start[-1] + t.n)

    # springs: horizontal edges (bottom of (i, j) = edge 0, top of (i-1, j) = edge 2),
    # vertical edges (left of (i, j) = edge 3, right of (i, j-1) = edge 1); each once
    springs, rest = [], []
    for i in range(nvr):
        for j in range(n_cols):
            L = []
            if i < n_rows:
                L.append(rests[lay[i, j]][0])
            if i > 0:
                L.append(rests[lay[i - 1, j]][2])
            springs.append((grid_id(i, j, n_cols), grid_id(i, j + 1, n_cols)))
            rest.append(float(np.mean(L)))
    for i in range(n_rows):
        for j in range(nvc):
            L = []
            if j < n_cols:
                L.append(rests[lay[i, j]][3])
            if j > 0:
                L.append(rests[lay[i, j - 1]][1])
            springs.append((grid_id(i, j, n_cols), grid_id(i + 1, j, n_cols)))
            rest.append(float(np.mean(L)))

    cell = Cell("flw", np.array(radii), np.array(pos), verts=verts, cell_start=np.array(start),
                cell_verts=cell_verts, springs=np.array(springs, dtype=np.int64), rest=np.array(rest),
                eps_pp=eps_pp, eps_pb=e_pb, eps_bb=e_bb)
    asm = Assembly(cell, n_rows, n_cols, lay, keys, list(release))
    nb = 2 * (n_rows + n_cols)
    for bnum in asm.release:
        if not 0 <= int(bnum) < nb:
            raise EnumjamError(f"released boundary vertex {bnum} out of range 0..{nb - 1}")
    asm.release = sorted({int(v) for v in asm.release})
    asm.apply_clamps()
    asm.build_info["snap_max"] = float(np.max(np.abs(verts - _unsnapped(quads, lay, trans, n_cols))))
    if relax:
        steps, fmax, _, ok = minimize(cell, fire or assembly_fire())
        asm.build_info.update(relax_steps=steps, relax_converged=ok, p_relaxed=P.pressure(cell))
        if p_target is not None:
            res = bring_to_pressure(asm, p_target, p_tol=p_tol, fire=fire)
            asm.build_info.update(p_jam=res["pressure"], jam_status=res["status"])
    return asm


def _unsnapped(quads, lay, trans, n_cols):
    """Position each grid vertex had as corner 0 (or the first corner met) of a cell copy."""
    n_rows = lay.shape[0]
    out = np.full(((n_rows + 1) * (n_cols + 1), 2), np.nan)
    for r in range(n_rows):
        for c in range(n_cols):
            q = quads[lay[r, c]] + trans[r, c]
            for k, (di, dj) in enumerate(((0, 0), (0, 1), (1, 1), (1, 0))):
                g = grid_id(r + di, c + dj, n_cols)
                if np.isnan(out[g, 0]):
                    out[g] = q[k]
    return out


def bring_to_pressure(asm: Assembly, p_target: float, p_tol: float = 1e-4, fire: FireParams | None = None,
                      dphi: float = 1e-3) -> dict:
    """Bring the granular pressure of the assembly to p_target (|p - p_t| < p_tol p_t).

    The jamming protocol (`enumjam.protocols.jam_cell`) with the assembly's own free mask (outer
    vertices clamped unless released): affine isotropic compression of disks, vertices and rest
    lengths about the vertex centroid, FIRE, bisection.  If the assembly starts above the target it
    is first dilated by the same steps until p < p_t.
    """
    from .protocols import jam_cell

    cell = asm.cell
    fire = fire or assembly_fire()
    p = P.pressure(cell)
    if abs(p - p_target) < p_tol * p_target:
        return {"status": 0, "pressure": p, "dilations": 0}
    k = 0
    while p > p_target:
        s = math.sqrt(1.0 + dphi)
        cell.affine(np.eye(2) * s, scale_rest=True)
        minimize(cell, fire)
        p = P.pressure(cell)
        k += 1
        if k > 10000:
            raise EnumjamError("could not dilate the assembly below the target pressure")
    res = jam_cell(cell, p_target=p_target, p_tol=p_tol, dphi=dphi, fire=fire)
    return {"status": res.status, "pressure": res.pressure, "dilations": k}


# ====================================================================== stress, contacts
def stress_report(cell: Cell) -> dict:
    """Granular pressure (the target), total stress (pp + pb + every spring once) over total area."""
    t = P.stress_terms(cell)
    g = t["pp"] + t["pb"]
    tot = g + t["bb"]
    return {"pressure": 0.5 * float(g[0, 0] + g[1, 1]), "pressure_total": 0.5 * float(tot[0, 0] + tot[1, 1]),
            "stress": [float(g[0, 0]), float(g[1, 1]), float(g[0, 1])],
            "stress_total": [float(tot[0, 0]), float(tot[1, 1]), float(tot[0, 1])],
            "area": cell.area(), "phi": cell.phi()}


def contact_sets(cell: Cell) -> list:
    """Per cell, the set of its contacts: ('pp', j, k) and ('pb', j, wall index 0..3)."""
    it = P.interactions(cell, 0.0)
    disk_cell = np.repeat(np.arange(cell.n_cells), np.diff(cell.cell_start))
    out = [set() for _ in range(cell.n_cells)]
    for (j, k) in it.pp_ij:
        out[disk_cell[j]].add(("pp", int(min(j, k)), int(max(j, k))))
    for (j, _, _), w in zip(it.pb_jab, it.pb_wall):
        out[int(w) // 4].add(("pb", int(j), int(w) % 4))
    return out


def changed_cells(before: list, after: list) -> list:
    return [c for c, (a, b) in enumerate(zip(before, after)) if a != b]


# ====================================================================== linear response
def _basis_fields(cell: Cell) -> np.ndarray:
    """(2N+2V, 4) affine displacement fields B_k (x - c), B_k = E_xx, E_xy, E_yx, E_yy."""
    c = cell.center()
    X = np.vstack([cell.pos, cell.verts]) - c
    U = np.zeros((2 * len(X), 4))
    U[0::2, 0] = X[:, 0]       # E_xx: dx = x
    U[0::2, 1] = X[:, 1]       # E_xy: dx = y   (simple shear x += gamma y)
    U[1::2, 2] = X[:, 0]       # E_yx: dy = x
    U[1::2, 3] = X[:, 1]       # E_yy: dy = y
    return U


def e_theta(theta: float) -> np.ndarray:
    """vec(R^T E R) in the basis (E_xx, E_xy, E_yx, E_yy): clockwise rotation by theta, then x += gamma y."""
    cth, sth = math.cos(theta), math.sin(theta)
    R = np.array([[cth, sth], [-sth, cth]])
    Et = R.T @ np.array([[0.0, 1.0], [0.0, 0.0]]) @ R
    return np.array([Et[0, 0], Et[0, 1], Et[1, 0], Et[1, 1]])


@dataclass
class LinearResponse:
    """M (4x4, see module docstring), the area, and the non-affine solution fields."""
    M: np.ndarray
    area: float
    free_idx: np.ndarray
    relax: np.ndarray          # (n_free, 4): -H_ff^+ Xi_k, non-affine response to unit B_k
    U: np.ndarray              # (2N+2V, 4) affine fields
    solver: str

    def G(self, theta) -> np.ndarray:
        th = np.atleast_1d(np.asarray(theta, dtype=float))
        return np.array([e_theta(t) @ self.M @ e_theta(t) for t in th])

    def C(self) -> np.ndarray:
        """3x3 stiffness for deformation gradients F = I + [[e_xx, gamma], [0, e_yy]]: rows/cols
        (e_xx, e_yy, gamma); C[2, 2] = G(0)."""
        idx = [0, 3, 1]
        return self.M[np.ix_(idx, idx)]

    def displacement(self, theta: float, gamma: float) -> np.ndarray:
        """Full DOF displacement (unrotated frame) at strain gamma: affine + non-affine."""
        e = e_theta(theta)
        d = gamma * (self.U @ e)
        d[self.free_idx] += gamma * (self.relax @ e)
        return d


def linear_response(cell: Cell, sparse: bool | None = None) -> LinearResponse:
    """G(theta) for any walled Cell by linear response (MODEL.md protocol 3), rattler DOFs dropped."""
    H = P.hessian(cell, free_only=False, sparse=True).tocsr()
    U = _basis_fields(cell)
    diag = H.diagonal()
    free = np.flatnonzero(cell.free & (np.abs(diag) > 0))
    A = cell.area()
    HU = H @ U
    aff = U.T @ HU
    Xi = HU[free]
    Hff = H[free][:, free]
    nf = len(free)
    if sparse is None:
        sparse = nf > 200
    if nf == 0:
        Z = np.zeros((0, 4))
        solver = "none"
    elif sparse:
        solver = "splu"
        lu = spla.splu(Hff.tocsc())
        Z = lu.solve(Xi)
        if not np.all(np.isfinite(Z)) or np.linalg.norm(Hff @ Z - Xi) > 1e-8 * max(np.linalg.norm(Xi), 1e-300):
            solver = "lsqr"
            Z = np.column_stack([spla.lsqr(Hff, Xi[:, k], atol=1e-14, btol=1e-14)[0] for k in range(4)])
    else:
        Hd = Hff.toarray()
        try:
            cf = sla.cho_factor(Hd)
            Z = sla.cho_solve(cf, Xi)
            solver = "cholesky"
        except sla.LinAlgError:
            w, V = np.linalg.eigh(Hd)
            keep = np.abs(w) > 1e-12 * np.abs(w).max()
            Z = V[:, keep] @ ((V[:, keep].T @ Xi) / w[keep, None])
            solver = "pinv"
    M = (aff - Xi.T @ Z) / A
    return LinearResponse(0.5 * (M + M.T), A, free, -Z, U, solver)


# ====================================================================== Falk-Langer
def falk_langer(r0: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Best-fit deformation F = X Y^{-1} (paper Eq. d2min), X = sum r r0^T, Y = sum r0 r0^T."""
    X = r.T @ r0
    Y = r0.T @ r0
    return X @ np.linalg.inv(Y)


def cell_vertex_offsets(cell: Cell, verts: np.ndarray | None = None) -> np.ndarray:
    """(C, 4, 2): each cell's vertices minus the centroid of its four vertices."""
    v = cell.verts if verts is None else verts
    q = v[cell.cell_verts]
    return q - q.mean(axis=1, keepdims=True)


def nonaffine(cell: Cell, verts0: np.ndarray, verts: np.ndarray, gamma: float) -> np.ndarray:
    """F_xy - gamma of every cell (frame of verts0 / verts)."""
    r0 = cell_vertex_offsets(cell, verts0)
    r = cell_vertex_offsets(cell, verts)
    return np.array([falk_langer(r0[c], r[c])[0, 1] - gamma for c in range(cell.n_cells)])


def nonaffine_linear(cell: Cell, lr: LinearResponse, theta: float, gammas) -> np.ndarray:
    """(steps, C) F_xy - gamma predicted by linear response, in the frame rotated by theta."""
    cth, sth = math.cos(theta), math.sin(theta)
    R = np.array([[cth, sth], [-sth, cth]])
    n2 = 2 * cell.n
    v0 = cell.verts @ R.T
    out = []
    for g in gammas:
        d = lr.displacement(theta, g)[n2:].reshape(-1, 2)
        out.append(nonaffine(cell, v0, (cell.verts + d) @ R.T, g))
    return np.array(out)


# ====================================================================== shear protocol
def _newton_polish(cell: Cell, iters: int = 3) -> None:
    """Newton steps on the free DOFs with the contact set fixed, kept only while |F| decreases."""
    for _ in range(iters):
        U0, F = P.energy_forces(cell)
        free = np.flatnonzero(cell.free)
        f0 = np.abs(F[free]).max() if len(free) else 0.0
        if f0 == 0.0:
            return
        H = P.hessian(cell, free_only=True, sparse=True)
        diag = H.diagonal()
        live = np.flatnonzero(np.abs(diag) > 0)
        try:
            if len(live) > 2500:
                dx = spla.spsolve(H[live][:, live].tocsc(), F[free][live])
            else:
                dx = sla.solve(H[live][:, live].toarray(), F[free][live], assume_a="sym")
        except (sla.LinAlgError, RuntimeError):
            return
        x = cell.x
        x_new = x.copy()
        x_new[free[live]] += dx
        U1, F1 = P.energy_forces(cell, x_new)
        if np.abs(F1[free]).max() < f0 and U1 <= U0 + 1e-18:
            cell.set_x(x_new)
        else:
            return


def shear_protocol(cell: Cell, theta: float, n_steps: int = 10, dgamma: float = 5e-9,
                   fire: FireParams | None = None, polish: bool = True) -> dict:
    """The paper's quasistatic shear (MODEL.md protocol 3) of any walled Cell (single or assembly).

    Rotate clockwise by theta, then n_steps of x += dgamma y (all disks and vertices, about the
    centre), minimise the free DOFs (FIRE, then Newton polish with the contact set fixed), record
    Sigma = -Sigma_xy of the total stress and F_xy - gamma of every cell.  G is the slope of the
    least-squares line through (gamma, Sigma) including gamma = 0; 1 - R^2 of that fit is reported.
    """
    fire = fire or assembly_fire()
    c = cell.copy()
    c.rotate(theta)
    minimize(c, fire)          # the reference state relaxed as tightly as the sheared ones
    if polish:
        _newton_polish(c)
    v0 = c.verts.copy()
    before = contact_sets(c)
    gam = [0.0]
    sig = [-P.stress(c)[0, 1]]
    na = []
    for k in range(1, n_steps + 1):
        c.shear(dgamma)
        minimize(c, fire)
        if polish:
            _newton_polish(c)
        gam.append(k * dgamma)
        sig.append(-P.stress(c)[0, 1])
        na.append(nonaffine(c, v0, c.verts, k * dgamma))
    gam, sig = np.array(gam), np.array(sig)
    A = np.vstack([gam, np.ones_like(gam)]).T
    coef, *_ = np.linalg.lstsq(A, sig, rcond=None)
    resid = sig - A @ coef
    ss = np.sum((sig - sig.mean()) ** 2)
    one_m_r2 = float(np.sum(resid ** 2) / ss) if ss > 0 else 0.0
    return {"G": float(coef[0]), "one_minus_r2": one_m_r2, "gamma": gam, "sigma": sig,
            "nonaffine": np.array(na), "rearranged_cells": changed_cells(before, contact_sets(c))}


# ====================================================================== sweeps
# Pressure/angle grids and the lambda fits are those of the single-cell mechanics (issue 4), reused.
from .mechanics.compression import fit_lambda as _fit_lambda, fit_sinusoid, parse_pressures, pressure_grid, theta_grid  # noqa: E402,F401


def compress(asm: Assembly, pressures, fire: FireParams | None = None, p_tol: float = 1e-4):
    """MODEL.md protocol 4 compression along the family: yields (p_target, Assembly copy, info).

    Each state is the previous one compressed (`bring_to_pressure`: affine compression of disks,
    vertices and rest lengths, relaxation of disks and inner / released vertices, bisection).
    Rearrangements: the cells whose contact set differs from the previous pressure
    (``changed_cells``) and from the first state (``rearranged_cells``).
    """
    cur = asm.copy()
    first = None
    prev = None
    for p in sorted(float(v) for v in pressures):
        res = bring_to_pressure(cur, p, p_tol=p_tol, fire=fire)
        if res["status"] != 0:
            raise EnumjamError(f"compression of the assembly to p = {p:g} failed (status {res['status']})")
        now = contact_sets(cur.cell)
        first = now if first is None else first
        info = {"status": res["status"], "changed_cells": changed_cells(prev, now) if prev else [],
                "rearranged_cells": changed_cells(first, now)}
        info.update(stress_report(cur.cell))
        prev = now
        yield p, cur.copy(), info


def modulus_sweep(asm: Assembly, pressures, thetas, method: str = "linear", n_steps: int = 10,
                  dgamma: float = 5e-9, fire: FireParams | None = None) -> dict:
    """G(theta, p) of an assembly along its compression, lambda fits, and the non-affine measure.

    Fits (`enumjam.mechanics.compression`): per theta G = G0 + lambda p over the pressures whose
    contact network equals that of the first pressure; lambda(theta) = lambda_a sin(4 (theta -
    theta_0)) + lambda_dc.  The non-affine measure F_xy - gamma (per cell, per shear step
    gamma_k = k dgamma) is kept in full at the first (lowest) pressure -- the paper's figure -- and
    as max |F_xy - gamma| for every (p, theta).  With ``linear`` it is the linear-response
    prediction at the same strains (exactly linear in gamma).
    """
    if method not in ("linear", "shear"):
        raise EnumjamError(f"unknown method {method!r}: choose linear or shear")
    thetas = np.asarray(thetas, float)
    pressures = np.sort(np.asarray(pressures, float))
    G = np.zeros((len(pressures), len(thetas)))
    one_m_r2 = np.zeros_like(G)
    na_max = np.zeros_like(G)
    na_first = None
    states, rear, stresses, Cs, use = [], [], [], [], []
    gammas = dgamma * np.arange(1, n_steps + 1)
    for ip, (p, st, info) in enumerate(compress(asm, pressures, fire=fire)):
        cell = st.cell
        states.append(st)
        stresses.append(info)
        use.append(not info["rearranged_cells"])
        if info["rearranged_cells"]:
            rear.append({"index": ip, "pressure": p, "cells": info["rearranged_cells"],
                         "changed_from_previous": info["changed_cells"], "during": "compression"})
        lr = linear_response(cell) if method == "linear" else None
        na_p = []
        for it, th in enumerate(thetas):
            if method == "linear":
                G[ip, it] = lr.G(th)[0]
                na = nonaffine_linear(cell, lr, th, gammas)
            else:
                r = shear_protocol(cell, th, n_steps=n_steps, dgamma=dgamma, fire=fire)
                G[ip, it] = r["G"]
                one_m_r2[ip, it] = r["one_minus_r2"]
                na = r["nonaffine"]
                if r["rearranged_cells"]:
                    rear.append({"index": ip, "pressure": p, "theta": float(th),
                                 "cells": r["rearranged_cells"], "during": "shear"})
            na_max[ip, it] = float(np.abs(na).max()) if na.size else 0.0
            na_p.append(na)
        if lr is not None:
            Cs.append(lr.C())
        if ip == 0:
            na_first = np.array(na_p)
    out = {"theta": thetas, "pressures": pressures, "G": G, "rearrangements": rear, "method": method,
           "pressure_measured": [s["pressure"] for s in stresses],
           "pressure_total": [s["pressure_total"] for s in stresses],
           "stress_total": [s["stress_total"] for s in stresses], "phi": [s["phi"] for s in stresses],
           "n_used": int(sum(use)),
           "nonaffine": {"pressure": float(pressures[0]), "gamma": gammas, "theta": thetas,
                         "F_xy_minus_gamma": na_first,     # [theta][step][cell]
                         "max_abs": na_max},                 # [p][theta]
           "states": states}
    if sum(use) >= 2:
        G0, lam, q = _fit_lambda(pressures, G, np.array(use))
        la, th0, ldc, r2 = fit_sinusoid(thetas, lam) if len(thetas) >= 3 else (float("nan"),) * 4
        out.update({"G0": G0, "lambda": lam, "lambda_fit_1mR2": q, "lambda_a": la, "theta_0": th0,
                    "lambda_dc": ldc, "fit_r2": r2})
    else:
        out.update({"G0": None, "lambda": None, "lambda_fit_1mR2": None, "lambda_a": None,
                    "theta_0": None, "lambda_dc": None, "fit_r2": None})
    if method == "linear":
        out["C"] = np.array(Cs)
    else:
        out["one_minus_r2"] = one_m_r2
    return out


def single_cell_sweep(cell: Cell, pressures, thetas, eps_bb: float | None = None, method="linear",
                      fire: FireParams | None = None, **kw) -> dict:
    """The single flw cell under the same protocol: an assembly of 1 x 1 (every vertex clamped).

    With ``eps_bb`` the springs are given that stiffness at the same geometry (vertices clamped
    from here on, so the onset shape is kept)."""
    asm = build(cell, 1, 1, eps_bb=eps_bb, fire=fire)
    return modulus_sweep(asm, pressures, thetas, method=method, fire=fire, **kw)


def hypostatic_packing(n: int = 4, eps_bb: float = 0.1, eps_pb: float = 1.0, seeds=range(200)):
    """The first seed whose jammed N-disk flw cell (protocol 1) is hypostatic, stable, rattler-free.

    A stand-in for a catalog entry (issue 3); returns (cell, seed)."""
    from .contacts import analyze
    from .protocols import jam

    for s in seeds:
        r = jam("flw", n, seed=int(s), eps_pb=eps_pb, eps_bb=eps_bb)
        if not r.ok:
            continue
        net = analyze(r.cell)
        if net.stability == "hypostatic" and net.n_rattlers == 0 and net.stable:
            return r.cell, int(s)
    raise EnumjamError(f"no hypostatic rattler-free flw packing of N={n} among the seeds tried")
