"""analytic/: sympy derivations checked against the printed equations and against enumjam's numerics.

Every test states the identity it checks; expected values come from an independent route (geometry vs
numerically jammed cells, closed form vs finite differences, Voigt rotation vs tensor rotation, ...).
"""
from __future__ import annotations

import glob
import os

import numpy as np
import pytest
import sympy as sp
from enumjam.analytic import maxwell
from enumjam.analytic import mixed_derivatives as MD
from enumjam.analytic import quartic as Q
from enumjam.analytic import stiffness as S
from enumjam.analytic import two_disk as T

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# 10 (theta, gamma) pairs with |gamma| <= 0.05
PAIRS = [(0.0, 0.0), (0.0, 0.05), (0.0, -0.05), (0.3, 0.02), (0.5, -0.03), (np.pi / 4, 0.04),
         (np.pi / 4, -0.01), (1.0, 0.05), (1.3, -0.05), (2.2, 0.03)]


# ------------------------------------------------------------------ two_disk: printed equations
def test_two_disk_geometry_matches_printed_side_lengths_and_angle():
    """a, b and the cos 2alpha numerator derived from S Q v_i equal Eqs. length_a, length_b, alpha."""
    g, pr = T.geometry(), T.printed_equations()
    assert S.is_zero(g["a2"] - pr["a"] ** 2)
    assert S.is_zero(g["b2"] - pr["b"] ** 2)
    assert S.is_zero(g["dot"] - pr["cos2alpha_numerator"])
    assert g["area"] == 1                      # rotation and simple shear keep the unit area


def test_two_disk_quadratic_matches_printed_ABC_and_y2_is_a_misprint():
    """The contact condition gives the printed A, B, C, but only with y2 = b sin 2alpha - r."""
    q, pr = T.quadratic(), T.printed_equations()
    for k in "ABC":
        assert sp.simplify(q[k] - pr[k]) == 0
    assert sp.simplify(q["c2"][0] - pr["x2"]) == 0
    a, b, al = q["symbols"]
    diff = sp.simplify(q["c2"][1] - pr["y2"])
    assert diff != 0 and sp.simplify(diff - T.r * (sp.cot(al) - 1)) == 0
    # the printed y2 would give a different quadratic (not the printed one)
    c1 = sp.Matrix([pr["x1"], pr["y1"]])
    c2_printed = sp.Matrix([pr["x2"], pr["y2"]])
    wrong = sp.Poly(sp.expand((c2_printed - c1).dot(c2_printed - c1) - 4 * T.r ** 2), T.r)
    assert sp.simplify(wrong.coeff_monomial(T.r ** 2) - pr["A"]) != 0


def test_rotated_vertex_misprint():
    """Clockwise rotation maps (1, 0) to (cos, -sin); the printed (cos, sin) is a misprint."""
    V = T.vertices(T.theta, 0)
    pr = T.printed_equations()["V1_rotated"]
    assert sp.simplify(V[1] - sp.Matrix([sp.cos(T.theta), -sp.sin(T.theta)])) == sp.zeros(2, 1)
    assert sp.simplify(V[1] - pr) != sp.zeros(2, 1)
    # and agrees with enumjam's Cell.rotate convention
    from enumjam.mechanics.elastic import rotation
    th = 0.7
    assert np.allclose(np.array(T.rotation_clockwise(th), dtype=float), rotation(th), atol=1e-15)


def test_phi_J_square_and_input_types():
    """phi_J(theta, 0) = 2 pi (1 - 1/sqrt 2)^2 for every theta; floats, arrays and symbols accepted."""
    sq = 2 * np.pi * (1 - 1 / np.sqrt(2)) ** 2
    th = np.linspace(0, np.pi, 7)
    assert np.allclose(T.phi_J(th, 0.0), sq, rtol=0, atol=1e-15)
    assert T.phi_J(th, 0.01 * np.ones(7)).shape == (7,)
    x = sp.Symbol("x")
    e = T.phi_J(x, sp.Rational(1, 50))
    assert isinstance(e, sp.Expr) and e.free_symbols == {x}
    assert abs(float(e.subs(x, 0.4)) - float(T.phi_J(0.4, 0.02))) < 1e-14


