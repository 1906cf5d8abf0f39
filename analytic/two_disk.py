"""N = 2 monodisperse disks in a fixed-wall (fxw) cell: phi_J(theta, gamma) in closed form (paper App. C).

Derivation (sympy, from the geometry, not from the printed equations):

1. The unit square with vertices v0..v3 = (0,0), (1,0), (1,1), (0,1) is rotated clockwise by theta,
   Q = [[cos, sin], [-sin, cos]], then sheared, S = [[1, gamma], [0, 1]] (x += gamma y):
   V_i = S Q v_i.  The side vectors are a_vec = V1 - V0 and b_vec = V3 - V0, so (Eqs. length_a, length_b)

       a^2 = 1 - 2 gamma sin cos + gamma^2 sin^2,     b^2 = 1 + 2 gamma sin cos + gamma^2 cos^2,

   the corner angle 2 alpha at V0 (and V2) is cos 2alpha = a_vec.b_vec / (a b) with (Eq. alpha)
   a_vec.b_vec = gamma (cos^2 - sin^2) - gamma^2 sin cos, and the area is det(S Q) = 1.
2. In the frame with a_vec along +x (a rigid rotation, which changes no length), disk 1 sits in the
   corner V0 touching both walls: centre (r cot alpha, r).  The parallelogram is centrally symmetric,
   so disk 2 sits in the opposite corner V2 = (a + b cos 2alpha, b sin 2alpha) at
   V2 - c1 = (a + b cos 2alpha - r cot alpha, b sin 2alpha - r).
3. Contact |c2 - c1| = 2 r is the quadratic A r^2 + B r + C = 0 with
   A = 4 cot^2 alpha, B = -4 (a cot alpha + b (cot alpha cos 2alpha + sin 2alpha)),
   C = a^2 + 2 a b cos 2alpha + b^2 (Eqs. A, B, C); the smaller root r_J = (-B - sqrt(B^2 - 4AC)) / (2A)
   keeps the disks inside (Eq. r1), and phi_J = 2 pi r_J^2 / area (Eq. phi_gamma_theta, area = 1).

Misprints found in Appendix C (see docs/analytic.md):
* y_2 is printed as ``b sin 2alpha - r cot alpha``; the geometry (and the printed A, B, C, which are
  only consistent with it) gives y_2 = b sin 2alpha - r.
* The clockwise-rotated vertex (1, 0) is printed as (cos theta, sin theta); it is (cos theta, -sin theta)
  (the sheared vertex printed next, (cos theta - gamma sin theta, -sin theta), uses the right sign).

The closed form describes the packing whose disks sit in the corners V0 and V2 (the image of the
square's vertices (0,0) and (1,1)); for gamma > 0 at theta = 0 these are the acute corners.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

theta, gamma, r = sp.symbols("theta gamma r", real=True)

#: the unit square, counter-clockwise
SQUARE = [sp.Matrix([0, 0]), sp.Matrix([1, 0]), sp.Matrix([1, 1]), sp.Matrix([0, 1])]


def rotation_clockwise(t) -> sp.Matrix:
    """Q(theta): the clockwise rotation used by the paper and by `Cell.rotate`."""
    return sp.Matrix([[sp.cos(t), sp.sin(t)], [-sp.sin(t), sp.cos(t)]])


def shear_matrix(g) -> sp.Matrix:
    """S(gamma): simple shear x += gamma y (paper Methods, `Cell.shear`)."""
    return sp.Matrix([[1, g], [0, 1]])


def vertices(t=theta, g=gamma) -> list[sp.Matrix]:
    """V_i = S(gamma) Q(theta) v_i, the four cell vertices (about the origin)."""
    M = shear_matrix(g) * rotation_clockwise(t)
    return [sp.simplify(M * v) for v in SQUARE]


@lru_cache(maxsize=None)
def geometry() -> dict:
    """Side lengths a, b (Eqs. length_a, length_b), cos 2alpha (Eq. alpha), area, derived symbolically."""
    V = vertices()
    avec, bvec = V[1] - V[0], V[3] - V[0]
    a2 = sp.expand(sp.simplify(avec.dot(avec)))
    b2 = sp.expand(sp.simplify(bvec.dot(bvec)))
    dot = sp.expand(sp.simplify(avec.dot(bvec)))
    area = sp.simplify(avec[0] * bvec[1] - avec[1] * bvec[0])
    a, b = sp.sqrt(a2), sp.sqrt(b2)
    cos2a = dot / (a * b)
    return {"a": a, "b": b, "a2": a2, "b2": b2, "dot": dot, "cos2alpha": cos2a,
            "alpha": sp.acos(cos2a) / 2, "area": area}


@lru_cache(maxsize=None)
def quadratic() -> dict:
    """A, B, C of A r^2 + B r + C = 0, derived from the contact condition |c2 - c1| = 2 r.

    Expressed in the symbols a, b, alpha (Eqs. A, B, C) and returned with the disk centres.
    """
    a, b, al = sp.symbols("a b alpha", positive=True)
    cot = sp.cot(al)
    c1 = sp.Matrix([r * cot, r])
    V2 = sp.Matrix([a + b * sp.cos(2 * al), b * sp.sin(2 * al)])
    c2 = V2 - c1                               # central symmetry of the parallelogram
    poly = sp.Poly(sp.expand((c2 - c1).dot(c2 - c1) - (2 * r) ** 2), r)
    A_, B_, C_ = (poly.coeff_monomial(r ** k) for k in (2, 1, 0))
    return {"A": A_, "B": B_, "C": C_, "c1": c1, "c2": c2, "symbols": (a, b, al)}


def printed_equations() -> dict:
    """The paper's printed Eqs. A, B, C and disk centres, transcribed only to be checked."""
    a, b, al = sp.symbols("a b alpha", positive=True)
    cot = sp.cot(al)
    return {"A": 4 * cot ** 2,
            "B": -4 * (a * cot + b * (cot * sp.cos(2 * al) + sp.sin(2 * al))),
            "C": a ** 2 + 2 * a * b * sp.cos(2 * al) + b ** 2,
            "x1": r * cot, "y1": r,
            "x2": a + b * sp.cos(2 * al) - r * cot, "y2": b * sp.sin(2 * al) - r * cot,
            "a": sp.sqrt(1 - 2 * gamma * sp.sin(theta) * sp.cos(theta) + gamma ** 2 * sp.sin(theta) ** 2),
            "b": sp.sqrt(1 + 2 * gamma * sp.sin(theta) * sp.cos(theta) + gamma ** 2 * sp.cos(theta) ** 2),
            "cos2alpha_numerator": gamma * (sp.cos(theta) ** 2 - sp.sin(theta) ** 2)
            - gamma ** 2 * sp.sin(theta) * sp.cos(theta),
            "V1_rotated": sp.Matrix([sp.cos(theta), sp.sin(theta)])}


