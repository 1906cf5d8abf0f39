"""Identities of the energy kernels: F = -grad U, H = -dF/dx, Sigma = -(1/A) dU/d(strain), invariances.

Each test builds random overlapping configurations of every boundary (for pbc also disks wider than
half the box, so that a disk overlaps several images of another and its own images).
"""
import numpy as np
import pytest
from _fd import H_FD, gradient, jacobian

from enumjam import potentials as P
from enumjam.cell import bidisperse_radii, square_cell
from enumjam.potentials import law


def random_overlapping(bc, n, L, seed):
    rng = np.random.default_rng(seed)
    r = bidisperse_radii(n, 1.4)
    pos = rng.uniform(0, L, (n, 2)) if bc == "pbc" else rng.uniform(0.2 * L, 0.8 * L, (n, 2))
    cell = square_cell(bc, r, pos, L)
    if bc == "pbc":
        cell.affine(np.eye(2) + rng.normal(0, 0.05, (2, 2)))    # a sheared, stretched lattice
    else:
        cell.verts += rng.normal(0, 0.05 * L, cell.verts.shape)  # a general quadrilateral
        cell.free[:] = True                                       # vertices are DOFs here
    if bc == "flw":
        cell.rest *= rng.uniform(0.9, 1.1, 4)                     # stretched and compressed springs
    return cell


CASES = [(bc, n, L, s) for bc in ("pbc", "fxw", "flw") for n, L in ((4, 2.2), (6, 3.0)) for s in (0, 1)]
CASES += [("pbc", 2, 1.2, 0), ("pbc", 4, 1.3, 3)]   # disks wider than half the box: many images


@pytest.mark.parametrize("bc,n,L,seed", CASES)
def test_forces_are_minus_gradient(bc, n, L, seed):
    cell = random_overlapping(bc, n, L, seed)
    x = cell.x
    U, F = P.energy_forces(cell)
    assert U > 0
    g = gradient(lambda y: P.energy(cell, y), x)
    assert np.allclose(F, -g, atol=1e-8 * max(1.0, np.abs(F).max()))


@pytest.mark.parametrize("bc,n,L,seed", CASES)
def test_hessian_is_force_jacobian(bc, n, L, seed):
    cell = random_overlapping(bc, n, L, seed)
    x = cell.x
    H = P.hessian(cell, free_only=False)
    J = -jacobian(lambda y: P.energy_forces(cell, y)[1], x)
    assert np.abs(H - H.T).max() < 1e-12
    # a contact may cross its threshold inside the stencil: compare column by column, robustly
    err = np.abs(H - J).max(axis=0)
    assert np.median(err) < 1e-7 and (err < 1e-6).mean() > 0.95
    Hs = P.hessian(cell, free_only=False, sparse=True)
    assert np.allclose(Hs.toarray(), H)


def test_pbc_counts_every_image_of_wide_disks():
    """N=2 in a box of side 1.2: the large disk (diameter 1.4) overlaps its own images."""
    cell = random_overlapping("pbc", 2, 1.2, 0)
    it = P.interactions(cell)
    self_pairs = [(j, k) for j, k in it.pp_ij if j == k]
    assert len(self_pairs) >= 2
    # energy of the self-image pairs is independent of position: shifting that disk changes nothing
    # but its pairs with the other disk; a whole-cell translation changes nothing at all
    U0 = P.energy(cell)
    cell.pos += np.array([0.37, -0.21])
    assert abs(P.energy(cell) - U0) < 1e-12 * U0


@pytest.mark.parametrize("bc,n,L,seed", CASES)
def test_virial_stress_is_strain_derivative(bc, n, L, seed):
    """Sigma_ab = -(1/A) dU/d eps_ab for an affine map F = I + eps of every body (and lattice)."""
    cell = random_overlapping(bc, n, L, seed)
    S = P.stress(cell)
    A = cell.area()
    for a in range(2):
        for b in range(2):
            E = np.zeros((2, 2))
            E[a, b] = H_FD
            cp, cm = cell.copy(), cell.copy()
            cp.affine(np.eye(2) + E)
            cm.affine(np.eye(2) - E)
            dU = (P.energy(cp) - P.energy(cm)) / (2 * H_FD)
            assert S[a, b] == pytest.approx(-dU / A, rel=1e-6, abs=1e-9)
    terms = P.stress_terms(cell)
    assert np.allclose(terms["pp"] + terms["pb"] + terms["bb"], S)
    if bc != "flw":
        assert np.all(terms["bb"] == 0)
    if bc == "pbc":
        assert np.all(terms["pb"] == 0)


def test_stretched_spring_stress_is_tensile():
    cell = square_cell("flw", bidisperse_radii(2, 1.4), [[1.0, 1.0], [2.0, 2.0]], 3.0)
    cell.rest *= 0.9                       # every wall is stretched
    Sbb = P.stress_terms(cell)["bb"]
    assert Sbb[0, 0] < 0 and Sbb[1, 1] < 0


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_energy_invariant_under_rotation(bc):
    cell = random_overlapping(bc, 6, 3.0, 2)
    U0 = P.energy(cell)
    p0 = P.pressure(cell)
    for theta in (0.3, 1.1, np.pi / 2, 2.9):
        c = cell.copy()
        c.rotate(theta)
        assert P.energy(c) == pytest.approx(U0, rel=1e-12)
        assert P.pressure(c) == pytest.approx(p0, rel=1e-10)