def test_closed_form_gamma_derivatives_against_finite_differences():
    """phi_J'(theta, 0) and phi_J''(theta, 0) in closed form equal central differences of phi_J."""
    c0, c1, c2 = T.gamma_derivatives_at_zero()
    assert sp.simplify(c0 - 2 * sp.pi * (1 - 1 / sp.sqrt(2)) ** 2) == 0
    th = np.linspace(0, np.pi, 9)
    h = 1e-3

    def f(g):
        return T.phi_J(th, g)

    d1 = (f(h) - f(-h)) / (2 * h)
    d2 = (f(h) - 2 * f(0.0) + f(-h)) / h ** 2
    # Richardson with 2h removes the O(h^2) error
    d1b = (f(2 * h) - f(-2 * h)) / (4 * h)
    d2b = (f(2 * h) - 2 * f(0.0) + f(-2 * h)) / (4 * h ** 2)
    assert np.allclose((4 * d1 - d1b) / 3, T.dphi_dgamma0(th), atol=1e-10)
    assert np.allclose((4 * d2 - d2b) / 3, T.d2phi_dgamma2_0(th), atol=1e-6)
    # the paper: concave downward at theta = 0, upward at pi/4
    assert T.d2phi_dgamma2_0(0.0) < 0 < T.d2phi_dgamma2_0(np.pi / 4)


def test_phi_J_equals_enumjam_jammed_cell_refined():
    """phi_J from the symbols equals enumjam's jammed N=2 fxw cell refined to p -> 0, to 1e-10."""
    pytest.importorskip("enumjam.refine")
    for th, g in PAIRS:
        num = T.enumjam_phi_J(th, g, method="refine")
        assert abs(num - float(T.phi_J(th, g))) < 1e-10, (th, g, num)


def test_phi_J_equals_enumjam_linear_extrapolation():
    """Independent of enumjam.refine: phi(p) = phi_J + c p extrapolated from p = 1e-9, 2e-9."""
    for th, g in PAIRS[1:4]:
        num = T.enumjam_phi_J(th, g, method="extrapolate", p_target=1e-9)
        assert abs(num - float(T.phi_J(th, g))) < 1e-10


# ------------------------------------------------------------------ maxwell
def test_maxwell_components_sum_to_n_dof():
    """Particles + vertices - wall constraints - rigid modes + size = the N_d used by enumjam."""
    for bc in ("pbc", "fxw", "flw"):
        full = maxwell.n_dof_from_components(bc)
        for n in range(1, 9):
            assert int(full.subs(maxwell.Np, n)) == maxwell.n_dof(bc, n)
    assert maxwell.n_dof_from_components("fxw") == 2 * maxwell.Np + 1
    assert maxwell.n_dof_from_components("flw") == 2 * maxwell.Np + 2
    assert maxwell.n_dof_from_components("pbc") == 2 * maxwell.Np - 1


def test_maxwell_reproduces_catalog():
    """Every catalog entry's N_d equals the Maxwell count at N' = N - N_r."""
    files = sorted(glob.glob(os.path.join(ROOT, "catalog", "*", "N*.json")))
    if not files:
        pytest.skip("no catalog files under catalog/ yet")
    from enumjam.catalog import load
    n_entries = 0
    for f in files:
        cat = load(f)
        bc = cat["bc"]
        for e in cat["packings"]:
            n = len(e["radii"])
            assert maxwell.n_dof(bc, n - e["n_rattlers"]) == e["n_dof"]
            assert int(maxwell.n_dof_from_components(bc).subs(maxwell.Np, n - e["n_rattlers"])) == e["n_dof"]
            assert maxwell.stability(bc, n - e["n_rattlers"], e["n_contacts"]) == e["stability"]
            n_entries += 1
    assert n_entries > 0


# ------------------------------------------------------------------ stiffness
def test_rotation_matrix_and_six_printed_elements():
    """R derived from E_body = Q^T E_lab Q equals Eq. rc_matrix; all six printed elements agree."""
    res = S.check_printed()
    assert all(res.values()), res


def test_invariants_and_isotropy():
    """K, mu and the Mandel trace/norm/det are rotation invariant; an isotropic C does not rotate."""
    assert all(S.check_invariants().values())
    K, mu = sp.symbols("K mu")
    Ci = S.isotropic(K, mu)
    R = S.R_derived()
    assert all(S.is_zero(x) for x in (R.T * Ci * R - Ci))
    # the theta-average of C33(theta) is mu
    c33 = S.rotated_elements()["C33"]
    avg = sp.integrate(c33, (S.theta, 0, 2 * sp.pi)) / (2 * sp.pi)
    assert sp.simplify(avg - S.invariants(S.C0_symbolic())["mu"]) == 0


