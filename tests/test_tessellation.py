"""Tessellated assemblies (docs/model.md protocol 4, enumjam.tessellation): each test states its identity."""
from __future__ import annotations

import json

import numpy as np
import pytest

from enumjam import potentials as P
from enumjam import tessellation as T
from enumjam.errors import EnumjamError
from enumjam.mechanics.elastic import elastic, mechanics_cell
from enumjam.mechanics.nonaffine import falk_langer, nonaffine_linear
from enumjam.mechanics.shear import shear_modulus
from enumjam.tessellation.sweep import shear_nonaffine


@pytest.fixture(scope="module")
def packing(catalog_cell, catalog_ids):
    """The first hypostatic rattler-free N=4 flw catalog entry (id 2), re-balanced at eps_bb = 0.1
    (`with_stiffness`: walls and L0 kept, re-jammed to p_t = 1e-7); still hypostatic, stable and
    rattler-free, on the catalog's contact network."""
    from enumjam.contacts import analyze
    from enumjam.mechanics.compression import network_key, with_stiffness

    cat = catalog_cell("flw", 4, catalog_ids("flw", 4, stability="hypostatic", n_rattlers=0)[0])
    cell = with_stiffness(cat, eps_bb=0.1)
    net = analyze(cell)
    assert (cell.eps_bb, net.stability, net.n_rattlers, net.stable) == (0.1, "hypostatic", 0, True)
    assert network_key(cell)[:2] == network_key(cat)[:2]
    assert P.pressure(cell) == pytest.approx(1e-7, rel=1e-4)
    return cell


@pytest.fixture(scope="module")
def asm2(packing):
    return T.build(packing, 2)


def _translated(cell):
    c = cell.copy()
    ctr = c.center()
    c.pos = c.pos - ctr
    c.verts = c.verts - ctr
    c.clamp_vertices()
    return c


# ------------------------------------------------------------------ one cell is the cell
def test_one_cell_assembly_is_the_single_cell(packing):
    """1x1 assembly == the single cell (translated to the origin, vertices clamped): same U, F, H, G."""
    from enumjam.mechanics import compression as CP
    from enumjam.mechanics.elastic import G_theta, elastic

    a = T.build(packing, 1)
    ref = _translated(packing)
    assert a.counts()["n_vertices"] == 4 and a.counts()["n_springs"] == 4
    # same vertices in the cell's ccw order (the assembly numbers them by grid point)
    np.testing.assert_allclose(a.cell.verts[a.cell.cell_verts[0]], ref.verts[ref.cell_verts[0]], atol=1e-12)
    np.testing.assert_allclose(a.cell.pos, ref.pos, atol=1e-12)
    # DOF permutation assembly -> single cell
    vmap = np.empty(4, dtype=int)
    vmap[a.cell.cell_verts[0]] = ref.cell_verts[0]
    blocks = np.r_[np.arange(ref.n), ref.n + vmap]
    perm = np.ravel(np.c_[2 * blocks, 2 * blocks + 1])
    np.testing.assert_array_equal(a.cell.free, ref.free[perm])
    U1, F1 = P.energy_forces(a.cell)
    U0, F0 = P.energy_forces(ref)
    assert U1 == pytest.approx(U0, rel=1e-6)
    np.testing.assert_allclose(F1, F0[perm], atol=1e-12 * np.abs(F0).max() + 1e-15)
    H0 = P.hessian(ref, free_only=False)
    np.testing.assert_allclose(P.hessian(a.cell, free_only=False), H0[np.ix_(perm, perm)], atol=1e-9)
    th = T.theta_grid(8)
    G_asm = elastic(a.cell).G(th)          # the one mechanics stack, on the assembly
    G_single = G_theta(packing, th)        # ... and on the single cell
    np.testing.assert_allclose(G_asm, G_single, rtol=1e-7)
    # along the compression (protocol 4 on 1 x 1 = protocol 2): same pressures, same G, same lambda
    for rest in ("fixed", "scaled"):
        ra = CP.modulus_study(a.cell, th, [1e-7, 1e-5, 1e-3], rest=rest)
        rs = CP.modulus_study(packing, th, [1e-7, 1e-5, 1e-3], rest=rest)
        np.testing.assert_allclose(ra["pressure_fit"], rs["pressure_fit"], rtol=1e-6)
        np.testing.assert_allclose(ra["G"], rs["G"], rtol=1e-6)
        np.testing.assert_allclose(ra["lambda"], rs["lambda"], rtol=1e-4, atol=1e-6)


