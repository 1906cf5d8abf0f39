"""When a FIRE minimization of the jamming loop counts as converged: a force tolerance that scales
with the state (docs/model.md, protocol 1).

    ftol_eff = max(ftol * p_t / P_REF,  U_ROUND * k_max * X)

* Relative part.  Contact forces at pressure p are ~ p sigma_s (2D: force = stress x length), so a
  residual that is a fixed fraction of them is ftol * p_t / P_REF; with P_REF = 1e-7 the default
  ftol = 1e-13 is 1e-6 of the contact forces, and at the paper's p_t = 1e-7 the factor is exactly
  1.0, so ftol_eff is the old absolute 1e-13 to the bit.
* Float64 floor.  A coordinate of magnitude X is known to U_ROUND X (U_ROUND = 2^-53, the unit
  roundoff); through the stiffest interaction k_max = max(eps_pp/sigma_min^2, eps_pb/R_min^2,
  eps_bb/L0_min^2) that is a force noise k_max U_ROUND X, below which no minimizer can go.
  X = max |x_i| over every DOF (and the lattice), evaluated at the start of each compression.
  At the defaults (k_max = 4, X <~ 100 for N <= 16 in the paper protocol's frame) the floor is
  <= 4.4e-14, below 1e-13, so it never decides there; for stiff walls (eps_pb = 100: k_max = 400)
  or p_t << 1e-7 it does.
* Frame.  Random cells of the paper protocol sit at |x| ~ L0/2 ~ 50-100 (phi0 = 5e-4): there the
  floor of stiff walls is far above the contact forces of p_t << 1e-7.  `needs_recentring` tells
  when the floor at the jammed size would exceed the relative part; `jam_cell` then translates the
  cell to the origin first (exact physics: U is translation invariant), which lowers X to the
  jammed cell size.  It never happens at the defaults, so the paper protocol is bitwise unchanged.
* Pressure band (`enumjam.protocols.jam_loop`): the pressure of a state with residual forces ftol
  is resolved to ~ftol / sigma_s, so the band is max(p_tol p_t, min(10 ftol, 1e-2 p_t)).

Defaults that changed, and why (the paper protocol at p_t = 1e-7, eps = 1 is bitwise unchanged):
* jam / jam_cell / compress_to at p_t != 1e-7: ftol is relative (1e-6 of p_t sigma_s) instead of
  the absolute 1e-13: looser above 1e-7 (protocol 2 up to 1e-2: 1e-8), tighter below, where
  1e-13 left residual forces of 1-10 % of the contact forces (p_t = 1e-11 .. 1e-12);
* stiff interactions (k_max u X > ftol_rel): the cell is translated to the origin before jamming
  and the float64 floor bounds ftol from below (ftol itself is `fire.params_for`'s: 1e-13, raised
  by k_max / 4 for k_max > 4, as before);
* default FireParams in `jam_cell`: max_steps = max(200,000, `step_budget`) (unchanged at the
  defaults; flw at p_t <= 1e-11 or stiff walls needs millions of steps per compression);
* the jamming status 3 ("FIRE did not converge") is split into 3 max steps, 4 uphill limit,
  5 non-finite energy (`enumjam.protocols.STATUS`).
"""
from __future__ import annotations

import math

import numpy as np

P_REF = 1e-7           # pressure at which ftol is the absolute tolerance (the paper's p_t)
U_ROUND = 2.0 ** -53   # unit roundoff of float64
FLOOR_ACCEPT = 10.0    # out of steps with max |F| below this many floor estimates: at the floor


def relative_ftol(ftol: float, p_target: float) -> float:
    """ftol * p_t / P_REF: the same fraction of the contact forces at every target pressure."""
    return ftol * (p_target / P_REF)


PHI_DENSE = 0.95       # above every packing fraction a compression reaches (flw rest lengths at jamming)


