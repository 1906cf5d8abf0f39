"""Protocols of the paper's Methods, as fixed by docs/model.md.

1. ``jam``: jamming onset.  From random centres at phi0 < 1e-3 (``paper``) or at a moderate phi0
   (``fast``), compress affinely, phi -> phi (1 + dphi) (linear scale (1 + dphi)^(-1/2) of disks,
   vertices, lattice and rest lengths about the centre), minimize with FIRE, and bisect:
   p < p_t: keep going; p > p_t: restore the previous state and halve dphi; stop at
   |p - p_t| / p_t < tol.  p is the granular (pp + pb) pressure.
2. ``compress_to``: above jamming, every vertex clamped, affine compression then disks-only FIRE.
3. shear steps live in `enumjam.mechanics.shear`.
The whole jamming loop runs in Numba: one call per cell.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from .cell import Cell, random_cell, validate
from .criterion import (
    FLOOR_ACCEPT,
    floor_coefficient,
    needs_recentring,
    relative_ftol,
    step_budget,
)
from .errors import EnumjamError
from .fire import (
    B_OK,
    B_S,
    P_MAXSTEPS,
    P_VMASS,
    S_FMAX,
    S_STEP,
    S_W,
    FireParams,
    fire_init,
    fire_reset,
    fire_run,
    free_index,
    nl_new,
    params_for,
)
from .potentials import polygon_area

PROTOCOLS = {"paper": 5e-4, "fast": 0.3, "discover": 0.05}   # initial packing fraction of each protocol
# "discover" is not the ladder: growth, bracket and secant (`enumjam.discover`; phi0 per boundary there)
RETRY_VERTEX_MASS = 3.0   # flw: a compression FIRE could not finish is redone with this vertex mass,
RETRY_VERTEX_MASS_2 = 10.0   # ... and once more with this one if that fails too (stiff walls),
RETRY_STEPS_2 = 4            # with this many times FIRE's step budget
P_RESOLUTION = 10.0   # pressure band >= P_RESOLUTION x the force tolerance (units sigma_s = 1)


@njit(cache=True)
def _scale(x, lattice, rest, n, nv, s, periodic):
    """Isotropic affine scale by s about the vertex centroid (walled) or the origin (pbc)."""
    cx = 0.0
    cy = 0.0
    if not periodic and nv > 0:
        for v in range(nv):
            cx += x[2 * (n + v)]
            cy += x[2 * (n + v) + 1]
        cx /= nv
        cy /= nv
    for i in range(n + nv):
        x[2 * i] = cx + s * (x[2 * i] - cx)
        x[2 * i + 1] = cy + s * (x[2 * i + 1] - cy)
    for a in range(2):
        for b in range(2):
            lattice[a, b] *= s
    for k in range(len(rest)):
        rest[k] *= s


@njit(cache=True)
def _area(x, lattice, cell_verts, n, periodic):
    if periodic:
        return abs(lattice[0, 0] * lattice[1, 1] - lattice[0, 1] * lattice[1, 0])
    return polygon_area(x, cell_verts, n)


@njit(cache=True)
def _extent(x, lattice, periodic):
    """max |x_i| over the DOFs (and the lattice entries of a periodic cell): sets the float64 floor."""
    X = 0.0
    for i in range(len(x)):
        X = max(X, abs(x[i]))
    if periodic:
        for a in range(2):
            for b in range(2):
                X = max(X, abs(lattice[a, b]))
    return X


@njit(cache=True, error_model="numpy")
def jam_loop(x, free, radii, lattice, cell_start, cell_verts, springs, rest, eps, periodic, n, prm,
             p_target, p_tol, dphi0, max_compressions, ftol_rel, kfloor):
    """Compress-minimize-bisect to the target pressure (x, lattice, rest modified in place).

    Returns (status, pressure, n_compressions, n_fire_steps, max_force), status a key of `STATUS`.
    Each compression is minimized to ftol = max(ftol_rel, kfloor max|x|) (`enumjam.criterion`:
    the relative tolerance bounded below by the float64 force floor at the current coordinates)
    and then decided: |p - p_t| < max(p_tol p_t, min(P_RESOLUTION ftol, 1e-2 p_t)) reached (the
    pressure of a state with residual forces ftol is known only to ~ftol / sigma_s: at the float64
    floor the band widens to what can be resolved, never beyond 1 %; at the defaults
    p_tol p_t = 1e-11 > 10 x 1e-13, unchanged), p > p_t restore the previous state and halve
    dphi, else keep it.  A FIRE run out of steps with max |F| < FLOOR_ACCEPT x the floor estimate
    (good to a factor ~2) is at the float64 floor and counts as converged: that only turns a
    failure into a success, never changes a converged run.  So does the one retry of a flw
    compression that FIRE could not finish (max steps or the uphill limit): it is redone from its
    start with wall vertices of mass RETRY_VERTEX_MASS (`FireParams.vertex_mass`), kept for the rest
    of the run, and if that fails too, once more with RETRY_VERTEX_MASS_2 and RETRY_STEPS_2 times the
    step budget (stiff walls, eps_pb >= 100: a vertex carries the lever-rule share of every stiff
    wall contact on its two walls).  A FIRE failure (`enumjam.fire.FIRE_STATUS` s = 1, 2, 3) ends
    the loop with status 2 + s.
    """
    nv = (len(x) - 2 * n) // 2
    xs = x.copy()
    ls = lattice.copy()
    rs = rest.copy()
    m = len(x)
    F = np.zeros(m)
    v = np.zeros(m)
    fidx = free_index(free)
    nl, nlb = nl_new(radii)
    max_steps = int(prm[P_MAXSTEPS])
    movable_walls = nv > 0 and free[2 * n:].any()
    dphi = dphi0
    total_steps = 0
    st = fire_init(prm)
    p = 0.0
    fmax = 0.0
    for it in range(max_compressions):
        xs[:] = x
        ls[:, :] = lattice
        rs[:] = rest
        s = 1.0 / math.sqrt(1.0 + dphi)
        _scale(x, lattice, rest, n, nv, s, periodic)
        nlb[B_S] *= s
        floor = kfloor * _extent(x, lattice, periodic)
        ftol = max(ftol_rel, floor)
        while True:
            v[:] = 0.0
            fire_reset(st, prm)
            status, nl = fire_run(x, v, F, st, fidx, radii, lattice, cell_start, cell_verts, springs,
                                  rest, eps, periodic, n, prm, ftol, max_steps, nl, nlb)
            total_steps += int(st[S_STEP])
            if status == 1 and st[S_FMAX] < FLOOR_ACCEPT * floor:
                status = 0   # out of steps at the float64 floor: as converged as float64 allows
            if not ((status == 1 or status == 2) and movable_walls
                    and (prm[P_VMASS] == 1.0 or prm[P_VMASS] == RETRY_VERTEX_MASS)):
                break
            # the flw ring near FIRE's stability limit: redo this compression from its start with
            # heavier vertices (the same minima, another path), and keep them for the rest of the run
            prm = prm.copy()
            if prm[P_VMASS] == RETRY_VERTEX_MASS:
                max_steps *= RETRY_STEPS_2
            prm[P_VMASS] = RETRY_VERTEX_MASS if prm[P_VMASS] == 1.0 else RETRY_VERTEX_MASS_2
            x[:] = xs
            lattice[:, :] = ls
            rest[:] = rs
            _scale(x, lattice, rest, n, nv, s, periodic)
            nlb[B_OK] = 0.0
        if status != 0:
            return 2 + status, p, it + 1, total_steps, st[S_FMAX]
        p = st[S_W] / (2.0 * _area(x, lattice, cell_verts, n, periodic))
        fmax = st[S_FMAX]
        if abs(p - p_target) < max(p_tol * p_target, min(P_RESOLUTION * ftol, 1e-2 * p_target)):
            return 0, p, it + 1, total_steps, fmax
        if p > p_target:
            x[:] = xs
            lattice[:, :] = ls
            rest[:] = rs
            nlb[B_OK] = 0.0
            dphi *= 0.5
            if dphi < 1e-15:
                return 1, p, it + 1, total_steps, fmax
    return 2, p, max_compressions, total_steps, fmax


@dataclass
class JamResult:
    cell: Cell
    status: int
    pressure: float
    n_compressions: int
    n_fire_steps: int
    max_force: float
    seconds: float
    escapes: int = 0     # saddles left by `escape_saddles` (0: the paper protocol's own end state)

    @property
    def ok(self) -> bool:
        return self.status == 0


STATUS = {0: "reached target", 1: "bisection exhausted (dphi < 1e-15)", 2: "too many compressions",
          3: "FIRE: max steps", 4: "FIRE: too many uphill steps in a row",
          5: "FIRE: non-finite energy (coincident bodies)",
          6: "a disk outside the walls (the flexible ring closed around part of the disks)"}
ESCAPED = 6


def contained(cell: Cell, status: int) -> int:
    """The status of a jam that reached the target with a disk outside the walls is `ESCAPED`: a
    flexible ring that closed around part of the disks is not a packing (`Cell.encloses_disks`)."""
    return ESCAPED if status == 0 and not cell.encloses_disks() else int(status)


def degenerate(cell: Cell) -> bool:
    """An end state nothing can be computed on: non-finite coordinates, a flexible ring collapsed
    to nothing (rest lengths or polygon area zero: a failed search in which ring and disks shrank
    apart), or a fixed-wall box smaller than its disks' area.  Only a failed jam can end so; its state
    is not analysed, reported or restarted from."""
    if not np.isfinite(cell.x).all():
        return True
    if len(cell.springs):     # a flexible ring (flw): rest lengths or polygon area gone
        return bool(float(cell.rest.min()) <= 0.0 or not cell.area() > 0.0)
    # fixed walls: a box scaled down past its disks (seen: area 4.5e-13 after a failed fxw N = 4 search)
    return bool(cell.nv and not (cell.area() > 0.0 and cell.disk_area() < cell.area()))


FAILED_FIRE = (3, 4, 5)   # the statuses that are a FIRE failure (before the split: all were 3)


def jam_cell(cell: Cell, p_target: float = 1e-7, p_tol: float = 1e-4, dphi: float = 2e-3,
             fire: FireParams | None = None, max_compressions: int = 200_000) -> JamResult:
    """Run protocol 1 on ``cell`` (modified in place)."""
    default = fire is None
    fire = params_for(cell, fire)
    ftol_rel = relative_ftol(fire.ftol, p_target)
    if default:   # FIRE needs ~sqrt(k_max / k_min) steps, k_min ~ p_t along the softest modes
        fire.max_steps = max(fire.max_steps, step_budget(cell, p_target))
    if needs_recentring(cell, ftol_rel):
        cell.translate(-cell.center())
    t0 = time.perf_counter()
    x = cell.x
    lattice = cell.lattice.copy()
    rest = cell.rest.copy()
    radii, _, cs, cv, spr, _, eps, per, n = cell.kernel_args()
    status, p, nc, ns, fmax = jam_loop(x, cell.free, radii, lattice, cs, cv, spr, rest, eps, per, n,
                                       fire.array(), p_target, p_tol, dphi, max_compressions, ftol_rel,
                                       floor_coefficient(cell))
    cell.set_x(x)
    cell.lattice = lattice
    cell.rest = rest
    return JamResult(cell, contained(cell, status), float(p), int(nc), int(ns), float(fmax),
                     time.perf_counter() - t0)


def jam(bc: str, n: int, ratio: float = 1.4, seed: int = 0, p_target: float = 1e-7,
        eps_pb: float = 1.0, eps_bb: float = 1.0, protocol: str = "paper", p_tol: float = 1e-4,
        fire: FireParams | None = None, escape: int = 0, version: int | None = None) -> JamResult:
    """A seeded, reproducible jammed cell: random start (protocol's phi0) then `jam_cell`;
    ``escape`` > 0: leave an unstable end state that many times at most (`escape_saddles`).
    ``protocol="discover"`` is one discovery sample (`enumjam.discover.sample`: its restarts of unstable
    end states included) of sampler ``version`` (None: the current one)."""
    validate(bc, n, ratio, eps_pb, eps_bb, p_target)
    if protocol not in PROTOCOLS:
        raise EnumjamError(f"unknown protocol {protocol!r}: choose one of {', '.join(PROTOCOLS)}")
    if not (isinstance(escape, int) and escape >= 0):
        raise EnumjamError(f"escape must be a non-negative integer, got {escape!r}")
    if version is not None and protocol != "discover":
        raise EnumjamError("a sampler version is a choice of the discover protocol only")
    if protocol == "discover":
        from .discover import sample, sampler
        sampler(bc, version)                    # an unknown version is refused before any work
        res = sample(bc, n, ratio, seed, p_target, eps_pb, eps_bb, p_tol, fire, version)[0]
    else:
        cell = random_cell(bc, n, ratio, seed, PROTOCOLS[protocol], eps_pb=eps_pb, eps_bb=eps_bb)
        res = jam_cell(cell, p_target=p_target, p_tol=p_tol, fire=fire)
    return escape_saddles(res, p_target, p_tol, fire, escape) if escape else res


ESCAPE_STEP = 1e-2   # displacement (sigma_s, largest DOF) along the softest mode that leaves a saddle


def softest_mode(cell: Cell) -> tuple[float, np.ndarray]:
    """(lambda_min, v): the lowest eigenpair of the Hessian over every free DOF, rattlers included and
    the rigid-body modes projected out (`enumjam.contacts.rigid_modes`); v over all DOFs, zero on the
    clamped ones.  lambda_min < 0 is a saddle: the energy falls along +-v."""
    from .contacts import complement, rigid_modes
    from .potentials import hessian

    H = hessian(cell)
    B = complement(rigid_modes(cell, cell.free.copy()), len(H))
    w, V = np.linalg.eigh(B.T @ H @ B)
    v = np.zeros(len(cell.x))
    v[cell.free] = B @ V[:, 0]
    return float(w[0]), v


def escape_saddles(res: JamResult, p_target: float = 1e-7, p_tol: float = 1e-4,
                   fire: FireParams | None = None, tries: int = 3) -> JamResult:
    """Leave an unstable end state of a jam: while `enumjam.contacts.analyze` finds it not mechanically
    stable, displace it by ESCAPE_STEP along its softest mode (`softest_mode`: a negative eigenvalue
    at a saddle, e.g. a chain of disks between walls that buckles sideways) and run protocol 1 again
    from there (`jam_cell`: compress, minimize, restore and halve to p_t), at most ``tries`` times.
    Not part of the paper protocol, which rejects such states (docs/model.md); `jam(escape=K)` and
    ``enumjam jam --escape K`` opt in.  Returns the last result with ``escapes`` set and the work of
    every attempt summed."""
    from .contacts import analyze

    out = res
    for k in range(tries):
        if out.status != 0 or analyze(out.cell).stable:
            break
        cell = out.cell.copy()
        _, v = softest_mode(cell)
        x = cell.x.copy()
        x += ESCAPE_STEP * v / max(float(np.abs(v).max()), 1e-300)
        cell.set_x(x)
        nxt = jam_cell(cell, p_target=p_target, p_tol=p_tol, fire=fire)
        nxt.n_compressions += out.n_compressions
        nxt.n_fire_steps += out.n_fire_steps
        nxt.seconds += out.seconds
        nxt.escapes = k + 1
        out = nxt
    return out


def compress_to(cell: Cell, p_target: float, p_tol: float = 1e-4, fire: FireParams | None = None,
                dphi: float = 1e-3) -> JamResult:
    """Protocol 2: clamp every vertex, compress affinely (disks, vertices, L0) and relax the disks."""
    cell.clamp_vertices()
    return jam_cell(cell, p_target=p_target, p_tol=p_tol, dphi=dphi, fire=fire)