# ------------------------------------------------------------------ counting
def test_2x2_counts(asm2):
    """(n+1)^2 vertices, 2n(n+1) springs each once, free DOFs = 2 * disks + 2 * inner vertices."""
    c = asm2.cell
    cnt = asm2.counts()
    assert cnt["n_cells"] == 4 and cnt["n_vertices"] == 9 and cnt["n_springs"] == 12
    assert cnt["n_free_dof"] == 2 * c.n + 2 * 1
    assert len({tuple(sorted(s)) for s in c.springs.tolist()}) == 12
    # every wall of every cell is a spring, and the central vertex belongs to all four cells
    walls = {tuple(sorted((cv[i], cv[(i + 1) % 4]))) for cv in c.cell_verts.tolist() for i in range(4)}
    assert walls == {tuple(sorted(s)) for s in c.springs.tolist()}
    center = T.grid_id(1, 1, 2)
    assert sum(center in cv for cv in c.cell_verts.tolist()) == 4
    assert set(T.boundary_vertices(2, 2).tolist()) == set(range(9)) - {center}
    # every spring keeps the single cell's rest length (the jammed L0, shrunk alike by the re-jam)
    assert np.ptp(c.rest) < 1e-12 * c.rest.mean()


def test_each_spring_takes_the_rest_length_of_its_wall(packing):
    """A mixed 2 x 2 assembly of two copies of the packing whose four walls have four different rest
    lengths (1.01, 1.02, 1.03, 1.04 and 0.99 .. 0.96 times the jammed one): every spring's rest length
    is the mean of the rest lengths of the walls of the tiles that share it, the edge found from the
    assembly's own cell_verts (built without relaxing, which would rescale them alike)."""
    tiles = []
    for sign in (1, -1):
        c = packing.copy()
        cv = c.cell_verts[0]
        for i in range(4):
            k = next(k for k, (a, b) in enumerate(c.springs) if {int(a), int(b)} == {int(cv[i]), int(cv[(i + 1) % 4])})
            c.rest[k] = packing.rest[k] * (1 + sign * 0.01 * (i + 1))
        tiles.append(c)
    a = T.build(tiles, 2, 2, layout=[[0, 1], [1, 0]], relax=False, p_target=None)
    shared = {}
    for tile, cv in zip(a.layout.ravel(), a.cell.cell_verts):
        own = tiles[tile]
        for i in range(4):
            edge = frozenset((int(cv[i]), int(cv[(i + 1) % 4])))
            k = next(k for k, (x, y) in enumerate(own.springs)
                     if {int(x), int(y)} == {int(own.cell_verts[0][i]), int(own.cell_verts[0][(i + 1) % 4])})
            shared.setdefault(edge, []).append(own.rest[k])
    got = {frozenset(map(int, s)): r for s, r in zip(a.cell.springs, a.cell.rest)}
    assert got.keys() == shared.keys() and len(got) == 12
    assert sum(len(v) == 2 for v in shared.values()) == 4      # the four inner walls, shared by two tiles
    for edge, rests in shared.items():
        assert got[edge] == pytest.approx(np.mean(rests), rel=1e-15)
    assert len({round(r, 12) for r in got.values()}) > 4


def test_release_adds_free_dofs_and_rectangles(packing):
    """Released outer vertices are free; an n_rows x n_cols assembly has 2 R C + R + C springs."""
    a = T.build(packing, 2, 3, release=[0, 5], p_target=None)
    assert a.counts()["n_springs"] == 2 * 2 * 3 + 2 + 3
    assert a.counts()["n_vertices"] == 3 * 4
    assert a.counts()["n_free_dof"] == 2 * a.cell.n + 2 * (1 * 2) + 2 * 2
    v = a.released_vertices()
    assert a.cell.free[2 * a.cell.n + 2 * v].all()
    assert T.parse_release("m1,m3", 6, 6) == sorted(T.side_midpoints(6, 6)[i] for i in (0, 2))
    with pytest.raises(EnumjamError):
        T.parse_release("99", 2, 2)
    with pytest.raises(EnumjamError):
        T.parse_release("x", 2, 2)
    with pytest.raises(EnumjamError, match="single cell"):       # the single cell keeps every vertex clamped
        T.build(packing, 1, 1, release=[0])


