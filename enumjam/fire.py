"""FIRE 2.0 energy minimization (Guenole et al., Comput. Mater. Sci. 175, 109584 (2020)), in Numba.

Unit masses, semi-implicit Euler integration, velocity mixing
    v <- (1 - alpha) v + alpha |v| F/|F|,
and on an uphill step (P = F.v <= 0) the half step back x <- x - dt v / 2, v <- 0, dt <- dt f_dec,
alpha <- alpha_start (dt is not decreased during the first n_delay steps).  After n_delay downhill
steps in a row dt <- min(dt f_inc, dt_max) and alpha <- alpha f_alpha.  Clamped degrees of freedom
(``free`` False) never move.

Converged when the largest free force component max_i |F_i| < ftol (units eps_pp / sigma_s).  The
default ftol = 1e-13 is ~1e-6 of the contact forces at p = 1e-7, well inside the quadratic basin of
the Newton refinement in `enumjam.refine`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from .potentials import forces


@dataclass
class FireParams:
    """Every FIRE 2.0 parameter (times in units sqrt(m sigma_s^2 / eps_pp))."""
    ftol: float = 1e-13        # max |F_i| over free DOFs at convergence
    dt_start: float = 0.05
    dt_max: float = 0.5
    dt_min: float = 1e-3
    f_inc: float = 1.1
    f_dec: float = 0.5
    alpha_start: float = 0.1
    f_alpha: float = 0.99
    n_delay: int = 5
    max_steps: int = 200_000
    n_uphill_max: int = 2000   # give up after this many uphill steps in a row

    def array(self) -> np.ndarray:
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)


@njit(cache=True)
def fire_minimize(x, free, radii, lattice, cell_start, cell_verts, springs, rest, eps, periodic, n,
                  prm):
    """Minimize U over the free DOFs of x (modified in place).

    Returns (n_steps, max_free_force, U, granular_virial_trace, spring_virial_trace, converged).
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
        if P > 0.0:
            n_pos += 1
            n_neg = 0
            if n_pos > n_delay:
                dt = min(dt * f_inc, dt_max)
                alpha *= f_alpha
        else:
            n_pos = 0
            n_neg += 1
            if n_neg > n_up_max:
                return step, fmax, U, W, Wb, False
            if step >= n_delay:
                dt = max(dt * f_dec, dt_min)
                alpha = alpha_start
            for i in range(m):
                x[i] -= 0.5 * dt * v[i]
                v[i] = 0.0
        # semi-implicit Euler with FIRE mixing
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


def minimize(cell, params: FireParams | None = None):
    """Relax the free DOFs of ``cell`` in place; returns (n_steps, max_force, U, converged)."""
    params = params or FireParams()
    x = cell.x
    steps, fmax, U, _, _, ok = fire_minimize(x, cell.free, *cell.kernel_args(), params.array())
    cell.set_x(x)
    return int(steps), float(fmax), float(U), bool(ok)