def test_rotation_numeric_random_symmetric():
    """Closed-form R^T C R equals the 4th-order tensor rotation of a random symmetric C at 8 angles."""
    rng = np.random.default_rng(5)
    A = rng.normal(size=(3, 3))
    C = A + A.T
    for th in np.linspace(0, np.pi, 8, endpoint=False) + 0.1:
        assert np.allclose(S.rotate_C(C, th), S.rotate_tensor(C, th), atol=1e-13)
        inv0, inv1 = S.invariants(C), S.invariants(S.rotate_C(C, th))
        for k in inv0:
            assert abs(inv0[k] - inv1[k]) < 1e-12 * max(1.0, abs(inv0[k]))


@pytest.fixture(scope="module")
def fxw4(catalog_cell, catalog_ids):
    """A rattler-free fxw N=4 catalog packing compressed to p = 1e-4 (protocol 2), where the prestress
    term of G(theta) is 4e-4 of max |C| (4e-7 at the catalog's p = 1e-7)."""
    from enumjam.protocols import compress_to
    res = compress_to(catalog_cell("fxw", 4, catalog_ids("fxw", 4, n_rattlers=0)[0]), 1e-4)
    assert res.ok
    return res.cell


def test_rotation_against_enumjam_linear_response(fxw4):
    """C(theta) of the cell rotated by Cell.rotate(theta) (enumjam.mechanics.elastic) equals
    R^T C(0) R at 8 angles; G(theta) = C33(theta) - Sigma'_yy(theta) equals the linear-response G."""
    el = pytest.importorskip("enumjam.mechanics.elastic", reason="mechanics module not available")
    e0 = el.elastic(fxw4)
    scale = np.abs(e0.C).max()
    for th in np.linspace(0, np.pi, 8, endpoint=False) + 0.05:
        c = fxw4.copy()
        c.rotate(th)
        et = el.elastic(c)
        assert np.abs(et.C - S.rotate_C(e0.C, th)).max() < 1e-9 * scale
        G = S.shear_modulus(e0.C, e0.stress, th)[0]
        assert abs(G - et.G(0.0)[0]) < 1e-9 * scale
        assert abs(G - e0.G(th)[0]) < 1e-9 * scale


# ------------------------------------------------------------------ mixed derivatives
def test_G_formula_derivation_is_an_identity():
    """Eq. G_phi_gamma follows from Sigma = U_gamma/A and p = (phi/A) U_phi (sympy, U undefined)."""
    d = MD.derive()
    assert d["residual"] == 0


@pytest.mark.parametrize("theta", [0.0, np.pi / 4])
def test_G_formula_equals_direct_G(theta):
    """The three-term formula from enumjam finite differences equals the direct G (virial dSigma/dgamma
    and the linear response) of the N=2 fxw cell at three pressures, to 1e-6 relative."""
    for p in (3e-4, 1e-3, 1e-2):
        cell = MD.two_disk_state(theta, p)
        r = MD.evaluate(cell, theta)
        assert abs(r.G_formula / r.G_stress - 1) < 1e-6, (theta, p, r)
        if np.isfinite(r.G_linear):
            assert abs(r.G_formula / r.G_linear - 1) < 1e-6
        # at theta = pi/4 (d phi_J/d gamma = 0) term 3 vanishes and term 2 carries G
        if theta > 0:
            assert abs(r.terms["term3"]) < 1e-9 * abs(r.G_formula)
            assert abs(r.terms["term2"] / r.G_formula - 1) < 1e-2


@pytest.fixture(scope="module")
def lam_grid():
    el = pytest.importorskip("enumjam.mechanics.elastic", reason="mechanics module not available")
    th = np.linspace(0, np.pi, 181)
    G, ps = [], []
    for p in (1e-6, 1e-5):
        c = MD.two_disk_state(0.0, p)
        ps.append(MD.measure(c)["p"])
        G.append(el.elastic(c).G(th))
    return th, (G[1] - G[0]) / (ps[1] - ps[0])


def test_sign_of_lambda_vs_concavity(lam_grid):
    """lambda = dG/dp > 0 where phi_J(gamma) is concave downward (and < 0 where concave upward),
    away from the four sign changes, which lie within 0.02 pi of each other (lambda is
    -phi_J''/phi_J plus a correction ~cos^2 2theta from the p-dependence of terms 1 and 3)."""
    th, lam = lam_grid
    d2 = T.d2phi_dgamma2_0(th)
    clear = np.abs(d2) > 0.2 * np.abs(d2).max()
    assert np.all(np.sign(lam[clear]) == -np.sign(d2[clear]))
    zl = th[np.flatnonzero(np.diff(np.sign(lam)))]
    zd = th[np.flatnonzero(np.diff(np.sign(d2)))]
    assert len(zl) == len(zd) == 4
    assert np.abs(zl - zd).max() < 0.02 * np.pi
    # the paper's two angles: lambda(0) > 0 (concave down), lambda(pi/4) < 0 (concave up)
    assert lam[0] > 0 > lam[45]
    # where d phi_J/d gamma = 0 the slope is the term-2 value -phi_J''/phi_J
    phiJ = float(T.phi_J(0.0, 0.0))
    assert abs(lam[45] / (-T.d2phi_dgamma2_0(np.pi / 4) / phiJ) - 1) < 1e-3


