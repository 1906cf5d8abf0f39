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

from .potentials.law import nb_contact_distance
from .potentials.pairs import image_range, inverse2, min_image
from .potentials.walls import _closest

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
        reach = 2.0 * radii.max() + skin
        k1, k2 = image_range(lattice, reach)
        a00, a01, a10, a11 = lattice[0, 0], lattice[0, 1], lattice[1, 0], lattice[1, 1]
        npair = n * (n + 1) // 2
        pp = np.empty((npair, 2), dtype=np.int64)
        pstart = np.zeros(npair + 1, dtype=np.int64)
        pimg = np.empty((npair * (2 * k1 + 1) * (2 * k2 + 1), 2), dtype=np.int64)
        cp = 0
        ci = 0
        for j in range(n):
            for k in range(j, n):
                dx0 = x[2 * j] - x[2 * k]
                dy0 = x[2 * j + 1] - x[2 * k + 1]
                bx, by, _, _, w1, w2 = min_image(dx0, dy0, inv, lattice)
                lim = nb_contact_distance(radii[j], radii[k]) + skin
                c0 = ci
                for n1 in range(-k1, k1 + 1):
                    for n2 in range(-k2, k2 + 1):
                        if j == k and (n1 < 0 or (n1 == 0 and n2 <= 0)):
                            continue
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
        pb = np.empty((0, 3), dtype=np.int64)
        return pp[:cp], pimg[:ci], pstart[:cp + 1], pb
    cap = 0
    capb = 0
    for c in range(len(cell_start) - 1):
        m = cell_start[c + 1] - cell_start[c]
        cap += m * (m - 1) // 2
        capb += 4 * m
    pp = np.empty((cap, 2), dtype=np.int64)
    cp = 0
    for c in range(len(cell_start) - 1):
        for j in range(cell_start[c], cell_start[c + 1]):
            for k in range(j + 1, cell_start[c + 1]):
                dx = x[2 * j] - x[2 * k]
                dy = x[2 * j + 1] - x[2 * k + 1]
                lim = nb_contact_distance(radii[j], radii[k]) + skin
                if dx * dx + dy * dy < lim * lim:
                    pp[cp, 0] = j
                    pp[cp, 1] = k
                    cp += 1
    pb = np.empty((capb if len(cell_verts) > 0 else 0, 3), dtype=np.int64)
    cb = 0
    if len(cell_verts) > 0:
        for c in range(len(cell_start) - 1):
            for i in range(4):
                va = n + cell_verts[c, i]
                vb = n + cell_verts[c, (i + 1) % 4]
                ax, ay = x[2 * va], x[2 * va + 1]
                bx, by = x[2 * vb], x[2 * vb + 1]
                for j in range(cell_start[c], cell_start[c + 1]):
                    px, py = x[2 * j], x[2 * j + 1]
                    qx, qy, t = _closest(px, py, ax, ay, bx, by)
                    dx, dy = px - qx, py - qy
                    lim = radii[j] + skin
                    if dx * dx + dy * dy < lim * lim:
                        pb[cb, 0] = va
                        pb[cb, 1] = vb
                        pb[cb, 2] = j
                        cb += 1
    pstart = np.zeros(1, dtype=np.int64)
    return pp[:cp], np.zeros((0, 2), dtype=np.int64), pstart, pb[:cb]


@njit(inline="always", **_fast)
def _nl_valid(nlb, skin):
    """True while no pair left out of the list can have come into contact (see module doc)."""
    S = nlb[B_S]
    return nlb[B_OK] > 0.0 and 2.0 * nlb[B_D] < 0.999 * (S * skin - (1.0 - S) * nlb[B_SIGMAX])


@njit(**_fast)
def nl_new(radii):
    """An empty, invalid candidate list and its bookkeeping (the first `fire_run` builds it)."""
    nlb = np.zeros(5)
    nlb[B_S] = 1.0
    nlb[B_SIGMAX] = 2.0 * radii.max()
    z2 = np.zeros((0, 2), dtype=np.int64)
    return (z2, z2.copy(), np.zeros(1, dtype=np.int64), np.zeros((0, 3), dtype=np.int64)), nlb
