"""Disk-wall repulsion (paper Eq. 2) against straight wall segments between two vertices.

    U_pb = eps_pb/2 (1 - h/R_j)^2  for h < R_j   (`enumjam.potentials.law` with s = R_j),

h the shortest distance from the disk centre p to the segment a-b (docs/model.md): with
t = (p - a).e / |e|^2, e = b - a, the closest point is q = a + t e for 0 < t < 1 (the interior, where
h = |w x e| / |e|, w = p - a) and the nearer vertex otherwise (a corner contact, which is a central
pair between the disk and that vertex).  The force on the disk is f = -U'(h) (p - q)/h; the reaction
-f is shared by the two vertices by the lever rule, -(1 - t) f on a and -t f on b, which is what
-dU/da and -dU/db give.  The virial branch vector is p - q (contact point to disk centre).

Interior Hessian: with c = w x e, s = sign(c), l = |e|, m = (-w_y, w_x), J e = (e_y, -e_x),
    dh/dw = s J e / l,            dh/de = s (m / l - c e / l^3),
    d2h/dw2 = 0,                  d2h/dw de = s (J / l - (J e) e^T / l^3),
    d2h/de2 = s (-(m e^T + e m^T)/l^3 - c I / l^3 + 3 c e e^T / l^5),
and H = U'' grad h grad h^T + U' hess h, mapped to (p, a, b) by w = p - a, e = b - a.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .law import nb_dudr, nb_energy, nb_force_over_r, nb_overlap, nb_stiffness
from .pairs import put_pair

_inline = {"cache": True, "inline": "always", "error_model": "numpy"}


def closest_on_segment(px, py, ax, ay, bx, by):
    """Closest point q of segment a-b to p and its parameter t: q = a + t e, e = b - a,
    t = (p - a).e / |e|^2 clamped to [0, 1] (the nearer vertex itself at either end).  Plain Python
    (float64 or mpmath numbers); `_closest` is the twin the Numba kernels inline."""
    ex, ey = bx - ax, by - ay
    l2 = ex * ex + ey * ey
    t = ((px - ax) * ex + (py - ay) * ey) / l2
    if t <= 0.0:
        return ax, ay, 0.0
    if t >= 1.0:
        return bx, by, 1.0
    return ax + t * ex, ay + t * ey, t


def add_lever_force(F, j, va, vb, fx, fy, t):
    """Add the contact force f = (fx, fy) to disk j and the reactions by the lever rule, -(1 - t) f to
    vertex a and -t f to vertex b (what -dU/da and -dU/db give for q = a + t e).  Plain Python; the
    twin `lever_force` is inlined by the kernels."""
    F[2 * j] += fx
    F[2 * j + 1] += fy
    F[2 * va] -= (1.0 - t) * fx
    F[2 * va + 1] -= (1.0 - t) * fy
    F[2 * vb] -= t * fx
    F[2 * vb + 1] -= t * fy


_closest = njit(**_inline)(closest_on_segment)
lever_force = njit(**_inline)(add_lever_force)


@njit(**_inline)
def wall_law(dx, dy, h2, R, e):
    """The law of `law` for one disk-wall separation (dx, dy) = p - q, h2 = |p - q|^2, s = R:
    (U, f_x, f_y, f.(p - q)) with f = (f/h) (p - q) the force on the disk.  Meaningful for h2 < R^2
    (the caller tests it); scalars only, inlined."""
    h = math.sqrt(h2)
    d = nb_overlap(h, R)
    fm = nb_force_over_r(e, d, R, h)
    return nb_energy(e, d), fm * dx, fm * dy, fm * h2


@njit(**_inline)
def wall_contact(F, j, va, vb, dx, dy, h2, t, R, e):
    """One overlapping disk-wall contact (h2 = |p - q|^2 < R^2, (dx, dy) = p - q, q = a + t e):
    `wall_law`, its force added to disk j and the lever-rule reactions to the wall's vertices
    (`add_lever_force`); returns (U, f.(p - q)).  Scalars and F only, inlined.
    """
    u, fx, fy, w = wall_law(dx, dy, h2, R, e)
    lever_force(F, j, va, vb, fx, fy, t)
    return u, w


@njit(cache=True)
def wall_rows(cell_start, cell_verts, n):
    """Every (vertex block a, vertex block b, disk, wall 4 c + i) of a walled cell, in the
    (cell, wall, disk) order every pb kernel sums in."""
    cap = 0
    if len(cell_verts) > 0:
        for c in range(len(cell_start) - 1):
            cap += 4 * (cell_start[c + 1] - cell_start[c])
    rows = np.empty((cap, 4), dtype=np.int64)
    q = 0
    for c in range(len(cell_start) - 1 if len(cell_verts) > 0 else 0):
        for i in range(4):
            for j in range(cell_start[c], cell_start[c + 1]):
                rows[q, 0] = n + cell_verts[c, i]
                rows[q, 1] = n + cell_verts[c, (i + 1) % 4]
                rows[q, 2] = j
                rows[q, 3] = 4 * c + i
                q += 1
    return rows


@njit(cache=True, inline="always", error_model="numpy")
def wall_separation(x, va, vb, j):
    """(dx, dy, t): p - q from the closest point q = a + t e of wall a-b to disk centre p = x_j."""
    px, py = x[2 * j], x[2 * j + 1]
    qx, qy, t = _closest(px, py, x[2 * va], x[2 * va + 1], x[2 * vb], x[2 * vb + 1])
    return px - qx, py - qy, t


@njit(cache=True)
def pb_forces(x, radii, cell_start, cell_verts, n, eps, F):
    """Disk-wall energy, forces on disks and vertices (added to F), and virial trace sum f.(p - q)."""
    U = 0.0
    W = 0.0
    rows = wall_rows(cell_start, cell_verts, n)
    for m in range(len(rows)):
        va, vb, j = rows[m, 0], rows[m, 1], rows[m, 2]
        R = radii[j]
        dx, dy, t = wall_separation(x, va, vb, j)
        h2 = dx * dx + dy * dy
        if h2 < R * R:
            u, w = wall_contact(F, j, va, vb, dx, dy, h2, t, R, eps)
            U += u
            W += w
    return U, W


@njit(cache=True)
def pb_list(x, radii, cell_start, cell_verts, n, margin):
    """Disk-wall pairs with h < R (1 + margin).

    Returns (jab, geo, wall, kind): jab = (disk, vertex a, vertex b) as DOF blocks, geo = (dx, dy, R)
    with (dx, dy) = p - q, wall = 4 c + i, kind 0 for an interior contact, 1 for a corner at a,
    2 for a corner at b.
    """
    rows = wall_rows(cell_start, cell_verts, n)
    cap = len(rows)
    jab = np.empty((cap, 3), dtype=np.int64)
    geo = np.empty((cap, 3))
    wall = np.empty(cap, dtype=np.int64)
    kind = np.empty(cap, dtype=np.int64)
    cnt = 0
    for m in range(cap):
        va, vb, j = rows[m, 0], rows[m, 1], rows[m, 2]
        R = radii[j]
        dx, dy, t = wall_separation(x, va, vb, j)
        if dx * dx + dy * dy < (R * (1.0 + margin)) ** 2:
            put_pair(jab, geo, cnt, j, va, dx, dy, R)
            jab[cnt, 2] = vb
            wall[cnt] = rows[m, 3]
            kind[cnt] = 0 if 0.0 < t < 1.0 else (1 if t <= 0.0 else 2)
            cnt += 1
    return jab[:cnt], geo[:cnt], wall[:cnt], kind[:cnt]


@njit(cache=True)
def segment_hessian(x, jab, geo, kind, eps, rows, cols, vals, start):
    """COO entries (6x6 per contact) of the interior disk-wall contacts (kind 0, overlapping)."""
    q = start
    H = np.zeros((6, 6))
    for m in range(len(jab)):
        if kind[m] != 0:
            continue
        R = geo[m, 2]
        j, va, vb = jab[m, 0], jab[m, 1], jab[m, 2]
        wx = x[2 * j] - x[2 * va]
        wy = x[2 * j + 1] - x[2 * va + 1]
        ex = x[2 * vb] - x[2 * va]
        ey = x[2 * vb + 1] - x[2 * va + 1]
        c = wx * ey - wy * ex
        s = 1.0 if c >= 0.0 else -1.0
        l2 = ex * ex + ey * ey
        el = math.sqrt(l2)
        l3 = l2 * el
        h = s * c / el
        if h >= R:
            continue
        du = nb_dudr(eps, nb_overlap(h, R), R)
        d2u = nb_stiffness(eps, R)
        # gradient in (w, e)
        g = np.empty(4)
        g[0] = s * ey / el
        g[1] = -s * ex / el
        mx, my = -wy, wx
        g[2] = s * (mx / el - c * ex / l3)
        g[3] = s * (my / el - c * ey / l3)
        # hessian of h in (w, e)
        Hh = np.zeros((4, 4))
        Je0, Je1 = ey, -ex
        e = (ex, ey)
        Je = (Je0, Je1)
        mm = (mx, my)
        Jm = ((0.0, 1.0), (-1.0, 0.0))
        for i in range(2):
            for k in range(2):
                Hh[i, 2 + k] = s * (Jm[i][k] / el - Je[i] * e[k] / l3)
                Hh[2 + k, i] = Hh[i, 2 + k]
                Hh[2 + i, 2 + k] = s * (-(mm[i] * e[k] + e[i] * mm[k]) / l3
                                        + 3.0 * c * e[i] * e[k] / (l3 * l2))
            Hh[2 + i, 2 + i] -= s * c / l3
        Hwe = np.empty((4, 4))
        for i in range(4):
            for k in range(4):
                Hwe[i, k] = d2u * g[i] * g[k] + du * Hh[i, k]
        # map (w, e) -> (p, a, b): w = p - a, e = b - a
        T = np.zeros((4, 6))
        for i in range(2):
            T[i, i] = 1.0
            T[i, 2 + i] = -1.0
            T[2 + i, 2 + i] = -1.0
            T[2 + i, 4 + i] = 1.0
        H[:, :] = T.T @ Hwe @ T
        blk = (j, va, vb)
        for bi in range(3):
            for bk in range(3):
                for p in range(2):
                    for r in range(2):
                        rows[q] = 2 * blk[bi] + p
                        cols[q] = 2 * blk[bk] + r
                        vals[q] = H[2 * bi + p, 2 * bk + r]
                        q += 1
    return q - start