def test_built_assembly_is_relaxed_at_the_target(asm2):
    """After building: free forces ~0 and granular pressure at 1e-7 within 1e-4; total stress reported."""
    c = asm2.cell
    _, F = P.energy_forces(c)
    assert np.abs(F[c.free]).max() < 1e-12
    rep = T.stress_report(c)
    assert abs(rep["pressure"] - 1e-7) < 1e-4 * 1e-7
    S = P.stress(c)
    assert rep["pressure_total"] == pytest.approx(0.5 * (S[0, 0] + S[1, 1]))


# ------------------------------------------------------------------ derivatives
def test_forces_and_hessian_finite_differences(asm2):
    """F = -dU/dx and H = -dF/dx on the 2x2 assembly (perturbed off equilibrium, overlaps ~1e-2)."""
    c = asm2.cell.copy()
    c.affine(np.eye(2) * 0.99, scale_rest=False)       # compress: every contact overlaps clearly
    rng = np.random.default_rng(1)
    x0 = c.x + 1e-3 * rng.standard_normal(c.ndof_total)
    _, F = P.energy_forces(c, x0)
    h = 1e-6
    idx = rng.choice(c.ndof_total, 24, replace=False)
    for i in idx:
        xp, xm = x0.copy(), x0.copy()
        xp[i] += h
        xm[i] -= h
        g = (P.energy(c, xp) - P.energy(c, xm)) / (2 * h)
        assert -g == pytest.approx(F[i], abs=1e-7 + 1e-5 * abs(F[i]))
    H = P.hessian(c, x0, free_only=False)
    for i in idx[:12]:
        xp, xm = x0.copy(), x0.copy()
        xp[i] += h
        xm[i] -= h
        col = -(P.energy_forces(c, xp)[1] - P.energy_forces(c, xm)[1]) / (2 * h)
        np.testing.assert_allclose(H[:, i], col, atol=1e-6)


# ------------------------------------------------------------------ linear response = shear
@pytest.mark.parametrize("theta", [0.0, 0.3, 1.1])
def test_linear_equals_shear_on_2x2(asm2, theta):
    """The one mechanics stack on an assembly: G(theta) by linear response equals the centred shear
    protocol's slope (inner vertex free), 1 - R^2 tiny; the non-affine measure F_xy - gamma of every
    cell in the paper's one-sided shear follows the linear-response displacement."""
    mc = mechanics_cell(asm2.cell)
    assert mc.free[2 * mc.n:].sum() == 2                      # the centre vertex relaxes
    el = elastic(mc, prepared=True)
    G_lin = el.G(theta)[0]
    fire = T.assembly_fire(mc)
    r = shear_modulus(mc, theta, n_steps=8, dgamma=5e-9, fire=fire, prepared=True)
    assert r.G == pytest.approx(G_lin, rel=1e-6)
    assert r.one_minus_r2 < 1e-10 and not r.network_changed
    one = shear_modulus(mc, theta, n_steps=8, dgamma=5e-9, fire=fire, prepared=True, centered=False)
    na = shear_nonaffine(mc, one)
    na_lin = nonaffine_linear(mc, el, theta, one.gamma[1:])
    scale = np.abs(na_lin).max()
    assert scale > 1e-9 * one.gamma.max()                      # the inner vertex moves non-affinely
    np.testing.assert_allclose(na[-1], na_lin[-1], atol=0.05 * scale + 1e-16)


def test_an_assembly_state_the_shear_steps_rearrange_is_left_out_of_the_fit(asm2, monkeypatch):
    """`modulus_sweep` with ``shear``: a state whose shear steps changed the contact network (flagged on
    the real `ShearResult` at the second pressure) is listed (during shear) and left out of the fit;
    the record's ``usable`` is the fit's mask, and `usable_pressures` reads it back."""
    import dataclasses

    from enumjam.mechanics.compression import fit_lambda, usable_pressures
    from enumjam.tessellation import sweep as SW

    real = SW.shear_modulus

    def flagged(mc, theta, **kw):
        r = real(mc, theta, **kw)
        return dataclasses.replace(r, network_changed=bool(5e-7 < P.pressure(mc) < 5e-6))

    monkeypatch.setattr(SW, "shear_modulus", flagged)
    out = SW.modulus_sweep(asm2, [1e-7, 1e-6, 1e-5], T.theta_grid(3), method="shear", n_steps=4)
    assert out["usable"] == [True, False, True] and out["n_used"] == 2
    assert [(x["index"], x["theta"]) for x in out["rearrangements"] if x["during"] == "shear"] == [
        (1, list(T.theta_grid(3)))]                              # one entry per state, its angles
    assert usable_pressures(out).tolist() == out["usable"]
    assert fit_lambda(out["pressure_fit"], out["G"], usable_pressures(out))[1].tolist() == out["lambda"]