def _substituted(expr_by_name):
    """Replace cot(alpha), cos 2alpha, sin 2alpha, a, b by their (theta, gamma) forms (step 1)."""
    g = geometry()
    a_, b_, al_ = quadratic()["symbols"]
    k = g["cos2alpha"]
    s2 = g["area"] / (g["a"] * g["b"])              # sin 2alpha (area = a b sin 2alpha)
    cot = sp.sqrt((1 + k) / (1 - k))                 # cot alpha, 0 < alpha < pi/2
    ct, kk, ss = sp.symbols("ct kk ss")
    sub = {sp.cot(al_): ct, sp.cos(2 * al_): kk, sp.sin(2 * al_): ss}
    back = {ct: cot, kk: k, ss: s2, a_: g["a"], b_: g["b"]}
    out = {}
    for name, e in expr_by_name.items():
        e = e.subs(sub)
        assert e.free_symbols <= {a_, b_, ct, kk, ss, r}, e
        out[name] = e.subs(back, simultaneous=True)
    return out


@lru_cache(maxsize=None)
def r_J_expr() -> sp.Expr:
    """r_J(theta, gamma) = (-B - sqrt(B^2 - 4 A C)) / (2 A), the smaller root (Eq. r1, r = r_2).

    Written with cot^2 alpha = (1 + cos 2alpha)/(1 - cos 2alpha), sin 2alpha = area/(a b), so the
    expression is algebraic in a, b and a.b.
    """
    q = quadratic()
    c = _substituted({n: q[n] for n in "ABC"})
    A_, B_, C_ = c["A"], c["B"], c["C"]
    return (-B_ - sp.sqrt(B_ ** 2 - 4 * A_ * C_)) / (2 * A_)