# ------------------------------------------------------------------ quartic
def test_quartic_model_closed_forms():
    """r_max from the contact equations; stationary at sin(alpha*) = 1/golden ratio; U_rel = K xi^2/2."""
    j = Q.jamming_angle()
    assert sp.simplify(j["u"] - (sp.sqrt(5) - 1) / 2) == 0
    assert abs(float(j["r"]) - float(j["u"]) ** 2.5) < 1e-15
    assert abs(float(j["phi_J"]) - np.pi * float(j["u"]) ** 3.5) < 1e-15
    assert float(j["r_second"]) < 0            # a maximum of r_max: the quartic mode is stable


def test_quartic_model_against_enumjam_and_taylor():
    """Exact Delta U of the model equals enumjam's relaxed rhombus energy; the 2nd-4th order Taylor
    series has an O(delta^5) error; delta_c = sqrt(12 k2/k4) ~ p^(1/2), k2 ~ p, k4 -> const."""
    r0 = float(Q.jamming_angle()["r"])
    dcs, ps, k2s, k4s = [], [], [], []
    for xi in (1e-5, 1e-4):
        m = Q.Model(r0 * (1 + xi))
        k = m.coefficients()
        d = np.geomspace(1e-3, 1e-1, 5)
        exact = m.dU(d)
        num = Q.enumjam_dU(m, d)
        assert np.allclose(num, exact, rtol=1e-7, atol=0)
        err = np.abs(Q.taylor_dU(k, d[:2]) - exact[:2])
        assert err[1] / err[0] == pytest.approx(10 ** 2.5, rel=0.2)   # (delta ratio)^5, ratio sqrt(10)
        dcs.append(m.delta_c())
        ps.append(m.pressure())
        k2s.append(k[1])
        k4s.append(k[3])
        assert abs(m.delta_c() / Q.leading_delta_c(ps[-1]) - 1) < 1e-3
        assert abs(k[2]) * dcs[-1] < 1e-2 * k[1] * 3       # the cubic term is small at delta_c
    slope = np.log(dcs[1] / dcs[0]) / np.log(ps[1] / ps[0])
    assert slope == pytest.approx(0.5, abs=1e-3)
    assert k2s[1] / k2s[0] == pytest.approx(ps[1] / ps[0], rel=1e-3)
    assert k4s[1] / k4s[0] == pytest.approx(1.0, rel=1e-3)


def test_flw_two_disk_packing_is_the_model():
    """enumjam's N=2 flw packing is hypostatic (N_c = 5 < N_d = 6) with one soft mode, and its phi_J
    equals the model's pi u^(7/2); Delta U along the soft mode goes from slope 2 to slope 4."""
    pytest.importorskip("enumjam.refine")
    from enumjam import potentials as P
    from enumjam import refine
    from enumjam.contacts import analyze, complement, rigid_modes
    from enumjam.protocols import jam
    res = jam("flw", 2, ratio=1.0, seed=0, p_target=1e-6)
    cell = res.cell
    net = analyze(cell)
    assert net.n_contacts == 5 and net.n_dof == 6 and net.stability == "hypostatic"
    assert abs(refine.phi_j_float(cell, p_target=1e-6) - float(Q.jamming_angle()["phi_J"])) < 1e-10
    from enumjam.mechanics.elastic import newton_polish
    newton_polish(cell, 8)
    keep = cell.free.copy()
    H = P.hessian(cell)
    B = complement(rigid_modes(cell, keep), len(H))
    w, v = np.linalg.eigh(B.T @ H @ B)
    assert w[0] < 1e-4 * w[1]                   # one soft mode, eigenvalue ~ p
    u = B @ v[:, 0]
    x0 = cell.x.copy()
    U0 = P.energy(cell, x0)
    d = np.geomspace(1e-4, 3e-1, 40)
    dU = np.array([P.energy(cell, x0 + dd * u) - U0 for dd in d])
    k = np.gradient(np.log(dU), np.log(d))
    assert abs(k[0] - 2) < 0.05 and k.max() > 3.7
    assert dU[0] == pytest.approx(0.5 * w[0] * d[0] ** 2, rel=2e-2)
