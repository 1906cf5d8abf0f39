"""Disk-disk repulsion (paper Eq. 1) and the central-pair algebra shared with walls and springs.

    U_pp(r) = eps/2 (1 - r/sigma_jk)^2  for r < sigma_jk,   sigma_jk = R_j + R_k,
    f_jk    = -dU/dr r_hat = (eps/sigma_jk)(1 - r/sigma_jk) r_hat    (force on j from k),

the law of `enumjam.potentials.law` with s = sigma_jk.

Periodic cells (``pbc``) sum every lattice image that can overlap, a disk's own images included
(docs/model.md): a cell of a few disks can hold disks wider than half the box, where the minimum-image
rule is wrong.  Every overlapping image pair is its own contact; the self-image pairs (n, -n) of one
disk are one contact, counted once, and exert no force (their separation does not depend on x) but
do carry energy, stress and stiffness against strain.

The Hessian block of a central pair with separation d (r = |d|, n = d/r) is
    K = U''(r) n n^T + (U'(r)/r) (I - n n^T),
entering H_jj and H_kk with +K and H_jk, H_kj with -K.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .law import (
    nb_contact_distance,
    nb_dudr,
    nb_energy,
    nb_force_over_r,
    nb_overlap,
    nb_stiffness,
)


@njit(cache=True)
def image_range(lattice, reach):
    """Largest |n1|, |n2| such that an image n1 a1 + n2 a2 + s (|s_i| <= 1/2) can lie within ``reach``."""
    det = abs(lattice[0, 0] * lattice[1, 1] - lattice[0, 1] * lattice[1, 0])
    l1 = math.hypot(lattice[0, 0], lattice[1, 0])
    l2 = math.hypot(lattice[0, 1], lattice[1, 1])
    h1 = det / l2  # spacing of lattice lines parallel to a2
    h2 = det / l1
    return int(reach / h1 + 0.5) + 1, int(reach / h2 + 0.5) + 1


@njit(cache=True)
def inverse2(m):
    """L^-1 of a 2 x 2 lattice matrix, as an array (`inverse2_s`)."""
    out = np.empty((2, 2))
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = inverse2_s(m)
    return out


@njit(cache=True, inline="always", error_model="numpy")
def inverse2_s(m):
    """L^-1 = (m11, -m01; -m10, m00) / det L of a 2 x 2 matrix, as the four scalars (i00, i01, i10, i11)."""
    det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    return m[1, 1] / det, -m[0, 1] / det, -m[1, 0] / det, m[0, 0] / det


@njit(cache=True, inline="always", error_model="numpy")
def min_image(dx0, dy0, inv, lattice):
    """Wrap a separation d0 into the cell: fractional s = L^-1 d0 - w, w = round(L^-1 d0).

    Returns (bx, by, s1, s2, w1, w2) with (bx, by) = L s.  Inlined, so callers in hot loops pay no call.
    """
    return min_image_s(dx0, dy0, inv[0, 0], inv[0, 1], inv[1, 0], inv[1, 1],
                       lattice[0, 0], lattice[0, 1], lattice[1, 0], lattice[1, 1])


@njit(cache=True, inline="always", error_model="numpy")
def min_image_s(dx0, dy0, i00, i01, i10, i11, a00, a01, a10, a11):
    """`min_image` with L^-1 = (i00 i01; i10 i11) and L = (a00 a01; a10 a11) as scalars (a loop over
    many separations keeps them in registers and vectorizes)."""
    s1 = i00 * dx0 + i01 * dy0
    s2 = i10 * dx0 + i11 * dy0
    w1 = math.floor(s1 + 0.5)
    w2 = math.floor(s2 + 0.5)
    s1 -= w1
    s2 -= w2
    return a00 * s1 + a01 * s2, a10 * s1 + a11 * s2, s1, s2, w1, w2


@njit(cache=True, inline="always", error_model="numpy")
def pair_law(r2, s, e):
    """(U, f/r) of one central pair at squared separation r2: the law of `law`, U = eps/2 delta^2,
    f/r = eps delta / (s r), delta = 1 - r/s; meaningful in contact, r2 < s^2 (the caller tests it).
    Scalars only, inlined."""
    r = math.sqrt(r2)
    d = nb_overlap(r, s)
    return nb_energy(e, d), nb_force_over_r(e, d, s, r)


def add_pair_force(F, j, k, fm, dx, dy):
    """Add the central force f = (f/r) d, d = (dx, dy), to block j and -f to block k of F (Newton's
    third law).  Plain Python, so that the mpmath energy (`enumjam.mechanics.modes.MpEnergy`) adds its
    forces with it; `pair_force` is the twin the Numba kernels inline."""
    F[2 * j] += fm * dx
    F[2 * j + 1] += fm * dy
    F[2 * k] -= fm * dx
    F[2 * k + 1] -= fm * dy


pair_force = njit(cache=True, inline="always", error_model="numpy")(add_pair_force)


@njit(cache=True)
def cell_pairs(cell_start):
    """Disk pairs (j, k), j < k, of each cell, in the loop order every pp kernel sums in."""
    cap = 0
    for c in range(len(cell_start) - 1):
        m = cell_start[c + 1] - cell_start[c]
        cap += m * (m - 1) // 2
    jk = np.empty((cap, 2), dtype=np.int64)
    q = 0
    for c in range(len(cell_start) - 1):
        for j in range(cell_start[c], cell_start[c + 1]):
            for k in range(j + 1, cell_start[c + 1]):
                jk[q, 0] = j
                jk[q, 1] = k
                q += 1
    return jk


@njit(cache=True)
def image_grid(k1, k2):
    """Lattice images (n1, n2), |n1| <= k1, |n2| <= k2, n1 outer, in the order every pbc kernel sums.

    The pairs of a disk with its own images, (n, -n) being one contact, use the second half of the
    grid only (`first_image`): the images after (0, 0), i.e. n1 > 0 or (n1 = 0 and n2 > 0).
    """
    g = np.empty(((2 * k1 + 1) * (2 * k2 + 1), 2), dtype=np.int64)
    q = 0
    for n1 in range(-k1, k1 + 1):
        for n2 in range(-k2, k2 + 1):
            g[q, 0] = n1
            g[q, 1] = n2
            q += 1
    return g


@njit(cache=True, inline="always", error_model="numpy")
def first_image(j, k, n_grid):
    """Index of the first image of `image_grid` that pair (j, k) sums: 0, or past (0, 0) if j == k."""
    return n_grid // 2 + 1 if j == k else 0


@njit(cache=True, inline="always", error_model="numpy")
def pair_base(x, j, k, inv, lattice):
    """`min_image` of x_j - x_k: (bx, by, s1, s2, w1, w2)."""
    return min_image(x[2 * j] - x[2 * k], x[2 * j + 1] - x[2 * k + 1], inv, lattice)


@njit(cache=True)
def pp_forces_cells(x, radii, cell_start, eps, F):
    """Disk-disk energy, forces (added to F) and granular virial trace sum f.r, within each cell."""
    U = 0.0
    W = 0.0
    jk = cell_pairs(cell_start)
    for p in range(len(jk)):
        j, k = jk[p, 0], jk[p, 1]
        dx = x[2 * j] - x[2 * k]
        dy = x[2 * j + 1] - x[2 * k + 1]
        sig = nb_contact_distance(radii[j], radii[k])
        r2 = dx * dx + dy * dy
        if r2 < sig * sig:
            u, fm = pair_law(r2, sig, eps)
            U += u
            W += fm * r2
            pair_force(F, j, k, fm, dx, dy)
    return U, W


@njit(cache=True)
def pp_forces_pbc(x, radii, lattice, eps, F):
    """Disk-disk energy, forces and virial trace in a periodic cell, summed over all images."""
    n = len(radii)
    inv = inverse2(lattice)
    grid = image_grid(*image_range(lattice, 2.0 * radii.max()))
    a00, a01, a10, a11 = lattice[0, 0], lattice[0, 1], lattice[1, 0], lattice[1, 1]
    U = 0.0
    W = 0.0
    for j in range(n):
        for k in range(j, n):
            bx, by, _, _, _, _ = pair_base(x, j, k, inv, lattice)
            sig = nb_contact_distance(radii[j], radii[k])
            sig2 = sig * sig
            for g in range(first_image(j, k, len(grid)), len(grid)):
                n1, n2 = grid[g, 0], grid[g, 1]
                dx = bx + n1 * a00 + n2 * a01
                dy = by + n1 * a10 + n2 * a11
                r2 = dx * dx + dy * dy
                if r2 < sig2:
                    u, fm = pair_law(r2, sig, eps)
                    U += u
                    W += fm * r2
                    if j != k:  # a self image: no force (its separation does not depend on x)
                        pair_force(F, j, k, fm, dx, dy)
    return U, W


# ------------------------------------------------------------------ interaction lists
@njit(cache=True, inline="always", error_model="numpy")
def put_pair(ij, geo, q, a, b, dx, dy, s):
    """Row q of an interaction list: blocks (a, b) and geometry (dx, dy, s) (inlined)."""
    ij[q, 0] = a
    ij[q, 1] = b
    geo[q, 0] = dx
    geo[q, 1] = dy
    geo[q, 2] = s


@njit(cache=True)
def pp_list_cells(x, radii, cell_start, margin):
    """Disk pairs of each cell with r < sigma (1 + margin): (j, k, dx, dy, sigma)."""
    jk = cell_pairs(cell_start)
    ij = np.empty((len(jk), 2), dtype=np.int64)
    geo = np.empty((len(jk), 3))
    cnt = 0
    for p in range(len(jk)):
        j, k = jk[p, 0], jk[p, 1]
        dx = x[2 * j] - x[2 * k]
        dy = x[2 * j + 1] - x[2 * k + 1]
        sig = nb_contact_distance(radii[j], radii[k])
        if dx * dx + dy * dy < (sig * (1.0 + margin)) ** 2:
            put_pair(ij, geo, cnt, j, k, dx, dy, sig)
            cnt += 1
    return ij[:cnt], geo[:cnt], np.zeros((cnt, 2), dtype=np.int64)


@njit(cache=True)
def pp_list_pbc(x, radii, lattice, margin):
    """Periodic image pairs with r < sigma (1 + margin): (j, k), (dx, dy, sigma) and image (n1, n2)."""
    n = len(radii)
    inv = inverse2(lattice)
    grid = image_grid(*image_range(lattice, 2.0 * radii.max() * (1.0 + margin)))
    cap = (n * (n + 1) // 2) * len(grid)
    ij = np.empty((cap, 2), dtype=np.int64)
    geo = np.empty((cap, 3))
    img = np.empty((cap, 2), dtype=np.int64)
    cnt = 0
    for j in range(n):
        for k in range(j, n):
            _, _, s1, s2, w1, w2 = pair_base(x, j, k, inv, lattice)
            sig = nb_contact_distance(radii[j], radii[k])
            for g in range(first_image(j, k, len(grid)), len(grid)):
                n1, n2 = grid[g, 0], grid[g, 1]
                dx = lattice[0, 0] * (s1 + n1) + lattice[0, 1] * (s2 + n2)
                dy = lattice[1, 0] * (s1 + n1) + lattice[1, 1] * (s2 + n2)
                if dx * dx + dy * dy < (sig * (1.0 + margin)) ** 2:
                    put_pair(ij, geo, cnt, j, k, dx, dy, sig)
                    # image of k seen by j, in whole lattice vectors relative to the raw positions
                    img[cnt, 0] = n1 - int(w1)
                    img[cnt, 1] = n2 - int(w2)
                    cnt += 1
    return ij[:cnt], geo[:cnt], img[:cnt]


# ------------------------------------------------------------------ central-pair algebra
@njit(cache=True)
def central_terms(dx, dy, sig, eps, two_sided):
    """(U, U'(r), U''(r), r) of U = eps/2 (1 - r/sig)^2; one-sided pairs vanish for r >= sig."""
    r = math.sqrt(dx * dx + dy * dy)
    if r >= sig and not two_sided:
        return 0.0, 0.0, 0.0, r
    d = nb_overlap(r, sig)
    return nb_energy(eps, d), nb_dudr(eps, d, sig), nb_stiffness(eps, sig), r


@njit(cache=True)
def central_stress(geo, eps, two_sided, S):
    """Add sum f (x) d over central pairs to S (2x2); f = -U'(r) d/r is the force on the first body."""
    U = 0.0
    for m in range(len(geo)):
        dx, dy, sig = geo[m, 0], geo[m, 1], geo[m, 2]
        u, du, _, r = central_terms(dx, dy, sig, eps, two_sided)
        U += u
        if r > 0.0:
            fm = -du / r
            S[0, 0] += fm * dx * dx
            S[0, 1] += fm * dx * dy
            S[1, 0] += fm * dy * dx
            S[1, 1] += fm * dy * dy
    return U


@njit(cache=True)
def central_block(dx, dy, sig, eps, two_sided):
    """(k00, k01, k11) of the 2x2 stiffness block of a central pair at separation d = (dx, dy):

        K = d2U/dd dd = U''(r) n n^T + (U'(r) / r) (I - n n^T),   n = d / r,

    the block of the first body with itself (-K with the second); zeros at r = 0 or beyond a
    one-sided cutoff."""
    _, du, d2u, r = central_terms(dx, dy, sig, eps, two_sided)
    if r == 0.0 or (du == 0.0 and d2u == 0.0):
        return 0.0, 0.0, 0.0
    nx, ny = dx / r, dy / r
    t = du / r
    return d2u * nx * nx + t * (1.0 - nx * nx), d2u * nx * ny - t * nx * ny, d2u * ny * ny + t * (1.0 - ny * ny)


@njit(cache=True)
def central_blocks(geo, eps, two_sided):
    """`central_block` of every pair of ``geo`` (rows dx, dy, sig): array (m, 2, 2)."""
    K = np.zeros((len(geo), 2, 2))
    for m in range(len(geo)):
        k00, k01, k11 = central_block(geo[m, 0], geo[m, 1], geo[m, 2], eps, two_sided)
        K[m, 0, 0] = k00
        K[m, 0, 1] = k01
        K[m, 1, 0] = k01
        K[m, 1, 1] = k11
    return K


@njit(cache=True)
def central_hessian(blocks, geo, eps, two_sided, rows, cols, vals, start):
    """Write the 16 COO entries of each central pair (blocks a, b: DOFs 2a, 2a+1 and 2b, 2b+1).

    Pairs with a == b (self images) have no position dependence and are skipped (zero entries).
    Returns the number of entries written after ``start``.
    """
    q = start
    for m in range(len(geo)):
        a, b = blocks[m, 0], blocks[m, 1]
        if a == b:
            continue
        k00, k01, k11 = central_block(geo[m, 0], geo[m, 1], geo[m, 2], eps, two_sided)
        if k00 == 0.0 and k01 == 0.0 and k11 == 0.0:
            continue
        K = ((k00, k01), (k01, k11))
        for p in range(2):
            for s in range(2):
                kv = K[p][s]
                rows[q] = 2 * a + p
                cols[q] = 2 * a + s
                vals[q] = kv
                q += 1
                rows[q] = 2 * b + p
                cols[q] = 2 * b + s
                vals[q] = kv
                q += 1
                rows[q] = 2 * a + p
                cols[q] = 2 * b + s
                vals[q] = -kv
                q += 1
                rows[q] = 2 * b + p
                cols[q] = 2 * a + s
                vals[q] = -kv
                q += 1
    return q - start