def stiffest(cell) -> float:
    """k_max = max(eps_pp/sigma_min^2, eps_pb/R_min^2, eps_bb/L0_min^2) (units eps_pp/sigma_s^2).

    The rest lengths L0 of the flw ring shrink with the compression (L0 ~ phi^-1/2), so eps_bb/L0^2
    grows by phi_J / phi0 on the way to jamming (1,600x from the paper's phi0 = 5e-4): the springs are
    taken at the density PHI_DENSE, L0_min sqrt(phi / PHI_DENSE), so that the time step and the float64
    floor suit the jammed cell the compression ends at.  Disks and walls do not scale.  At eps_bb <= 10
    the springs stay below eps_pp/sigma_min^2 = 4 there, so the defaults are unchanged."""
    k = cell.eps_pp / (2 * cell.radii.min()) ** 2
    if cell.nv:
        k = max(k, cell.eps_pb / cell.radii.min() ** 2)
    if len(cell.rest):
        shrink = min(1.0, math.sqrt(cell.phi() / PHI_DENSE))
        k = max(k, cell.eps_bb / (cell.rest.min() * shrink) ** 2)
    return k


def floor_coefficient(cell) -> float:
    """U_ROUND k_max: the float64 force floor per unit coordinate magnitude."""
    return U_ROUND * stiffest(cell)


EVAL_TERM = 4.0   # rounding error of one interaction's force, in U_ROUND k_max X (`evaluation_floor`)


def evaluation_floor(cell) -> np.ndarray:
    """Per DOF of ``cell``: EVAL_TERM U_ROUND k_max max(1, X) times the number of interactions that
    act on its body (at least one) -- the largest force component that float64 evaluation of an
    exact force balance (coordinates known to many more digits, then rounded) may show in the cell's
    frame; X = max |x| over disks, vertices (and the lattice).

    One interaction's force on a body is k (s - r) n with k <= k_max: rounding each coordinate
    (U X), the difference of two of them (U X) and r / s (U s <= U X) moves s - r by <= 3 U X, and
    the rounding of n adds U |f|, far below: <= EVAL_TERM = 4 U k_max X a term.  A body sums its
    terms: a disk's contacts (walls included), a vertex's two springs and the disk contacts on its
    two walls (the lever rule passes each to both ends).  It bounds a stored representative, not a
    minimizer (`relative_ftol` and `enumjam.refine.float64_floor` decide when iterations stop); the
    committed catalogs stay below 5 U k_max X, a fraction of one term."""
    from .potentials import interactions

    X = float(np.abs(cell.x).max()) if cell.x.size else 0.0
    if cell.periodic:
        X = max(X, float(np.abs(cell.lattice).max()))
    it = interactions(cell, 0.0)
    blocks = np.concatenate([it.pp_ij.ravel(), it.pb_jab.ravel(), it.bb_blocks.ravel()]).astype(np.int64)
    terms = np.bincount(blocks, minlength=cell.n + cell.nv)[: cell.n + cell.nv]
    return np.repeat(EVAL_TERM * floor_coefficient(cell) * max(1.0, X) * np.maximum(terms, 1), 2)


def jammed_extent(cell) -> float:
    """Estimate of max |x| at jamming: the compression centre plus the diagonal of a cell of the
    disks' area at phi ~ 0.5 (generous: the true phi_J is ~0.8)."""
    c = np.abs(cell.center()).max()
    return float(c + math.sqrt(2.0 * cell.disk_area() / 0.5))


def needs_recentring(cell, ftol_rel: float) -> bool:
    """True when the float64 floor at the jammed size, in the cell's current frame, exceeds the
    relative tolerance (then translate the cell to the origin before jamming)."""
    return floor_coefficient(cell) * jammed_extent(cell) > ftol_rel


STEP_FACTOR = 4.0   # FIRE steps per sqrt(condition number) allowed before giving up


def step_budget(cell, p_target: float) -> int:
    """STEP_FACTOR sqrt(k_max / p_t): FIRE converges in ~sqrt(kappa) steps, and the softest modes
    of a jammed cell (floppy flw rings, quartic modes) have stiffness ~p_t.  `jam_cell` raises the
    default max_steps = 200,000 to it (only runs that would have failed are affected: at the
    defaults the budget is 4 sqrt(4 / 1e-7) ~ 25,000 < 200,000)."""
    return int(STEP_FACTOR * math.sqrt(stiffest(cell) / p_target))