def test_the_sparse_path_finds_the_smallest_eigenvalue_of_a_saddle():
    """`sparse_min_eig` against the dense spectrum on symmetric matrices of 300 DOFs with eigenvalues
    spread over 1e-4..1 and one of -1e-3, -1e-7 or none below zero: the smallest either way (a
    shift-invert step nearest zero alone reads 1e-4 for the first saddle and calls it stable)."""
    import scipy.sparse as sp

    from enumjam.mechanics.solve import sparse_min_eig

    rng = np.random.default_rng(3)
    m = 300
    for low in (-1e-3, -1e-7, None):
        w = np.geomspace(1e-4, 1.0, m)
        if low is not None:
            w[0] = low
        # a sparse orthogonal change of basis: 150 disjoint Givens rotations of random angle
        Q = np.eye(m)
        for a, b in rng.permutation(m).reshape(-1, 2):
            t = rng.uniform(0, np.pi)
            Q[[a, b]] = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]) @ Q[[a, b]]
        A = sp.csc_matrix(Q @ np.diag(w) @ Q.T)
        dense = np.linalg.eigvalsh(A.toarray())[0]
        assert dense == pytest.approx(w.min(), rel=1e-6, abs=1e-12)
        assert sparse_min_eig(A) == pytest.approx(dense, rel=1e-6, abs=1e-12)
    # a zero diagonal (no pivot without pivoting): the dense fallback, eigenvalues -1 and 1 in that block
    B = sp.block_diag([sp.csc_matrix([[0.0, 1.0], [1.0, 0.0]]), sp.identity(m - 2)], format="csc")
    assert sparse_min_eig(B) == pytest.approx(-1.0, rel=1e-12)


def test_sparse_and_dense_solves_agree(asm2, monkeypatch):
    """The same linear response with the sparse (splu) and the dense (reduced eigen/solve) paths."""
    from enumjam.mechanics import elastic as E
    from enumjam.mechanics import solve as S

    th = T.theta_grid(6)
    mc = mechanics_cell(asm2.cell)
    dense = elastic(mc, prepared=True)
    monkeypatch.setattr(S, "SPARSE_DOFS", 10)
    monkeypatch.setattr(E, "SPARSE_DOFS", 10)
    sparse = elastic(mc, prepared=True)
    assert (dense.solver, sparse.solver) == ("dense", "sparse")
    np.testing.assert_allclose(sparse.G(th), dense.G(th), rtol=1e-9)
    np.testing.assert_allclose(sparse.response, dense.response, atol=1e-9 * np.abs(dense.response).max())
    assert sparse.min_eig == pytest.approx(dense.min_eig, rel=1e-6)


def test_former_entry_points_are_the_mechanics_stack(asm2):
    """tessellation.linear_response / shear_protocol / nonaffine_linear delegate to enumjam.mechanics."""
    th = T.theta_grid(4)
    lr = T.linear_response(asm2.cell)
    np.testing.assert_array_equal(lr.G(th), elastic(mechanics_cell(asm2.cell), prepared=True).G(th))
    r = T.shear_protocol(asm2.cell, 0.3, n_steps=4)
    assert r["G"] == pytest.approx(lr.G(0.3)[0], rel=1e-5) and r["nonaffine"].shape == (4, 4)


def test_falk_langer_recovers_an_affine_map(packing):
    """Eq. d2min: for vertices moved by an affine map F, the fit returns F; clamped 1x1 has F_xy = gamma."""
    rng = np.random.default_rng(0)
    r0 = rng.standard_normal((4, 2))
    F = np.array([[1.01, 0.02], [-0.005, 0.99]])
    np.testing.assert_allclose(falk_langer(r0 - r0.mean(0), (r0 - r0.mean(0)) @ F.T), F, atol=1e-14)
    a = T.build(packing, 1)
    mc = mechanics_cell(a.cell)
    r = shear_modulus(mc, 0.2, n_steps=3, dgamma=1e-8, prepared=True, centered=False)
    assert np.abs(shear_nonaffine(mc, r)).max() < 1e-12


