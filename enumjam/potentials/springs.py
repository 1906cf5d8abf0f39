"""Double-sided wall springs between vertices of flexible walls (paper Eq. 3).

    U_bb = eps_bb/2 (1 - r/L0)^2   for every spring, stretched or compressed
    (`enumjam.potentials.law` with s = L0),

with f = -U'(r) r_hat on vertex i from spring (i, i+1) and the signed virial term f (x) (r_i - r_{i+1}):
a stretched spring adds a tensile (negative) stress, as -dU/d(strain) requires (docs/model.md).  Its
Hessian block is the central-pair block of `enumjam.potentials.pairs`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .law import nb_energy, nb_force_over_r, nb_overlap
from .pairs import pair_force, put_pair


@njit(cache=True, inline="always", error_model="numpy")
def spring_term(F, i, k, dx, dy, L0, e):
    """One spring (two-sided: any r) between vertex blocks i, k with d = x_i - x_k: the law of `law`
    with s = L0.  Adds f = (f/r) d to F_i, -f to F_k; returns (U, f.d) = (eps/2 delta^2, (f/r) r r).
    Scalars and F only, inlined (the fused FIRE loop and `bb_forces` share it)."""
    r = math.sqrt(dx * dx + dy * dy)
    d = nb_overlap(r, L0)
    u = nb_energy(e, d)
    fm = nb_force_over_r(e, d, L0, r)
    pair_force(F, i, k, fm, dx, dy)
    return u, fm * r * r


@njit(cache=True, inline="always", error_model="numpy")
def bb_forces(x, springs, rest, n, eps, F):
    """Spring energy and forces on vertices (added to F); returns (U, virial trace sum f.r)."""
    U = 0.0
    W = 0.0
    for s in range(len(springs)):
        i = n + springs[s, 0]
        k = n + springs[s, 1]
        u, w = spring_term(F, i, k, x[2 * i] - x[2 * k], x[2 * i + 1] - x[2 * k + 1], rest[s], eps)
        U += u
        W += w
    return U, W


@njit(cache=True)
def bb_list(x, springs, rest, n):
    """Every spring as a central pair: DOF blocks (n + i, n + k) and (dx, dy, L0)."""
    m = len(springs)
    blocks = np.empty((m, 2), dtype=np.int64)
    geo = np.empty((m, 3))
    for s in range(m):
        i = n + springs[s, 0]
        k = n + springs[s, 1]
        put_pair(blocks, geo, s, i, k, x[2 * i] - x[2 * k], x[2 * i + 1] - x[2 * k + 1], rest[s])
    return blocks, geo
