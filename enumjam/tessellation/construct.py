"""Construction of tessellated assemblies: copies of flw cells sharing walls (docs/model.md protocol 4).

An assembly is the *same* `enumjam.cell.Cell` as a single cell, with C = n_rows * n_cols cells:
``cell_start`` (C+1), ``cell_verts`` (C, 4) counter-clockwise indices into one shared vertex array,
every spring listed once.  The kernels need nothing new: disks of cell c interact with each other
and with the four walls of cell c only; the mechanics of `enumjam.mechanics` act on it unchanged.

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
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import potentials as P
from ..cell import Cell
from ..errors import EnumjamError
from ..fire import FireParams, minimize, params_for
from .grid import boundary_vertices, grid_id

P_JAM = 1e-7


def assembly_fire(cell: Cell | None = None) -> FireParams:
    """FIRE parameters for assemblies: those of single cells (`enumjam.fire.params_for`: time step
    scaled to the stiffest interaction) but 5e6 steps at most (a compressed assembly with released
    outer vertices buckles through slow, nearly floppy modes)."""
    p = params_for(cell) if cell is not None else FireParams()
    p.max_steps = 5_000_000
    return p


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
                "n_outer_vertices": len(self.boundary), "n_released": len(self.release),
                "n_free_dof": c.n_free()}

    def copy(self) -> Assembly:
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
    if n_rows * n_cols == 1 and len(release):
        raise EnumjamError("a 1 x 1 assembly is the single cell, every vertex clamped (docs/model.md, "
                           "protocol 2): releasing outer vertices needs at least two cells")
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
    # (rest length: the mean over the one or two tiles that share the edge)
    springs, rest = [], []
    for i in range(nvr):
        for j in range(n_cols):
            L = ([rests[lay[i, j]][0]] if i < n_rows else []) + ([rests[lay[i - 1, j]][2]] if i > 0 else [])
            springs.append((grid_id(i, j, n_cols), grid_id(i, j + 1, n_cols)))
            rest.append(float(np.mean(L)))
    for i in range(n_rows):
        for j in range(nvc):
            L = ([rests[lay[i, j]][3]] if j < n_cols else []) + ([rests[lay[i, j - 1]][1]] if j > 0 else [])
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
        steps, _, _, ok = minimize(cell, fire or assembly_fire(cell))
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
    from ..protocols import jam_cell

    cell = asm.cell
    fire = fire or assembly_fire(cell)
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
