"""The plain FIRE 2.0 loop, kept as the reference that `enumjam.fire.fire_minimize` reproduces bit
for bit (tests/test_fire.py, benchmarks/bench_jam.py).  Unit masses."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .fire import fire_schedule
from .potentials import forces


@njit(cache=True)
def reference_fire_minimize(x, free, radii, lattice, cell_start, cell_verts, springs, rest, eps,
                            periodic, n, prm):
    """The plain FIRE 2.0 loop calling `potentials.forces` on every step (no list, no fusion).

    Kept as the reference that `fire_minimize` must reproduce bit for bit (tests, benchmarks).
    """
    ftol, dt, dt_max, dt_min = prm[0], prm[1], prm[2], prm[3]
    f_inc, f_dec, alpha_start, f_alpha = prm[4], prm[5], prm[6], prm[7]
    n_delay, max_steps, n_up_max = int(prm[8]), int(prm[9]), int(prm[10])
    m = len(x)
    F = np.zeros(m)
    v = np.zeros(m)
    alpha = alpha_start
    n_pos = 0
    n_neg = 0
    U, W, Wb = forces(x, radii, lattice, cell_start, cell_verts, springs, rest, eps, periodic, n, F)
    for i in range(m):
        if not free[i]:
            F[i] = 0.0
    step = 0
    fmax = 0.0
    while True:
        fmax = 0.0
        for i in range(m):
            a = abs(F[i])
            if a > fmax:
                fmax = a
        if fmax < ftol:
            return step, fmax, U, W, Wb, True
        if step >= max_steps:
            return step, fmax, U, W, Wb, False
        P = 0.0
        for i in range(m):
            P += F[i] * v[i]
        dt, alpha, n_pos, n_neg = fire_schedule(P, step, dt, alpha, n_pos, n_neg, n_delay, n_up_max,
                                                dt_max, dt_min, f_inc, f_dec, alpha_start, f_alpha)
        if not P > 0.0:
            if n_neg > n_up_max:
                return step, fmax, U, W, Wb, False
            for i in range(m):
                x[i] -= 0.5 * dt * v[i]
                v[i] = 0.0
        vn = 0.0
        fn = 0.0
        for i in range(m):
            v[i] += dt * F[i]
            vn += v[i] * v[i]
            fn += F[i] * F[i]
        if fn > 0.0:
            mix = alpha * math.sqrt(vn / fn)
            for i in range(m):
                v[i] = (1.0 - alpha) * v[i] + mix * F[i]
        for i in range(m):
            x[i] += dt * v[i]
        U, W, Wb = forces(x, radii, lattice, cell_start, cell_verts, springs, rest, eps, periodic, n, F)
        for i in range(m):
            if not free[i]:
                F[i] = 0.0
        step += 1