def test_mixed_layout_and_bad_input(packing):
    """A layout maps positions to packings; non-flw or mismatched input is a one-line EnumjamError."""
    from enumjam.cell import square_cell

    other = packing.copy()
    a = T.build({"A": packing, "B": other}, 2, 2, layout=[["A", "B"], ["B", "A"]], p_target=None)
    assert a.layout.tolist() == [[0, 1], [1, 0]] and a.counts()["n_cells"] == 4
    fxw = square_cell("fxw", np.array([0.5, 0.5]), np.array([[0.6, 0.6], [1.5, 1.5]]), 2.0)
    with pytest.raises(EnumjamError):
        T.build(fxw, 2)
    with pytest.raises(EnumjamError):
        T.build(packing, 2, layout=[[0]])
    with pytest.raises(EnumjamError):
        T.build(packing, 0)


def test_compression_sweep_and_cli(packing, tmp_path, capsys):
    """`enumjam tessellate --cell` JSON: counts, modulus fields, nonaffine [theta][step][cell]."""
    from enumjam.cli import main
    from enumjam.io import cell_to_dict

    f = tmp_path / "cell.json"
    f.write_text(json.dumps(cell_to_dict(packing)))
    rc = main(["tessellate", "--cell", str(f), "--size", "2", "--theta-steps", "3",
               "--pressures", "1e-7:1e-5:3", "--json", "--no-single", "--plot", str(tmp_path / "a.png")])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("theta", "pressures", "G", "G0", "lambda", "lambda_a", "lambda_dc", "theta_0", "fit_r2",
              "rearrangements", "method", "C", "nonaffine", "n_cells", "n_vertices", "n_springs", "n_free_dof"):
        assert k in d
    assert (d["n_cells"], d["n_vertices"], d["n_springs"], d["n_free_dof"]) == (4, 9, 12, 34)
    na = np.array(d["nonaffine"]["F_xy_minus_gamma"])
    assert na.shape == (3, 10, 4)
    assert np.allclose(np.array(d["pressure_measured"]), d["pressures"], rtol=1e-4)
    # C is the Voigt stiffness C(0) of `enumjam modulus`: G(0) = C_33 - Sigma_yy (prestress, total stress)
    G0 = [C[2][2] - S[1] for C, S in zip(d["C"], d["stress_total"])]
    assert np.allclose(G0, np.array(d["G"])[:, 0], rtol=1e-9)
    assert d["rest"] == "fixed" and d["pressure_kind"] == "total"
    assert (tmp_path / "a.png").exists() and (tmp_path / "a_lambda.png").exists()
    assert main(["tessellate", "--cell", str(f), "--size", "2", "--release", "42"]) == 2
    assert main(["tessellate", "--cell", str(f), "--size", "1", "--release", "0"]) == 2   # nothing to release


def test_the_single_cell_comparison_uses_the_assemblys_stiffnesses(packing, tmp_path, capsys):
    """A 1 x 1 assembly is the single cell, so `enumjam tessellate --size 1 --eps-pb 2` must report, as its
    single-cell lambda at the assembly's eps_bb, its own lambda: the comparison cell gets the wall
    stiffness given on the command line, not the packing's (eps_pb = 1), which gives another lambda."""
    from enumjam.cli import main
    from enumjam.io import cell_to_dict

    f = tmp_path / "cell.json"
    f.write_text(json.dumps(cell_to_dict(packing)))
    assert main(["tessellate", "--cell", str(f), "--size", "1", "--theta-steps", "3", "--eps-pb", "2",
                 "--pressures", "1e-7:1e-5:3", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["eps_pb"] == 2.0 and packing.eps_pb == 1.0
    (single,) = d["single_cell"].values()
    np.testing.assert_allclose(single[f"{d['eps_bb']:g}"], d["lambda"], rtol=1e-7)
    own = T.single_cell_sweep(packing, d["pressures"], d["theta"], eps_bb=d["eps_bb"])
    assert np.abs(np.subtract(own["lambda"], d["lambda"])).max() > 1e-3 * np.abs(d["lambda"]).max()
