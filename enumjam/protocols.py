"""Protocols of the paper's Methods, as fixed by MODEL.md.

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
from .errors import EnumjamError
from .fire import (params_for, B_OK, B_S, P_FTOL, P_FTOL_DECIDE, P_MAXSTEPS, P_SAFETY, S_FMAX, S_STEP, S_W,
                   FireParams, fire_init, fire_run, free_index, nl_new)
from .potentials import polygon_area

PROTOCOLS = {"paper": 5e-4, "fast": 0.3, "discover": 0.05}   # initial packing fraction of each protocol
# "discover" is not the ladder: growth, bracket and secant (`enumjam.discover`; phi0 per boundary there)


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


@njit(cache=True, error_model="numpy")
def jam_loop(x, free, radii, lattice, cell_start, cell_verts, springs, rest, eps, periodic, n, prm,
             p_target, p_tol, dphi0, max_compressions, check):
    """Compress-minimize-bisect to the target pressure (x, lattice, rest modified in place).

    Returns (status, pressure, n_compressions, n_fire_steps, max_force, n_early, n_mismatch):
    status 0 reached the target, 1 dphi underflow (bisection exhausted), 2 too many compressions,
    3 FIRE did not converge.

    Early decisions (``prm[P_FTOL_DECIDE] > 0``; off by default).  After a compression FIRE runs
    to the loose tolerances t = ftol_decide, ftol_decide/100, ... and finally to ftol; every stage
    continues the previous one exactly, so running all stages is the single FIRE run of the plain
    protocol.  At a loose stage with pressure p, largest free force fmax and area A, a compression
    that overshot,  p - C fmax (N + V) / (2 A) > p_t (1 + p_tol)  (C = decide_safety),  is decided
    at once: the previous state is restored and dphi halved.  The restored state is the one the
    plain protocol restores, so the run stays bitwise that of the plain protocol whenever the
    decision is the one the full minimization would make; ``check`` = True finishes every
    early-decided minimization on a copy and counts the decisions that differ (n_mismatch).
    Why it is off: the bound is not a proof for FIRE.  With ftol_decide = 1e-9 and C = 1e4 the
    paper protocol made no wrong decision over 30 seeds x {pbc, fxw, flw} x N = {4, 8}, but the
    fast protocol did (fxw, N = 8, seed 5, compression 384): the minimization sat near a saddle
    with p = 4.54e-6 unchanged from fmax = 1e-7 down to fmax = 1e-10 (|dp| 2A / fmax ~ 1e6) and
    then unjammed to p = 0, so that seed reached another packing.  A residual-force test cannot
    tell a saddle from a minimum (a Hessian test could); the gain was only 2-4 % of the steps.
    States below the target are never decided early: keeping an unconverged state changes the
    rest of the run, and the deferred relaxation costs the same steps in the next compression.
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
    ftol = prm[P_FTOL]
    t0 = prm[P_FTOL_DECIDE]
    C = prm[P_SAFETY] * (n + nv)
    max_steps = int(prm[P_MAXSTEPS])
    p_lo = p_target * (1.0 - p_tol)
    p_hi = p_target * (1.0 + p_tol)
    dphi = dphi0
    total_steps = 0
    n_early = 0
    n_bad = 0
    p = 0.0
    fmax = 0.0
    for it in range(max_compressions):
        xs[:] = x
        ls[:, :] = lattice
        rs[:] = rest
        s = 1.0 / math.sqrt(1.0 + dphi)
        _scale(x, lattice, rest, n, nv, s, periodic)
        nlb[B_S] *= s
        v[:] = 0.0
        st = fire_init(prm)
        t = t0 if t0 > ftol else ftol
        decision = 0  # +1 above (restore), -1 below (keep), 2 reached
        while True:
            status, nl = fire_run(x, v, F, st, fidx, radii, lattice, cell_start, cell_verts, springs,
                                  rest, eps, periodic, n, prm, t, max_steps, nl, nlb)
            if status != 0:
                total_steps += int(st[S_STEP])
                return 3, p, it + 1, total_steps, st[S_FMAX], n_early, n_bad
            A = _area(x, lattice, cell_verts, n, periodic)
            p = st[S_W] / (2.0 * A)
            if t <= ftol or st[S_FMAX] < ftol:
                if abs(p - p_target) < p_tol * p_target:
                    decision = 2
                elif p > p_target:
                    decision = 1
                else:
                    decision = -1
                break
            if p - C * st[S_FMAX] / (2.0 * A) > p_hi:
                decision = 1
                n_early += 1
                if check:
                    xc = x.copy()
                    vc = v.copy()
                    Fc = F.copy()
                    stc = st.copy()
                    nlbc = nlb.copy()
                    fire_run(xc, vc, Fc, stc, fidx, radii, lattice, cell_start, cell_verts, springs,
                             rest, eps, periodic, n, prm, ftol, max_steps, nl, nlbc)
                    pc = stc[S_W] / (2.0 * _area(xc, lattice, cell_verts, n, periodic))
                    dc = 2 if abs(pc - p_target) < p_tol * p_target else (1 if pc > p_target else -1)
                    if dc != decision:
                        n_bad += 1
                break
            if p <= p_hi:
                t = ftol  # cannot be decided early: finish the minimization in one stage
            else:
                t = t * 0.01
            if t < ftol:
                t = ftol
        total_steps += int(st[S_STEP])
        fmax = st[S_FMAX]
        if decision == 2:
            return 0, p, it + 1, total_steps, fmax, n_early, n_bad
        if decision == 1:
            x[:] = xs
            lattice[:, :] = ls
            rest[:] = rs
            nlb[B_OK] = 0.0
            dphi *= 0.5
            if dphi < 1e-15:
                return 1, p, it + 1, total_steps, fmax, n_early, n_bad
    return 2, p, max_compressions, total_steps, fmax, n_early, n_bad


