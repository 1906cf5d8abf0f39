"""The harmonic contact law of every interaction, written once (paper Eqs. 1-3; docs/model.md).

Every interaction of enumjam -- disk-disk (Eq. 1), disk-wall (Eq. 2) and wall spring (Eq. 3) -- is
the same law of one separation r and one contact distance s:

    delta(r)  = 1 - r/s                              (dimensionless overlap; > 0 in contact)
    U(r)      = eps/2 delta^2                        (energy)
    U'(r)     = -eps delta / s                        (radial derivative)
    f/r       = -U'(r)/r = eps delta / (s r)          (force magnitude over r: f_vec = (f/r) d_vec)
    U''(r)    = eps / s^2                             (radial stiffness, independent of r)

with s = R_j + R_k (disk-disk), s = R_j (disk-wall, r the distance to the segment) and s = L0
(springs, two-sided: they act for r > s too).  The one-sided interactions vanish for r >= s, which
the callers test on r^2 < s^2 (the scalar kernels before taking the square root; the vectorized
FIRE kernel, `enumjam.fire_terms`, evaluates the law for every candidate and keeps the terms of
those in contact).  The energy scales eps are
eps[EPS_PP], eps[EPS_PB], eps[EPS_BB] of `Cell.kernel_args`.

Each helper is a plain Python function of scalars, so that the same arithmetic runs in float64,
complex128 (the complex-step Jacobian of `enumjam.refine`), numpy arrays and mpmath numbers, and an
``njit(inline='always')`` twin (prefix ``nb_``) that Numba kernels inline: scalar arguments cost
nothing in the fused FIRE loop (measured, benchmarks/bench_jam.py), and the expressions are the ones
the kernels always used, in the same order, so trajectories are bitwise unchanged.
"""
from __future__ import annotations

from numba import njit

EPS_PP, EPS_PB, EPS_BB = 0, 1, 2   # indices into the eps array of `Cell.kernel_args`


def contact_distance(ra, rb):
    """s = R_a + R_b: the centre distance at which two disks touch (disk-wall: s = R_j alone)."""
    return ra + rb


def overlap(r, s):
    """delta = 1 - r/s."""
    return 1.0 - r / s


def energy(e, d):
    """U = eps/2 delta^2 (d = delta = `overlap`)."""
    return 0.5 * e * d * d


def force_over_r(e, d, s, r):
    """f/r = eps delta / (s r): the force on the first body is (f/r) (x_a - x_b)."""
    return e * d / (s * r)


def dudr(e, d, s):
    """U'(r) = -eps delta / s."""
    return -e * d / s


def stiffness(e, s):
    """U''(r) = eps / s^2 (the harmonic law's radial stiffness does not depend on r)."""
    return e / (s * s)


_inline = {"cache": True, "inline": "always", "error_model": "numpy"}
nb_contact_distance = njit(**_inline)(contact_distance)
nb_overlap = njit(**_inline)(overlap)
nb_energy = njit(**_inline)(energy)
nb_force_over_r = njit(**_inline)(force_over_r)
nb_dudr = njit(**_inline)(dudr)
nb_stiffness = njit(**_inline)(stiffness)
