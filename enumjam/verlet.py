"""Verlet candidate list of the fused FIRE loop (speed only: results do not depend on it).

The list holds the pp image pairs and pb disk-wall pairs closer than touching + skin when it was
built, in the loop order of `enumjam.potentials.forces`, so that every sum over it is accumulated in
the same order and the forces, energy and virial are bitwise those of `potentials.forces` (pairs
left out cannot overlap, so they contribute exactly nothing there either).  It is rebuilt when the
accumulated displacement bound 2 D (D = sum over steps of sqrt(2) dt max_i |v_i|) reaches
S skin - (1 - S) sigma_max, S the product of the affine scale factors applied since the build.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .fire_terms import no_work
from .potentials.law import nb_contact_distance
from .potentials.pairs import cell_pairs, first_image, image_grid, image_range, inverse2, pair_base
from .potentials.walls import wall_rows, wall_separation

# indices into the candidate-list bookkeeping array ``nlb``: cumulative scale, displacement bound,
# largest contact distance sigma_max, valid flag, number of builds (diagnostic)
B_S, B_D, B_SIGMAX, B_OK, B_NBUILD = range(5)


# Kernels of the hot loop are compiled with error_model='numpy' and inlined into `fire_run`: a
# call to a function that may raise (Numba's default float division) costs ~100 ns of argument
# reference counting per call, more than the whole force evaluation of a small cell.
_fast = dict(cache=True, error_model="numpy")


@njit(**_fast)
def nl_build(x, radii, lattice, cell_start, cell_verts, n, periodic, skin):
    """Candidate pairs within contact distance + skin, in the loop order of `potentials.forces`.

    Returns (pp, pimg, pstart, pb): pp (P, 2) disk pairs; for pbc pimg (I, 2) the absolute lattice
    images (relative image minus the wrap of the pair) with pair p's images at
    pstart[p]:pstart[p+1]; pb (B, 3) rows (vertex block a, vertex block b, disk) in the
    (cell, wall, disk) order of `potentials.walls.pb_forces`.
    """
    if periodic:
        inv = inverse2(lattice)
        grid = image_grid(*image_range(lattice, 2.0 * radii.max() + skin))
        a00, a01, a10, a11 = lattice[0, 0], lattice[0, 1], lattice[1, 0], lattice[1, 1]
        npair = n * (n + 1) // 2
        pp = np.empty((npair, 2), dtype=np.int64)
        pstart = np.zeros(npair + 1, dtype=np.int64)
        pimg = np.empty((npair * len(grid), 2), dtype=np.int64)
        cp = 0
        ci = 0
        for j in range(n):
            for k in range(j, n):
                bx, by, _, _, w1, w2 = pair_base(x, j, k, inv, lattice)
                lim = nb_contact_distance(radii[j], radii[k]) + skin
                c0 = ci
                for g in range(first_image(j, k, len(grid)), len(grid)):
                    n1, n2 = grid[g, 0], grid[g, 1]
                    dx = bx + n1 * a00 + n2 * a01
                    dy = by + n1 * a10 + n2 * a11
                    if dx * dx + dy * dy < lim * lim:
                        pimg[ci, 0] = n1 - int(w1)
                        pimg[ci, 1] = n2 - int(w2)
                        ci += 1
                if ci > c0:
                    pp[cp, 0] = j
                    pp[cp, 1] = k
                    cp += 1
                    pstart[cp] = ci
        return pp[:cp], pimg[:ci], pstart[:cp + 1], np.empty((0, 3), dtype=np.int64)
    jk = cell_pairs(cell_start)
    pp = np.empty((len(jk), 2), dtype=np.int64)
    cp = 0
    for p in range(len(jk)):
        j, k = jk[p, 0], jk[p, 1]
        dx = x[2 * j] - x[2 * k]
        dy = x[2 * j + 1] - x[2 * k + 1]
        lim = nb_contact_distance(radii[j], radii[k]) + skin
        if dx * dx + dy * dy < lim * lim:
            pp[cp] = jk[p]
            cp += 1
    rows = wall_rows(cell_start, cell_verts, n)
    pb = np.empty((len(rows), 3), dtype=np.int64)
    cb = 0
    for m in range(len(rows)):
        va, vb, j = rows[m, 0], rows[m, 1], rows[m, 2]
        dx, dy, _ = wall_separation(x, va, vb, j)
        lim = radii[j] + skin
        if dx * dx + dy * dy < lim * lim:
            pb[cb] = rows[m, :3]
            cb += 1
    return pp[:cp], np.zeros((0, 2), dtype=np.int64), np.zeros(1, dtype=np.int64), pb[:cb]


@njit(inline="always", **_fast)
def nl_margin(nlb, skin):
    """How far (0.999 x) pairs may have moved towards each other, 2 D, before one left out of the list
    can touch: S skin - (1 - S) sigma_max after an affine compression by S <= 1 (a pair left out was
    farther than sigma + skin apart, and is now farther than S (sigma + skin)); after an expansion
    (S > 1) the conservative S skin (the (S - 1) sigma it gains is at least 0)."""
    S = nlb[B_S]
    if S > 1.0:
        return 0.999 * S * skin
    return 0.999 * (S * skin - (1.0 - S) * nlb[B_SIGMAX])


@njit(inline="always", **_fast)
def _nl_valid(nlb, skin):
    """True while no pair left out of the list can have come into contact (see module doc)."""
    return nlb[B_OK] > 0.0 and 2.0 * nlb[B_D] < nl_margin(nlb, skin)


@njit(**_fast)
def nl_new(radii):
    """An empty, invalid candidate list (pb, wk, jk) as `enumjam.fire.fire_run` keeps it (the work
    arrays of `fire_terms.no_work`), and its bookkeeping (the first `fire_run` builds it)."""
    nlb = np.zeros(5)
    nlb[B_S] = 1.0
    nlb[B_SIGMAX] = 2.0 * radii.max()
    return (np.zeros((0, 3), dtype=np.int64),) + no_work(), nlb
