"""Rotation of the 3x3 stiffness matrix, C(theta) = R^T(theta) C(0) R(theta) (paper Appendix B).

Conventions (the same as `enumjam.mechanics.elastic`): Voigt order (xx, yy, xy) with engineering shear,
strain vector e = (E_xx, E_yy, 2 E_xy), E the Green strain, so that the energy density is
w = e^T C e / 2 (plus the prestress term) and C_33 is the shear modulus of the unstressed cell.

Derivation.  The cell is rotated clockwise by theta, v_lab = Q v_body with Q = [[c, s], [-s, c]]
(`Cell.rotate`).  A lab deformation F acts on the body as Q^T F Q, so the body-frame Green strain is
E_body = Q^T E_lab Q.  In Voigt form e_body = R(theta) e_lab, with R read off column by column from
the three unit lab strains; this gives exactly the printed matrix (Eq. rc_matrix)

    R = [[cos^2, sin^2, -sin 2t / 2], [sin^2, cos^2, sin 2t / 2], [sin 2t, -sin 2t, cos 2t]].

Energy invariance, e_body^T C(0) e_body = e_lab^T C(theta) e_lab, gives C(theta) = R^T C(0) R, whose
six independent elements (`rotated_elements`) are checked against the printed Eqs. c11_rot ... c33_rot
(`printed_elements`, transcribed only to be compared): all six agree identically (no misprint).

Sign caveat: the formulas hold for C defined as the Hessian of the energy density in the Green strain
(convention-free) or, equivalently, for any stress/strain pair whose normal and shear components carry
the same sign convention.  With the paper's mixed convention (p from compressive normal stresses, but
shear stress Sigma = -Sigma_xy), C_13 and C_23 flip sign, which is the same as theta -> -theta.
At finite pressure the simple-shear modulus is G(theta) = C_33(theta) - Sigma'_yy(theta),
Sigma' = Q Sigma Q^T (positive compressive), a prestress term the printed Appendix B omits; it
vanishes as p -> 0.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

theta = sp.Symbol("theta", real=True)
C11, C12, C13, C22, C23, C33 = sp.symbols("C11 C12 C13 C22 C23 C33", real=True)
ELEMENTS = ("C11", "C12", "C13", "C22", "C23", "C33")
VOIGT = ((0, 0), (1, 1), (0, 1))


def C0_symbolic() -> sp.Matrix:
    """The reference stiffness C(0) as a symmetric matrix of symbols."""
    return sp.Matrix([[C11, C12, C13], [C12, C22, C23], [C13, C23, C33]])


def rotation_clockwise(t=theta) -> sp.Matrix:
    """Q(theta) = [[cos, sin], [-sin, cos]], the clockwise rotation of `Cell.rotate`."""
    return sp.Matrix([[sp.cos(t), sp.sin(t)], [-sp.sin(t), sp.cos(t)]])


def _tensor(e) -> sp.Matrix:
    """Voigt engineering vector (E_xx, E_yy, 2 E_xy) -> symmetric 2x2 tensor."""
    half = sp.Rational(1, 2)
    return sp.Matrix([[e[0], half * e[2]], [half * e[2], e[1]]])


def _voigt(E) -> list:
    return [E[0, 0], E[1, 1], 2 * E[0, 1]]


@lru_cache(maxsize=None)
def R_derived() -> sp.Matrix:
    """R(theta) with e_body = R e_lab, from E_body = Q^T E_lab Q (derivation in the module docstring)."""
    Q = rotation_clockwise()
    cols = []
    for k in range(3):
        e = [sp.Integer(0)] * 3
        e[k] = sp.Integer(1)
        cols.append(_voigt(Q.T * _tensor(e) * Q))
    R = sp.Matrix(3, 3, lambda i, j: cols[j][i])
    return R.applyfunc(lambda x: sp.trigsimp(x))


def R_printed() -> sp.Matrix:
    """The printed Eq. rc_matrix (transcribed only to be checked)."""
    c, s, t = sp.cos(theta), sp.sin(theta), theta
    return sp.Matrix([[c ** 2, s ** 2, -sp.sin(2 * t) / 2],
                      [s ** 2, c ** 2, sp.sin(2 * t) / 2],
                      [sp.sin(2 * t), -sp.sin(2 * t), sp.cos(2 * t)]])


@lru_cache(maxsize=None)
def C_theta() -> sp.Matrix:
    """C(theta) = R^T C(0) R (Appendix B) with the derived R."""
    R = R_derived()
    return (R.T * C0_symbolic() * R).applyfunc(sp.expand)


def is_zero(expr) -> bool:
    """Exact zero test of a trigonometric polynomial: rewrite in exp(i theta) and expand."""
    return sp.expand(sp.expand(expr).rewrite(sp.exp)) == 0


def harmonics(expr) -> dict:
    """Fourier form of a trigonometric polynomial in theta: {0: a0, k: (a_k, b_k)} with
    expr = a0 + sum_k a_k cos(k theta) + b_k sin(k theta) (exact)."""
    z = sp.Symbol("z")
    e = sp.expand(sp.expand(expr).rewrite(sp.exp))
    e = sp.expand(e.replace(lambda a: isinstance(a, sp.exp),
                            lambda a: z ** sp.simplify(a.args[0] / (sp.I * theta))))
    P = sp.Poly(sp.expand(e * z ** 8), z)
    out = {0: sp.simplify(P.coeff_monomial(z ** 8))}
    for k in range(1, 5):
        ck, cmk = P.coeff_monomial(z ** (8 + k)), P.coeff_monomial(z ** (8 - k))
        a, b = sp.simplify(ck + cmk), sp.simplify(sp.I * (ck - cmk))
        if a != 0 or b != 0:
            out[k] = (a, b)
    return out


_IDX = {"C11": (0, 0), "C12": (0, 1), "C13": (0, 2), "C22": (1, 1), "C23": (1, 2), "C33": (2, 2)}


@lru_cache(maxsize=None)
def rotated_elements() -> dict:
    """The six elements of C(theta) in closed (Fourier) form, a0 + sum_k a_k cos k theta + b_k sin k theta.

    E.g. C33(theta) = mu + ((4 C33 - C11 - C22 + 2 C12)/8) cos 4theta + ((C23 - C13)/2) sin 4theta,
    mu = (C11 + C22 - 2 C12 + 4 C33)/8: only the 4theta harmonic, period pi/2.
    """
    C = C_theta()
    out = {}
    for k, (i, j) in _IDX.items():
        h = harmonics(C[i, j])
        e = h[0] + sum(h[n][0] * sp.cos(n * theta) + h[n][1] * sp.sin(n * theta) for n in h if n)
        assert is_zero(e - C[i, j])
        out[k] = e
    return out


def printed_elements() -> dict:
    """Eqs. c11_rot, c12_rot, c13_rot, c22_rot, c23_rot, c33_rot as printed (to be checked)."""
    c, s, t = sp.cos(theta), sp.sin(theta), theta
    s2, c2, s4 = sp.sin(2 * t), sp.cos(2 * t), sp.sin(4 * t)
    return {
        "C11": C11 * c ** 4 + C22 * s ** 4 + C33 * s2 ** 2 + C12 * s2 ** 2 / 2
        + 2 * C13 * s2 * c ** 2 + 2 * C23 * s2 * s ** 2,
        "C12": ((C11 + C22) / 4 - C33) * s2 ** 2 + C12 * (s ** 4 + c ** 4) + (C23 - C13) * s4 / 2,
        "C13": -C11 * s2 * c ** 2 / 2 + C22 * s2 * s ** 2 / 2 + C33 * s4 / 2 + C12 * s4 / 4
        + C13 * c ** 2 * (2 * c2 - 1) + C23 * s ** 2 * (2 * c2 + 1),
        "C22": C11 * s ** 4 + C22 * c ** 4 + C33 * s2 ** 2 + C12 * s2 ** 2 / 2
        - 2 * C13 * s2 * s ** 2 - 2 * C23 * s2 * c ** 2,
        "C23": -C11 * s2 * s ** 2 / 2 + C22 * s2 * c ** 2 / 2 - C33 * s4 / 2 - C12 * s4 / 4
        + C13 * s ** 2 * (2 * c2 + 1) + C23 * c ** 2 * (2 * c2 - 1),
        "C33": (C11 + C22 - 2 * C12) * s2 ** 2 / 4 + (C23 - C13) * s4 / 2 + C33 * c2 ** 2,
    }


def check_printed() -> dict:
    """{name: derived - printed is identically zero} for R and the six elements."""
    der = C_theta()
    pr = printed_elements()
    out = {k: is_zero(der[i, j] - pr[k]) for k, (i, j) in _IDX.items()}
    out["R"] = all(is_zero(x) for x in (R_derived() - R_printed()))
    return out


def check_invariants() -> dict:
    """{name: invariant(C(theta)) - invariant(C(0)) is identically zero}."""
    i0, it = invariants(C0_symbolic()), invariants(C_theta())
    return {k: is_zero(it[k] - i0[k]) for k in i0}


# ------------------------------------------------------------------ invariants
def invariants(C) -> dict:
    """Rotation invariants of a 2D stiffness (Voigt, engineering shear); sympy or numpy input.

    K = (C11 + C22 + 2 C12)/4 (mean bulk modulus), mu = (C11 + C22 - 2 C12 + 4 C33)/8 (the
    theta-average of C33(theta)), and the trace, Frobenius norm and determinant of the Mandel form
    M = T C T, T = diag(1, 1, sqrt 2) (a tensor rotation there is orthogonal, so these are invariant).
    The amplitude a4 of the 4 theta harmonic of C33(theta) = mu + a4 cos(4 (theta - theta_4)) is
    a4 = sqrt(((4 C33 - C11 - C22 + 2 C12)/8)^2 + ((C23 - C13)/2)^2).
    """
    sym = isinstance(C, sp.MatrixBase)
    M = sp.Matrix(C) if sym else np.asarray(C, dtype=float)
    sq2 = sp.sqrt(2) if sym else np.sqrt(2.0)
    T = sp.diag(1, 1, sq2) if sym else np.diag([1.0, 1.0, sq2])
    Mm = T * M * T if sym else T @ M @ T
    tr = Mm.trace() if sym else np.trace(Mm)
    fro = (Mm * Mm).trace() if sym else np.sum(Mm * Mm)
    det = Mm.det() if sym else np.linalg.det(Mm)
    K = (M[0, 0] + M[1, 1] + 2 * M[0, 1]) / 4
    mu = (M[0, 0] + M[1, 1] - 2 * M[0, 1] + 4 * M[2, 2]) / 8
    a4sq = ((4 * M[2, 2] - M[0, 0] - M[1, 1] + 2 * M[0, 1]) / 8) ** 2 + ((M[1, 2] - M[0, 2]) / 2) ** 2
    return {"K": K, "mu": mu, "trace_mandel": tr, "frobenius2_mandel": fro, "det_mandel": det,
            "a4_squared": a4sq}


def isotropic(K, mu) -> sp.Matrix:
    """The isotropic stiffness: C11 = C22 = K + mu, C12 = K - mu, C33 = mu, C13 = C23 = 0."""
    return sp.Matrix([[K + mu, K - mu, 0], [K - mu, K + mu, 0], [0, 0, mu]])


# ------------------------------------------------------------------ numerics
@lru_cache(maxsize=None)
def _R_numeric():
    return sp.lambdify(theta, R_derived(), "numpy")


def R_numeric(t: float) -> np.ndarray:
    return np.array(_R_numeric()(float(t)), dtype=float)


def rotate_C(C: np.ndarray, t: float) -> np.ndarray:
    """C(theta) = R^T C R numerically (closed form, derived R)."""
    R = R_numeric(t)
    return R.T @ np.asarray(C, dtype=float) @ R


def to_tensor(C: np.ndarray) -> np.ndarray:
    """Voigt (engineering shear) 3x3 -> 2x2x2x2 tensor with minor and major symmetries."""
    C = np.asarray(C, dtype=float)
    T = np.zeros((2, 2, 2, 2))
    for m, (a, b) in enumerate(VOIGT):
        for n, (c, d) in enumerate(VOIGT):
            for (p, q) in {(a, b), (b, a)}:
                for (u, v) in {(c, d), (d, c)}:
                    T[p, q, u, v] = C[m, n]
    return T


def from_tensor(T: np.ndarray) -> np.ndarray:
    return np.array([[T[a, b, c, d] for (c, d) in VOIGT] for (a, b) in VOIGT])


def rotate_tensor(C: np.ndarray, t: float) -> np.ndarray:
    """Independent route: C_lab_abcd = Q_ia Q_jb Q_kc Q_ld C_ijkl (from E_body = Q^T E_lab Q)."""
    c, s = np.cos(t), np.sin(t)
    Q = np.array([[c, s], [-s, c]])
    T = np.einsum("ai,bj,ck,dl,ijkl->abcd", Q, Q, Q, Q, to_tensor(C))
    return from_tensor(T)


def shear_modulus(C: np.ndarray, stress: np.ndarray, t) -> np.ndarray:
    """G(theta) = C33(theta) - Sigma'_yy(theta), Sigma' = Q Sigma Q^T (Sigma positive compressive)."""
    th = np.atleast_1d(np.asarray(t, dtype=float))
    out = []
    for a in th:
        c, s = np.cos(a), np.sin(a)
        Q = np.array([[c, s], [-s, c]])
        out.append(rotate_C(C, a)[2, 2] - (Q @ np.asarray(stress) @ Q.T)[1, 1])
    return np.array(out)