@dataclass
class JamResult:
    cell: Cell
    status: int
    pressure: float
    n_compressions: int
    n_fire_steps: int
    max_force: float
    seconds: float
    n_early: int = 0       # compressions decided at a loose FIRE tolerance (see jam_loop)
    n_mismatch: int = -1   # with check=True: early decisions a full minimization would not make

    @property
    def ok(self) -> bool:
        return self.status == 0


STATUS = {0: "reached target", 1: "bisection exhausted", 2: "too many compressions",
          3: "FIRE did not converge"}


def jam_cell(cell: Cell, p_target: float = 1e-7, p_tol: float = 1e-4, dphi: float = 2e-3,
             fire: FireParams | None = None, max_compressions: int = 200_000,
             check: bool = False) -> JamResult:
    """Run protocol 1 on ``cell`` (modified in place); ``check`` verifies every early decision."""
    fire = params_for(cell, fire)
    t0 = time.perf_counter()
    x = cell.x
    lattice = cell.lattice.copy()
    rest = cell.rest.copy()
    radii, _, cs, cv, spr, _, eps, per, n = cell.kernel_args()
    status, p, nc, ns, fmax, ne, nb = jam_loop(x, cell.free, radii, lattice, cs, cv, spr, rest, eps,
                                               per, n, fire.array(), p_target, p_tol, dphi,
                                               max_compressions, check)
    cell.set_x(x)
    cell.lattice = lattice
    cell.rest = rest
    return JamResult(cell, int(status), float(p), int(nc), int(ns), float(fmax),
                     time.perf_counter() - t0, int(ne), int(nb) if check else -1)


def jam(bc: str, n: int, ratio: float = 1.4, seed: int = 0, p_target: float = 1e-7,
        eps_pb: float = 1.0, eps_bb: float = 1.0, protocol: str = "paper", p_tol: float = 1e-4,
        fire: FireParams | None = None, check: bool = False) -> JamResult:
    """A seeded, reproducible jammed cell: random start (protocol's phi0) then `jam_cell`."""
    validate(bc, n, ratio, eps_pb, eps_bb, p_target)
    if protocol not in PROTOCOLS:
        raise EnumjamError(f"unknown protocol {protocol!r}: choose one of {', '.join(PROTOCOLS)}")
    if protocol == "discover":
        from .discover import PHI0, discover_cell
        cell = random_cell(bc, n, ratio, seed, PHI0[bc], eps_pb=eps_pb, eps_bb=eps_bb)
        return discover_cell(cell, p_target=p_target, p_tol=p_tol, fire=fire)
    cell = random_cell(bc, n, ratio, seed, PROTOCOLS[protocol], eps_pb=eps_pb, eps_bb=eps_bb)
    return jam_cell(cell, p_target=p_target, p_tol=p_tol, fire=fire, check=check)


def compress_to(cell: Cell, p_target: float, p_tol: float = 1e-4, fire: FireParams | None = None,
                dphi: float = 1e-3) -> JamResult:
    """Protocol 2: clamp every vertex, compress affinely (disks, vertices, L0) and relax the disks."""
    cell.clamp_vertices()
    return jam_cell(cell, p_target=p_target, p_tol=p_tol, dphi=dphi, fire=fire)