@lru_cache(maxsize=None)
def phi_J_expr() -> sp.Expr:
    """phi_J(theta, gamma) = 2 pi r_J^2 / area (Eq. phi_gamma_theta; area = 1)."""
    return 2 * sp.pi * r_J_expr() ** 2 / geometry()["area"]


@lru_cache(maxsize=None)
def _numeric():
    f_phi = sp.lambdify((theta, gamma), phi_J_expr(), "numpy")
    f_r = sp.lambdify((theta, gamma), r_J_expr(), "numpy")
    return f_phi, f_r


def _is_symbolic(*args) -> bool:
    return any(isinstance(x, sp.Basic) for x in args)


def phi_J(th, g):
    """phi_J(theta, gamma) (Eq. phi_gamma_theta): floats, numpy arrays or sympy expressions."""
    if _is_symbolic(th, g):
        return phi_J_expr().subs({theta: th, gamma: g}, simultaneous=True)
    f_phi, _ = _numeric()
    return f_phi(np.asarray(th, dtype=float), np.asarray(g, dtype=float)) + 0.0


def r_J(th, g):
    """Disk radius at jamming onset in the unit-area cell (Eq. r1, smaller root)."""
    if _is_symbolic(th, g):
        return r_J_expr().subs({theta: th, gamma: g}, simultaneous=True)
    _, f_r = _numeric()
    return f_r(np.asarray(th, dtype=float), np.asarray(g, dtype=float)) + 0.0


@lru_cache(maxsize=None)
def gamma_derivatives_at_zero() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """(phi_J, d phi_J/d gamma, d^2 phi_J/d gamma^2) at gamma = 0 in closed form, functions of theta.

    Implicit differentiation of F(r, gamma) = A r^2 + B r + C = 0 at the square (gamma = 0,
    r_0 = 1 - 1/sqrt 2): r' = -F_g/F_r, r'' = -(F_gg + 2 F_gr r' + F_rr r'^2)/F_r, and with
    phi = 2 pi r^2 (unit area): phi' = 4 pi r_0 r', phi'' = 4 pi (r'^2 + r_0 r'').  Results:

        phi_J(theta, 0)   = 2 pi (1 - 1/sqrt 2)^2 = pi (3 - 2 sqrt 2)
        phi_J'(theta, 0)  = pi (5 sqrt 2 - 7) cos 2theta
        phi_J''(theta, 0) = (pi/2) [(38 - 27 sqrt 2) cos^2 2theta + (14 - 10 sqrt 2) sin 2theta
                                    + (2 - sqrt 2) sin^2 2theta]
    """
    q = quadratic()
    F = _substituted({"F": q["A"] * r ** 2 + q["B"] * r + q["C"]})["F"]
    r0 = 1 - 1 / sp.sqrt(2)
    # the square: r0 solves F(r, 0) = 0 and is the smaller root
    assert sp.simplify(F.subs(gamma, 0).subs(r, r0)) == 0

    def at0(e):
        return sp.simplify(e.subs(gamma, 0).subs(r, r0))

    Fr, Fg = at0(sp.diff(F, r)), at0(sp.diff(F, gamma))
    Frr, Fgr, Fgg = at0(sp.diff(F, r, 2)), at0(sp.diff(F, gamma, r)), at0(sp.diff(F, gamma, 2))
    r1 = -Fg / Fr
    r2 = -(Fgg + 2 * Fgr * r1 + Frr * r1 ** 2) / Fr
    c0 = sp.simplify(2 * sp.pi * r0 ** 2)
    c1 = sp.simplify(4 * sp.pi * r0 * r1)
    c2 = sp.simplify(4 * sp.pi * (r1 ** 2 + r0 * r2))
    return c0, c1, c2


