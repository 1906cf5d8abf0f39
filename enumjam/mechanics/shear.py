"""The quasistatic shear protocol (paper Methods; docs/model.md protocol 3), for cells and assemblies.

Rotate the cell clockwise by theta, clamp every vertex (an assembly keeps its vertex mask), then apply
simple shear x += d gamma * y
(Lees-Edwards lattice deformation for ``pbc``) in ``n_steps`` steps, each followed by FIRE and a
Newton polish of the disks (residual forces ~1e-16, so that G agrees with linear response to 1e-6).
By default the steps go both ways from gamma = 0 (``centered``), which removes the O(dgamma) bias of
the strain dependence of G; ``centered=False`` is the paper's one-sided protocol.
The shear stress Sigma = -Sigma_xy of the total (pp + pb + bb) virial stress is fitted linearly,

    Sigma(gamma) = Sigma_0 + G_c gamma,       G_c = d Sigma / d gamma,      quality 1 - R^2.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .. import potentials as P
from ..cell import Cell
from ..errors import EnumjamError
from ..fire import FireParams
from .elastic import _signature, mechanics_cell, relax


@dataclass
class ShearResult:
    theta: float
    G: float
    one_minus_r2: float
    gamma: np.ndarray
    sigma: np.ndarray
    max_force: float        # largest residual force over all steps
    network_changed: bool   # the overlapping interactions changed during the steps
    seconds: float
    vertices: np.ndarray = None   # (steps + 1, V, 2) vertex positions at each gamma (rotated frame)


def linear_fit(x, y):
    """Least-squares y = a + b x; returns (a, b, 1 - R^2)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    xm, ym = x.mean(), y.mean()
    sxx = np.sum((x - xm) ** 2)
    b = np.sum((x - xm) * (y - ym)) / sxx
    a = ym - b * xm
    res = np.sum((y - a - b * x) ** 2)
    tot = np.sum((y - ym) ** 2)
    return a, b, (res / tot if tot > 0 else 0.0)


def shear_stress(cell: Cell) -> float:
    """Sigma = -Sigma_xy of the total virial stress (paper sign; docs/model.md)."""
    return -float(P.stress(cell)[0, 1])


def shear_modulus(cell: Cell, theta: float, dgamma: float = 5e-9, n_steps: int = 10,
                  fire: FireParams | None = None, newton: int = 4, prepared: bool = False,
                  centered: bool = True) -> ShearResult:
    """G_c(theta) by quasistatic simple shear (docs/model.md protocol 3), the ``shear`` method.

    ``centered`` (default) shears n_steps/2 steps forward and n_steps/2 backward from the relaxed
    state at gamma = 0, so that the fitted slope is G at gamma = 0 up to O(dgamma^2); the paper's
    one-sided protocol (``centered=False``, gamma = 0 .. n dgamma) returns G at gamma ~ n dgamma / 2,
    off by G'(gamma) n dgamma / 2 (~1e-6 relative for some N=4 cells).  ``newton=0`` gives the plain
    FIRE protocol (its error is then set by ``fire.ftol``).
    """
    if not (dgamma > 0 and n_steps >= 2):
        raise EnumjamError(f"shear needs dgamma > 0 and at least 2 steps, got {dgamma}, {n_steps}")
    t0 = time.perf_counter()
    c = cell.copy() if prepared else mechanics_cell(cell)
    c.rotate(theta)
    fmax = relax(c, fire, newton)
    sig0 = _signature(c, c.x)
    gam = [0.0]
    sig = [shear_stress(c)]
    verts = [c.verts.copy()]
    changed = False
    branches = [(c, 1.0, n_steps - n_steps // 2), (c.copy(), -1.0, n_steps // 2)] if centered else [(c, 1.0, n_steps)]
    for b, sign, m in branches:
        for k in range(1, m + 1):
            b.shear(sign * dgamma)
            fmax = max(fmax, relax(b, fire, newton))
            gam.append(sign * k * dgamma)
            sig.append(shear_stress(b))
            verts.append(b.verts.copy())
            changed |= _signature(b, b.x) != sig0       # at every step: a contact may open and close again
    order = np.argsort(gam)
    gam = np.array(gam)[order]
    sig = np.array(sig)[order]
    _, G, q = linear_fit(gam, sig)
    return ShearResult(float(theta), float(G), float(q), gam, sig, float(fmax), bool(changed),
                       time.perf_counter() - t0, np.array(verts)[order])