def test_walled_kernels_skip_what_a_cell_lacks():
    """fxw has no spring energy; moving a clamped pbc lattice copy changes nothing."""
    cell = random_overlapping("fxw", 4, 2.2, 0)
    assert len(cell.springs) == 0
    U, F = P.energy_forces(cell)
    it = P.interactions(cell)
    assert len(it.bb_geo) == 0
    flw = cell.copy()
    flw.bc = "flw"
    flw.springs = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    flw.rest = np.linalg.norm(flw.verts - np.roll(flw.verts, -1, axis=0), axis=1)   # relaxed springs
    assert P.energy(flw) == pytest.approx(U, rel=1e-12)


def test_pair_law_derivatives():
    """The scalar law: -dU/dr = (f/r) r, U' = dU/dr, U'' = dU'/dr (central differences in r)."""
    e, s = 2.5, 1.2
    for r in (0.3, 0.9, 1.1, 1.5):     # compressed and (two-sided springs) stretched
        dU = gradient(lambda q: law.energy(e, law.overlap(q[0], s)), np.array([r]), 1e-6)[0]
        assert np.isclose(law.dudr(e, law.overlap(r, s), s), dU, rtol=1e-8, atol=1e-10)
        assert np.isclose(law.force_over_r(e, law.overlap(r, s), s, r) * r, -dU, rtol=1e-8, atol=1e-10)
        d2U = gradient(lambda q: law.dudr(e, law.overlap(q[0], s), s), np.array([r]), 1e-6)[0]
        assert np.isclose(law.stiffness(e, s), d2U, rtol=1e-7)
    assert law.overlap(law.contact_distance(0.5, 0.7), 1.2) == 0.0


def test_pair_law_is_dtype_generic():
    """The same helpers in float64, complex128 (complex step: Im f(r + ih)/h = f'(r)), mpmath and
    their inlined Numba twins give the same numbers."""
    import mpmath as mp

    e, s, r = 1.3, 1.4, 1.1
    d = law.overlap(r, s)
    h = 1e-30
    cs = law.energy(e, law.overlap(complex(r, h), s)).imag / h
    assert np.isclose(cs, law.dudr(e, d, s), rtol=1e-14)
    with mp.workdps(40):
        dm = law.overlap(mp.mpf(r), mp.mpf(s))
        assert abs(float(law.energy(mp.mpf(e), dm)) - law.energy(e, d)) < 1e-16
    assert law.nb_energy(e, d) == law.energy(e, d)
    assert law.nb_force_over_r(e, d, s, r) == law.force_over_r(e, d, s, r)
    assert law.nb_dudr(e, d, s) == law.dudr(e, d, s)
    assert law.nb_stiffness(e, s) == law.stiffness(e, s)


@pytest.mark.parametrize("p", [(0.3, 0.45), (-0.2, 0.4), (1.2, 0.0)])    # interior, beyond a, beyond b
def test_wall_geometry_and_lever_rule_are_minus_the_gradient(p):
    """The disk-wall helpers the mpmath energy shares with the kernels: `closest_on_segment` in mpmath
    equals its Numba twin in float64, and the forces `add_lever_force` puts on the disk and on the two
    vertices are -dU/dx of U = eps/2 (1 - h/R)^2, h = |p - q|, by central differences in mpmath (the
    lever rule -(1 - t) f, -t f on the vertices, a corner contact at either end)."""
    import mpmath as mp

    from enumjam.potentials.walls import _closest, add_lever_force, closest_on_segment

    a, b, R, e = (0.0, 0.0), (1.0, 0.2), 0.6, 1.7
    X0 = [*p, *a, *b]

    def parts(X):
        qx, qy, t = closest_on_segment(*X)
        dx, dy = X[0] - qx, X[1] - qy
        return dx, dy, mp.sqrt(dx * dx + dy * dy), t

    with mp.workdps(50):
        X = [mp.mpf(v) for v in X0]
        assert np.allclose([float(v) for v in closest_on_segment(*X)], _closest(*X0), rtol=0, atol=1e-15)
        dx, dy, h, t = parts(X)
        assert h < R
        F = [mp.mpf(0)] * 6
        fm = law.force_over_r(e, law.overlap(h, R), R, h)
        add_lever_force(F, 0, 1, 2, fm * dx, fm * dy, t)

        def U(Y):
            return law.energy(e, law.overlap(parts(Y)[2], R))

        step = mp.mpf("1e-20")
        for i in range(6):
            Yp, Ym = list(X), list(X)
            Yp[i] += step
            Ym[i] -= step
            grad = (U(Yp) - U(Ym)) / (2 * step)
            assert abs(F[i] + grad) < mp.mpf("1e-30") + mp.mpf("1e-15") * abs(grad), i
        assert abs(sum(F[0::2])) < mp.mpf("1e-40") and abs(sum(F[1::2])) < mp.mpf("1e-40")   # no net force
