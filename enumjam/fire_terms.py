"""The interaction terms of the fused FIRE loop (`enumjam.fire`), in loops the compiler vectorizes.

Each force evaluation over the candidate list (`enumjam.verlet`) runs in three passes:

1. gather: the separation of every candidate -- a pp image pair, or a disk-wall row -- into contiguous
   work arrays (the only indexed loads);
2. terms: the law of every candidate at once, U, f/r and the separation vector (pp), or U, the force
   and the lever parameter t (pb).  No indexed load and no branch that selects work (the clamps of
   the closest point become selects): LLVM compiles each of the three loops (pbc images, walled
   pairs, disk-wall rows) to 4-wide AVX2 instructions (packed sqrt and divide in the compiled
   kernel).  A candidate out of contact gets a term that the last pass skips;
3. accumulate: U, the virial trace and F summed over the candidates in contact, in the list order.

Why it is bitwise the scalar loop: the terms are the shared scalar helpers (`potentials.pairs.min_image_s`,
`pair_law`, `potentials.walls._closest`, `wall_law`), IEEE-754 square root, division and floor are
correctly rounded lane by lane, and without fastmath nothing is reassociated or fused; the sums run in
the list order, which is the loop order of `potentials.forces` (tests/test_fire.py checks F, U and the
virial bit for bit; benchmarks/repro_jam.py the jammed states).

This module holds the per-candidate terms (scalar functions, inlined) and the work arrays; the three
loops are written out in `enumjam.fire._fire_steps`, since a function taking arrays costs reference
counting on every call.  The work arrays (`work_arrays`, one 2-D array so that the kernel takes one more
array, not 23) hold per candidate the constants of the list (image offsets, contact distances, radii),
the gathered separations and the outputs of pass 2; they are made once per list build.

Measured (`python benchmarks/bench_jam.py`, one minimization from a compressed jammed N = 8 cell, every
candidate in contact): per FIRE step pbc 0.47 -> 0.25 us, fxw 0.35 -> 0.28, flw 0.40 -> 0.36.  In a
jamming run most candidates are out of contact, which the scalar loop skipped cheaply, so the gain per
cell is smaller (benchmarks/RESULTS.md).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .potentials.law import nb_contact_distance
from .potentials.pairs import min_image_s, pair_law
from .potentials.walls import _closest, wall_law

_fast = dict(cache=True, error_model="numpy")

# rows of the work array wk: pp candidates (length = images for pbc, pairs for walled cells) ...
K_O1, K_O2, K_SIG, K_DX0, K_DY0, K_U, K_FM, K_DX, K_DY, K_R2 = range(10)
# ... and disk-wall rows (length = rows)
K_R, K_PX, K_PY, K_AX, K_AY, K_BX, K_BY, K_BU, K_BFX, K_BFY, K_BT, K_BH2, K_BW = range(10, 23)
N_WORK = 23


@njit(**_fast)
def work_arrays(pp, pimg, pstart, pb, radii, periodic):
    """The work arrays of a candidate list: (wk, jk).  wk (N_WORK, max(candidates, rows)): in rows K_*,
    the image offsets (pbc) and contact distances per pp candidate, the disk radius per pb row, and room
    for the gathered separations and the terms (one array: each array a kernel takes costs reference
    counting on every call); jk: the disk pair (j, k) of each pp candidate (for pbc, of each image, so
    that every pass is one flat loop over the candidates in the list order)."""
    m = len(pimg) if periodic else len(pp)
    wk = np.zeros((N_WORK, max(m, len(pb))))
    jk = np.empty((m, 2), dtype=np.int64)
    for p in range(len(pp)):
        sig = nb_contact_distance(radii[pp[p, 0]], radii[pp[p, 1]])
        if periodic:
            for q in range(pstart[p], pstart[p + 1]):
                wk[K_O1, q] = pimg[q, 0]
                wk[K_O2, q] = pimg[q, 1]
                wk[K_SIG, q] = sig
                jk[q, 0] = pp[p, 0]
                jk[q, 1] = pp[p, 1]
        else:
            wk[K_SIG, p] = sig
            jk[p, 0] = pp[p, 0]
            jk[p, 1] = pp[p, 1]
    for p in range(len(pb)):
        wk[K_R, p] = radii[pb[p, 2]]
    return wk, jk


@njit(**_fast)
def no_work():
    """The (empty) work arrays of a list not built yet."""
    return np.zeros((N_WORK, 0)), np.zeros((0, 2), dtype=np.int64)


# ------------------------------------------------------------------ pass 2: the terms (scalars, inlined)
@njit(inline="always", **_fast)
def image_term(dx0, dy0, o1, o2, sig, i00, i01, i10, i11, a00, a01, a10, a11, e):
    """One periodic image: the wrapped separation b = L (L^-1 d0 - round(L^-1 d0)) of its pair
    (`min_image_s`), the image d = b + n1 a1 + n2 a2 with n = offset + wrap (exact small integers, as
    the scalar loop's integer n times a), r^2 and `pair_law`.  Returns (U, f/r, d_x, d_y, r^2)."""
    bx, by, _, _, w1, w2 = min_image_s(dx0, dy0, i00, i01, i10, i11, a00, a01, a10, a11)
    n1 = o1 + w1
    n2 = o2 + w2
    x = bx + n1 * a00 + n2 * a01
    y = by + n1 * a10 + n2 * a11
    rr = x * x + y * y
    u, fm = pair_law(rr, sig, e)
    return u, fm, x, y, rr


@njit(inline="always", **_fast)
def pair_term(dx, dy, sig, e):
    """One pair of a walled cell, separation d = x_j - x_k: (U, f/r, r^2) of `pair_law`."""
    rr = dx * dx + dy * dy
    u, fm = pair_law(rr, sig, e)
    return u, fm, rr


@njit(inline="always", **_fast)
def wall_term(px, py, ax, ay, bx, by, R, e):
    """One disk-wall row: the closest point q = a + t (b - a) of the wall to the disk centre p
    (`_closest`), h^2 = |p - q|^2 and `wall_law`.  Returns (U, f_x, f_y, t, h^2, f.(p - q))."""
    qx, qy, t = _closest(px, py, ax, ay, bx, by)
    dx = px - qx
    dy = py - qy
    hh = dx * dx + dy * dy
    u, fx, fy, w = wall_law(dx, dy, hh, R, e)
    return u, fx, fy, t, hh, w
