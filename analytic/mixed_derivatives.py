"""The shear modulus from mixed strain derivatives of U, phi and p (paper Appendix C, Eq. G_phi_gamma).

Variables.  The state of a cell with clamped walls is fixed by the shear strain gamma (at the
rotation theta) and the packing fraction phi; U(gamma, phi) is the energy after relaxing the disks.
Shear leaves the area A unchanged.  Along a derivative "at fixed phi" only gamma moves; along one
"at fixed p" phi moves with gamma so that the (granular virial) pressure stays constant.

Definitions used (docs/model.md): Sigma = -Sigma_xy = (1/A) (dU/dgamma)_phi and G = (dSigma/dgamma)_phi.
The pressure follows from scale invariance: the linear-spring energies depend on lengths only through
r/sigma and d/R, so U depends on the cell size only through phi.  Dilating the cell by (1 + eps)
at fixed disks gives phi -> phi (1 + eps)^-2, A -> A (1 + eps)^2 and
p = -(1/2A) dU/d eps = (phi / A) (dU/dphi)_gamma.

Derivation (`derive`, checked by sympy with U an undefined function): the slope of the constant-p line
is g = (dphi/dgamma)_p = -p_gamma / p_phi; (dU/dgamma)_p = U_gamma + U_phi g, so
A Sigma = (dU/dgamma)_p - (A p / phi) g; differentiating at fixed phi (A fixed):

    G = (1/A) [d (dU/dgamma)_p / dgamma]_phi - (p/phi) [d (dphi/dgamma)_p / dgamma]_phi
        - (1/phi) (dp/dgamma)_phi (dphi/dgamma)_p                              (Eq. G_phi_gamma)

which is the printed equation (no misprint).  As p -> 0 the constant-p line is the jamming line,
(dphi/dgamma)_p -> dphi_J/dgamma, so the second term is -(p/phi_J) phi_J'' + O(p^2): the slope
lambda = dG/dp is dominated by -phi_J''/phi_J, positive where phi_J(gamma) is concave downward.

Numerics (`evaluate`): U, p and Sigma of the N = 2 fxw cell on a 3 x 3 stencil in (gamma, phi) (phi
changed through the disk radii at fixed walls), each point relaxed by FIRE then Newton with the
contact network fixed (`enumjam.mechanics.elastic.relax`); central differences give the partials.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

gamma, phi, A, lam = sp.symbols("gamma phi A lambda", positive=True)


def derive() -> dict:
    """Symbolic derivation of Eq. G_phi_gamma; returns the terms and the residual (which is 0)."""
    U = sp.Function("U")(gamma, phi)
    # pressure from scale invariance: dilate the cell by lam at fixed disks
    eps = sp.Symbol("epsilon")
    Ud = sp.Function("U")(gamma, phi / (1 + eps) ** 2)
    p_def = sp.simplify((-sp.diff(Ud, eps) / (2 * A)).subs(eps, 0).doit())
    p = phi / A * sp.diff(U, phi)
    assert sp.simplify(p_def - p) == 0
    Sigma = sp.diff(U, gamma) / A
    G = sp.diff(Sigma, gamma)
    g = -sp.diff(p, gamma) / sp.diff(p, phi)              # (dphi/dgamma)_p
    dU_p = sp.diff(U, gamma) + sp.diff(U, phi) * g        # (dU/dgamma)_p
    t1 = sp.diff(dU_p, gamma) / A
    t2 = -(p / phi) * sp.diff(g, gamma)
    t3 = -(1 / phi) * sp.diff(p, gamma) * g
    residual = sp.simplify(G - (t1 + t2 + t3))
    return {"U": U, "p": p, "Sigma": Sigma, "G": G, "dphi_dgamma_p": g, "dU_dgamma_p": dU_p,
            "term1": t1, "term2": t2, "term3": t3, "residual": residual}


def terms_from_partials(d: dict) -> dict:
    """The three terms of Eq. G_phi_gamma from partial derivatives of U(gamma, phi), p(gamma, phi).

    ``d`` holds A, phi, p, U_g, U_gg, U_f, U_gf, p_g, p_gg, p_f, p_gf (f = phi).  With
    g = -p_g/p_f and g_gamma = -(p_gg p_f - p_g p_gf)/p_f^2:
    term1 = (U_gg + U_gf g + U_f g_gamma)/A, term2 = -(p/phi) g_gamma, term3 = -(1/phi) p_g g.
    """
    g = -d["p_g"] / d["p_f"]
    g_g = -(d["p_gg"] * d["p_f"] - d["p_g"] * d["p_gf"]) / d["p_f"] ** 2
    t1 = (d["U_gg"] + d["U_gf"] * g + d["U_f"] * g_g) / d["A"]
    t2 = -(d["p"] / d["phi"]) * g_g
    t3 = -(1.0 / d["phi"]) * d["p_g"] * g
    return {"term1": t1, "term2": t2, "term3": t3, "G": t1 + t2 + t3, "dphi_dgamma_p": g,
            "d2phi_dgamma2_p": g_g}


# ------------------------------------------------------------------ numerics with enumjam
def _relax(cell):
    from enumjam.fire import FireParams
    from enumjam.mechanics.elastic import relax
    return relax(cell, FireParams(ftol=1e-14), newton=8)


def measure(cell) -> dict:
    """U, granular pressure, shear stress Sigma = -Sigma_xy, area and phi of a relaxed cell."""
    from enumjam import potentials as P
    S = P.stress(cell)
    return {"U": P.energy(cell), "p": P.pressure(cell), "Sigma": -S[0, 1], "A": cell.area(),
            "phi": cell.phi()}


def perturbed(cell, dgamma: float, dphi_rel: float) -> dict:
    """Shear by dgamma (x += dgamma y, walls and disks) and scale phi by (1 + dphi_rel) through the
    radii at fixed walls; relax the disks; return `measure`."""
    c = cell.copy()
    if dgamma:
        c.shear(dgamma)
    if dphi_rel:
        c.radii = c.radii * np.sqrt(1.0 + dphi_rel)
    fmax = _relax(c)
    out = measure(c)
    out["fmax"] = fmax
    return out


@dataclass
class MixedResult:
    theta: float
    p: float
    phi: float
    A: float
    partials: dict
    terms: dict
    G_formula: float
    G_energy: float        # (1/A) d2U/dgamma2 along the relaxed path (central difference)
    G_stress: float        # d Sigma / d gamma (virial stress, central difference)
    G_linear: float        # enumjam.mechanics.elastic linear response (nan if unavailable)
    h: float
    k: float


def evaluate(cell, theta: float = 0.0, h: float | None = None, k: float | None = None,
             richardson: bool = True) -> MixedResult:
    """Eq. G_phi_gamma for a relaxed, clamped cell at its current orientation (already rotated by theta).

    h: shear step (default 0.2 p), k: relative phi step (default 0.2 p); with overlaps ~ p the
    contact network is unchanged on the stencil (checked by the Newton polish).  Central differences
    with steps s and 2s are combined by Richardson extrapolation, D = (4 D(s) - D(2s))/3 (error
    O(s^4)): float64 roundoff in U (~1e-16 x overlap) then dominates, so p >~ 1e-4 is needed for 1e-6.
    """
    base = measure(cell)
    p0 = base["p"]
    h = 0.2 * p0 if h is None else h
    k = 0.2 * p0 if k is None else k
    pts = {(0, 0)}
    for m in ((1, 2) if richardson else (1,)):
        for a in (-m, m):
            pts |= {(a, 0), (0, a)}
            for b in (-m, m):
                pts.add((a, b))
    vals = {ij: (perturbed(cell, ij[0] * h, ij[1] * k) if ij != (0, 0) else dict(base)) for ij in pts}
    dphi = base["phi"] * k

    def rich(f):
        return (4.0 * f(1) - f(2)) / 3.0 if richardson else f(1)

    def dg(q):
        return rich(lambda m: (vals[m, 0][q] - vals[-m, 0][q]) / (2 * m * h))

    def dgg(q):
        return rich(lambda m: (vals[m, 0][q] - 2 * vals[0, 0][q] + vals[-m, 0][q]) / (m * h) ** 2)

    def df(q):
        return rich(lambda m: (vals[0, m][q] - vals[0, -m][q]) / (2 * m * dphi))

    def dgf(q):
        return rich(lambda m: (vals[m, m][q] - vals[m, -m][q] - vals[-m, m][q] + vals[-m, -m][q])
                    / (4 * m * m * h * dphi))

    d = {"A": base["A"], "phi": base["phi"], "p": p0,
         "U_g": dg("U"), "U_gg": dgg("U"), "U_f": df("U"), "U_gf": dgf("U"),
         "p_g": dg("p"), "p_gg": dgg("p"), "p_f": df("p"), "p_gf": dgf("p")}
    terms = terms_from_partials(d)
    G_energy = d["U_gg"] / d["A"]
    G_stress = dg("Sigma")
    try:
        from enumjam.mechanics.elastic import elastic
        G_lin = float(elastic(cell).G(0.0)[0])
    except ImportError:
        G_lin = float("nan")
    return MixedResult(theta, p0, base["phi"], base["A"], d, terms, float(terms["G"]), float(G_energy),
                       float(G_stress), G_lin, h, k)


def two_disk_state(theta: float, p_target: float):
    """The N = 2 monodisperse fxw cell rotated clockwise by theta, jammed by enumjam to p_target
    (walls clamped, `enumjam.protocols.jam_cell`) and relaxed to force balance (FIRE + Newton)."""
    from .two_disk import enumjam_cell
    cell = enumjam_cell(theta, 0.0, p_target)
    _relax(cell)
    return cell