def dphi_dgamma0(th):
    """d phi_J / d gamma at gamma = 0 (closed form, see `gamma_derivatives_at_zero`)."""
    e = gamma_derivatives_at_zero()[1]
    if _is_symbolic(th):
        return e.subs(theta, th)
    return sp.lambdify(theta, e, "numpy")(np.asarray(th, dtype=float)) + 0.0 * np.asarray(th, dtype=float)


def d2phi_dgamma2_0(th):
    """d^2 phi_J / d gamma^2 at gamma = 0 (closed form); < 0: phi_J concave downward in gamma."""
    e = gamma_derivatives_at_zero()[2]
    if _is_symbolic(th):
        return e.subs(theta, th)
    return sp.lambdify(theta, e, "numpy")(np.asarray(th, dtype=float)) + 0.0 * np.asarray(th, dtype=float)


def disk_centres(th: float, g: float, L: float = 1.0) -> tuple[np.ndarray, float, np.ndarray]:
    """(vertices (4,2), r_J, centres (2,2)) of the jammed N = 2 packing in the lab frame, side L.

    Vertices are S Q v_i about the origin (like the paper); the centres follow from step 2 of the
    derivation written with vectors: c1 = V0 + r cot(alpha) a_hat + r n_a, n_a the inward normal.
    """
    Qn = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
    Sn = np.array([[1.0, g], [0.0, 1.0]])
    V = (Sn @ Qn @ np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float).T).T * L
    av, bv = V[1] - V[0], V[3] - V[0]
    a, b = np.linalg.norm(av), np.linalg.norm(bv)
    ah = av / a
    na = np.array([-ah[1], ah[0]])                      # inward (cell is counter-clockwise)
    k = av @ bv / (a * b)
    cot = np.sqrt((1 + k) / (1 - k))
    rr = float(r_J(th, g)) * L
    c1 = V[0] + rr * cot * ah + rr * na
    c2 = V[2] - (c1 - V[0])
    return V, rr, np.array([c1, c2])


# ------------------------------------------------------------------ enumjam counterpart
def enumjam_cell(th: float, g: float, p_target: float = 1e-7, shrink: float = 0.9):
    """The enumjam N = 2 fxw cell jammed at (theta, gamma) to the granular pressure ``p_target``.

    `square_cell('fxw', radii, pos, L=1)` with the disks on the diagonal (0,0)-(1,1) at radius
    ``shrink`` r_J(0, 0), then `Cell.rotate(theta)`, `Cell.shear(gamma)` and protocol 1 with the walls
    clamped (`enumjam.protocols.jam_cell`, which compresses the cell: phi, not r, is comparable).
    """
    from enumjam.cell import square_cell
    from enumjam.errors import EnumjamError
    from enumjam.protocols import jam_cell
    r0 = 1.0 - 1.0 / np.sqrt(2.0)
    pos = np.array([[0.32, 0.32], [0.68, 0.68]])
    cell = square_cell("fxw", np.full(2, shrink * r0), pos, L=1.0)
    cell.rotate(th)
    cell.shear(g)
    res = jam_cell(cell, p_target=p_target)
    if not res.ok:
        raise EnumjamError(f"jamming the N=2 fxw cell failed (status {res.status})")
    return res.cell


def enumjam_phi_J(th: float, g: float, method: str = "refine", p_target: float = 1e-7) -> float:
    """phi_J of the numerically jammed N = 2 fxw cell.

    ``refine``: `enumjam.refine.jamming_point` (contact equations in mpmath, p -> 0 exactly);
    ``extrapolate``: phi(p) = phi_J + c p + O(p^2) from p_target and 2 p_target (enumjam protocol only).
    """
    from enumjam import potentials as P
    if method == "refine":
        from enumjam import refine
        return float(refine.jamming_point(enumjam_cell(th, g, p_target), dps=30))
    pts = []
    for p in (p_target, 2 * p_target):
        c = enumjam_cell(th, g, p)
        pts.append((P.pressure(c), c.phi()))
    (p1, f1), (p2, f2) = pts
    return f1 - (f2 - f1) / (p2 - p1) * p1
