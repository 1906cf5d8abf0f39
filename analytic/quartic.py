"""Quartic modes: Taylor expansion of Delta U along a mode and the quadratic-to-quartic crossover
(paper Appendix A, Eq. A1 and Fig. quarticmodes), with a minimal model solved in closed form.

Taylor expansion (Eq. A1) along a unit direction u about a force-balanced R_0:

    Delta U(delta) = k2 delta^2 / 2 + k3 delta^3 / 6 + k4 delta^4 / 24 + O(delta^5),
    k_n = d^n U(R_0 + delta u) / d delta^n at delta = 0   (k1 = 0 by force balance, k2 = u.M.u).

The crossover where the quadratic and quartic terms are equal is delta_c = sqrt(12 k2 / k4)
(the same as sqrt(a/b) of a fit Delta U = a delta^2 + b delta^4).

Minimal model: two disks and one soft direction.  Two equal disks of radius R in a rhombus of side L = 1
whose walls are rigid but freely jointed (the rigid-wall limit of the flw N = 2 cell); the soft
coordinate is the half corner angle alpha at the two corners V0, V2 that hold the disks.  By the
reflection symmetry the disks sit on the long diagonal, at distance s from their corners, so the
wall distance is s sin(alpha) and the disk-disk distance 2 cos(alpha) - 2 s.  The energy (Eqs. 1-2)

    U(alpha, s) = 4 (eps_pb/2) (1 - s sin(alpha)/R)^2 + (eps_pp/2) (1 - (cos(alpha) - s)/R)^2

is quadratic in s; minimizing over s exactly (`relaxed_energy`) gives

    U_rel(alpha) = K(alpha) xi(alpha)^2 / 2,   xi = 1 - r_max(alpha)/R,
    K = (1 + sin alpha)^2 / (1/(4 eps_pb) + sin^2(alpha)/eps_pp),
    r_max(alpha) = sin(alpha) cos(alpha) / (1 + sin(alpha))   (largest disks that fit).

r_max is stationary at sin(alpha*) = (sqrt 5 - 1)/2 = 1/golden ratio (the root of u^3 + 2u^2 - 1 = 0),
where r* = u^(5/2) and phi_J = 2 pi r*^2 / sin(2 alpha*) = pi u^(7/2) = 0.58303...  Because r_max is
stationary, the overlap grows only as delta^2 along the soft direction: at p -> 0, Delta U ~ delta^4.
At pressure p (xi_0 = 2 A p / K, A = sin 2alpha, from p = (phi/A) dU/dphi):
k2 = K xi_0 |r''|/R + O(p^2), k4 = 3 K (r''/R)^2 + O(p), so to leading order

    delta_c(p) = sqrt(12 k2/k4) = 2 sqrt(xi_0 R / |r''|) = 2 sqrt(2 A p R / (K |r''|))  ~ p^(1/2).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

delta = sp.Symbol("delta", real=True)
al, s, R = sp.symbols("alpha s R", positive=True)
eps_pp, eps_pb = sp.symbols("epsilon_pp epsilon_pb", positive=True)


# ------------------------------------------------------------------ generic Taylor expansion
def taylor_coefficients(U, xs, x0, u, order: int = 4, prec: int = 40) -> list:
    """[k1, ..., k_order], k_n = d^n/d delta^n U(x0 + delta u) at delta = 0 (Eq. A1), exactly
    differentiated by sympy and evaluated with ``prec`` digits."""
    sub = {x: sp.Float(a, prec) + delta * sp.Float(b, prec) for x, a, b in zip(xs, x0, u)}
    f = U.subs(sub)
    out = []
    for n in range(1, order + 1):
        f = sp.diff(f, delta)
        out.append(sp.N(f.subs(delta, 0), prec))
    return out


def delta_c(k2, k4):
    """Crossover amplitude where k2 delta^2/2 = k4 delta^4/24: delta_c = sqrt(12 k2 / k4)."""
    return sp.sqrt(12 * k2 / k4) if isinstance(k2, sp.Basic) else np.sqrt(12.0 * k2 / k4)


def taylor_dU(k, d):
    """The truncated series sum_n k_n d^n / n! (numpy)."""
    d = np.asarray(d, dtype=float)
    return sum(float(kn) * d ** (n + 1) / float(sp.factorial(n + 1)) for n, kn in enumerate(k))


# ------------------------------------------------------------------ the minimal model
def model_energy() -> sp.Expr:
    """U(alpha, s) of the two-disk rigid-rhombus model (all five contacts overlapping)."""
    return (4 * eps_pb / 2 * (1 - s * sp.sin(al) / R) ** 2
            + eps_pp / 2 * (1 - (sp.cos(al) - s) / R) ** 2)


@lru_cache(maxsize=None)
def relaxed_energy() -> dict:
    """Exact minimization over s: s*(alpha), U_rel(alpha), and the check U_rel = K xi^2 / 2."""
    U = model_energy()
    s_star = sp.solve(sp.diff(U, s), s)[0]
    U_rel = sp.simplify(U.subs(s, s_star))
    r_max = sp.sin(al) * sp.cos(al) / (1 + sp.sin(al))
    K = (1 + sp.sin(al)) ** 2 / (1 / (4 * eps_pb) + sp.sin(al) ** 2 / eps_pp)
    closed = K * (1 - r_max / R) ** 2 / 2
    assert sp.simplify(U_rel - closed) == 0
    # r_max from the contact equations s sin(alpha) = R, cos(alpha) - s = R
    sol = sp.solve([s * sp.sin(al) - R, sp.cos(al) - s - R], [s, R], dict=True)[0]
    assert sp.simplify(sol[R] - r_max) == 0
    return {"s_star": s_star, "U_rel": closed, "K": K, "r_max": r_max}


@lru_cache(maxsize=None)
def jamming_angle() -> dict:
    """alpha* maximizing r_max: sin(alpha*) = (sqrt 5 - 1)/2; r* = u^(5/2); phi_J = pi u^(7/2)."""
    u = sp.Symbol("u", positive=True)
    r_max = relaxed_energy()["r_max"]
    # d r_max / d alpha = 0, written in u = sin(alpha) (cos^2 = 1 - u^2)
    num = sp.numer(sp.together(sp.diff(r_max, al)))
    poly = sp.factor(sp.expand(sp.expand_trig(num).subs(sp.cos(al) ** 2, 1 - sp.sin(al) ** 2)
                               .subs(sp.cos(al), sp.sqrt(1 - u ** 2)).subs(sp.sin(al), u)))
    roots = [rt for rt in sp.solve(poly, u) if rt.is_real and 0 < rt < 1]
    u0 = sp.nsimplify(roots[0])
    a0 = sp.asin(u0)
    r0 = sp.simplify(r_max.subs(al, a0))
    area = sp.simplify(sp.sin(2 * a0))
    phi = sp.simplify(2 * sp.pi * r0 ** 2 / area)
    r2 = sp.simplify(sp.diff(r_max, al, 2).subs(al, a0))
    return {"u": u0, "alpha": a0, "r": r0, "area": area, "phi_J": phi, "r_second": r2,
            "polynomial": poly}


def leading_delta_c(p, e_pp: float = 1.0, e_pb: float = 1.0):
    """Leading-order crossover delta_c(p) = 2 sqrt(2 A p R / (K |r''|)) at alpha*, R = r* (closed form)."""
    j = jamming_angle()
    K = relaxed_energy()["K"].subs({al: j["alpha"], eps_pp: e_pp, eps_pb: e_pb})
    expr = 2 * sp.sqrt(2 * j["area"] * sp.Symbol("p") * j["r"] / (K * abs(j["r_second"])))
    if isinstance(p, sp.Basic):
        return expr.subs(sp.Symbol("p"), p)
    return np.asarray(sp.lambdify(sp.Symbol("p"), sp.N(expr), "numpy")(np.asarray(p, float)), float)


class Model:
    """The minimal model at disk radius R_ (numerics from the closed forms, mpmath precision)."""

    def __init__(self, R_: float, e_pp: float = 1.0, e_pb: float = 1.0, prec: int = 40):
        self.R, self.prec = R_, prec
        sub = {R: sp.Float(R_, prec), eps_pp: e_pp, eps_pb: e_pb}
        self.U = relaxed_energy()["U_rel"].subs(sub)
        self.K = relaxed_energy()["K"].subs(sub)
        a0 = sp.N(jamming_angle()["alpha"], prec)
        self.alpha_eq = sp.nsolve(sp.diff(self.U, al), al, a0, prec=prec)
        self.U0 = self.U.subs(al, self.alpha_eq)
        self._f = sp.lambdify(al, self.U, "mpmath")

    def pressure(self) -> float:
        """p = (phi/A) dU/dphi = (R/2A) dU/dR at fixed alpha (A = sin 2alpha, L = 1)."""
        Ufull = relaxed_energy()["U_rel"].subs({eps_pp: 1, eps_pb: 1})
        dUdR = sp.diff(Ufull, R).subs({R: self.R, al: self.alpha_eq})
        return float(self.R * dUdR / (2 * sp.sin(2 * self.alpha_eq)))

    def coefficients(self) -> list:
        """[k1, k2, k3, k4] of Delta U along delta = alpha - alpha_eq (k1 = 0: torque balance)."""
        f = self.U.subs(al, self.alpha_eq + delta)
        out = []
        for _ in range(4):
            f = sp.diff(f, delta)
            out.append(float(sp.N(f.subs(delta, 0), self.prec)))
        return out

    def dU(self, d) -> np.ndarray:
        """Exact Delta U(delta) = U_rel(alpha_eq + delta) - U_rel(alpha_eq) (mpmath, then float)."""
        import mpmath as mp
        with mp.workdps(self.prec):
            a0, U0 = mp.mpf(str(self.alpha_eq)), mp.mpf(str(self.U0))
            return np.array([float(self._f(a0 + mp.mpf(float(x))) - U0) for x in np.atleast_1d(d)])

    def delta_c(self) -> float:
        k = self.coefficients()
        return float(delta_c(k[1], k[3]))


def rhombus_cell(alpha: float, R_: float):
    """The model as an enumjam fxw cell: rhombus of side 1 with corner angle 2 alpha at V0 = (0, 0)
    and V2, walls clamped, two disks of radius R_ on the long diagonal (to be relaxed)."""
    from enumjam.cell import Cell
    c2, s2 = np.cos(2 * alpha), np.sin(2 * alpha)
    V = np.array([[0.0, 0.0], [1.0, 0.0], [1.0 + c2, s2], [c2, s2]])
    d = R_ / np.sin(alpha)
    c1 = d * np.array([np.cos(alpha), np.sin(alpha)])
    cell = Cell("fxw", np.full(2, R_), np.array([c1, V[2] - c1]), verts=V, cell_start=[0, 2],
                cell_verts=[[0, 1, 2, 3]])
    cell.clamp_vertices()
    return cell


def enumjam_dU(model: Model, deltas) -> np.ndarray:
    """enumjam's Delta U(delta): relax the disks (FIRE + Newton) in the clamped rhombus at
    alpha_eq + delta and alpha_eq, energies from `enumjam.potentials.energy`."""
    from enumjam import potentials as P
    from enumjam.fire import FireParams
    from enumjam.mechanics.elastic import relax

    def U_at(a):
        c = rhombus_cell(a, model.R)
        relax(c, FireParams(ftol=1e-15), newton=8)
        return P.energy(c)

    a0 = float(model.alpha_eq)
    U0 = U_at(a0)
    return np.array([U_at(a0 + float(x)) - U0 for x in np.atleast_1d(deltas)])
