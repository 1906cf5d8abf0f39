"""Mechanics of cells (enumjam.mechanics): every test checks an identity between two independent
computations (linear response against quasistatic shear or finite differences, the rotated C(0)
against the direct G(theta), mpmath against float64, eigenvalues against Delta U), a symmetry, or
a count the paper states (N_d - N_c quartic modes)."""
import json
from pathlib import Path

import numpy as np
import pytest
from _catalog import entry_ids

from enumjam import potentials as P
from enumjam.cli import main
from enumjam.contacts import analyze
from enumjam.errors import EnumjamError
from enumjam.io import cell_to_dict
from enumjam.mechanics import compression as CP
from enumjam.mechanics import elastic as E
from enumjam.mechanics import modes as MD
from enumjam.mechanics.shear import linear_fit, shear_modulus

# the rattler-free packing of each kind the tests need, as a query on the committed catalog
# (tests/_catalog.py; first match: pbc 4 -> id 0, fxw 4 -> 1, flw 4 -> 2, flw4hyper 4 -> flw id 1,
# flw 2 -> 0, pbc 2 -> 0); the fixture re-derives stability and rattlers from the cell itself
KINDS = {("pbc", 4): "hyperstatic", ("fxw", 4): "isostatic", ("flw", 4): "hypostatic",
         ("flw4hyper", 4): "hyperstatic", ("flw", 2): "hypostatic", ("pbc", 2): "hyperstatic"}


@pytest.fixture(scope="module")
def cells(catalog_cell, catalog_ids):
    out = {}
    for (name, n), stability in KINDS.items():
        bc = name[:3]
        cell = catalog_cell(bc, n, catalog_ids(bc, n, stability=stability, n_rattlers=0)[0])
        net = analyze(cell)
        assert (net.stability, net.n_rattlers, net.stable) == (stability, 0, True), (name, n)
        out[(name, n)] = cell
    return out


@pytest.fixture(scope="module")
def series(cells):
    """Each N=4 boundary compressed to three pressures (protocol 2)."""
    return {bc: CP.compress_series(cells[(bc, 4)], [1e-7, 1e-5, 1e-3]) for bc in ("pbc", "fxw", "flw")}


# every rattler-free N=4 entry of each boundary's catalog (pbc: all 3 of the paper)
ALL_N4 = [(bc, pid) for bc in ("pbc", "fxw", "flw") for pid in entry_ids(bc, 4, n_rattlers=0)]


# ------------------------------------------------------------------ linear response vs shear
@pytest.mark.parametrize("bc,pid", ALL_N4)
def test_linear_and_shear_agree(catalog_cell, bc, pid):
    """G_c(theta) from the Hessian equals the quasistatic-shear slope to 1e-6 (of the cell's G scale)."""
    thetas = [0.0, 0.37, 1.1]
    for s in CP.compress_series(catalog_cell(bc, 4, pid), [1e-7, 1e-5, 1e-3]):
        assert not s.rearranged
        mc = E.mechanics_cell(s.cell)
        E.relax(mc)
        el = E.elastic(mc, prepared=True)
        scale = np.abs(el.G(np.linspace(0, np.pi / 2, 16, endpoint=False))).max()
        for th in thetas:
            sh = shear_modulus(mc, th, prepared=True)
            assert sh.max_force < 1e-14
            assert not sh.network_changed
            if abs(sh.G) > 1e-2 * scale:          # 1 - R^2 is noise/slope: meaningless where G ~ 0
                assert sh.one_minus_r2 < 1e-8
            assert abs(sh.G - el.G(th)[0]) < 1e-6 * scale, (bc, s.target, th, sh.G, el.G(th))


def test_newton_polish_reaches_float64_floor(cells):
    """From a FIRE minimum (max |F| ~1e-14) Newton reaches the float64 floor.  The catalog cell is
    at the floor already: its free DOFs are displaced by 1e-9 (far below the ~1e-7 overlaps) and
    relaxed by FIRE again to make the FIRE-level state."""
    from enumjam.fire import minimize
    mc = E.mechanics_cell(cells[("fxw", 4)])
    x = mc.x
    x[mc.free] += 1e-9 * np.random.default_rng(0).standard_normal(int(mc.free.sum()))
    mc.set_x(x)
    assert minimize(mc)[3]
    _, F0 = P.energy_forces(mc)
    f = E.newton_polish(mc)
    assert f < 1e-15 < np.abs(F0[mc.free]).max()


# ------------------------------------------------------------------ C(0), rotation, prestress
@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_rotated_C_plus_prestress_is_G(series, bc):
    """G(theta) = [R^T C(0) R]_33 - Sigma'_yy(theta) (paper App. B + prestress) to 1e-10."""
    st = series[bc][-1]                      # p = 1e-3: the prestress term is not negligible
    el = E.elastic(st.cell)
    th = np.linspace(0.0, np.pi, 13)
    G = el.G(th)
    scale = np.abs(G).max()
    assert np.abs(el.G_from_C(th) - G).max() < 1e-10 * scale
    # the paper's closed form of C33(theta) is the same rotation
    assert np.allclose([E.rotate_C(el.C, t)[2, 2] for t in th], E.C33_closed_form(el.C, th), atol=1e-13 * scale)
    # and without the prestress the rotation rule misses by Sigma'_yy, which is ~p here
    miss = np.abs(np.array([E.rotate_C(el.C, t)[2, 2] for t in th]) - G)
    assert np.allclose(miss, np.abs(E.rotated_stress_yy(el.stress, th)), rtol=1e-8, atol=1e-12 * scale)
    assert miss.max() > 1e-5
    assert el.asym < 1e-12               # rotation invariance: C^E has the minor symmetry


@pytest.mark.parametrize("bc", ["pbc", "fxw"])
def test_modulus_tensor_is_relaxed_second_derivative(series, bc):
    """D_ij = d2W/d eps_i d eps_j with W = U after relaxation at the deformed boundary (finite differences)."""
    mc = E.mechanics_cell(series[bc][-1].cell)
    E.relax(mc)
    el = E.elastic(mc, prepared=True)
    h = 1e-5

    def W(eps):
        c = mc.copy()
        c.affine(np.eye(2) + eps)
        E.relax(c)
        return P.energy(c)

    M = E.UNIT_GRADIENTS
    W0 = P.energy(mc)
    D = np.zeros((4, 4))
    for i in range(4):
        D[i, i] = (W(h * M[i]) - 2 * W0 + W(-h * M[i])) / h ** 2
        for j in range(i):
            D[i, j] = D[j, i] = (W(h * (M[i] + M[j])) - W(h * (M[i] - M[j])) - W(h * (M[j] - M[i]))
                                 + W(-h * (M[i] + M[j]))) / (4 * h ** 2)
    assert np.abs(D - el.D).max() < 1e-6 * np.abs(el.D).max()
    # first derivative: dW/d eps = S = -A Sigma (the virial stress)
    g = np.array([(W(h * M[i]) - W(-h * M[i])) / (2 * h) for i in range(4)])
    assert np.abs(g - el.S.ravel()).max() < 1e-6 * np.abs(el.S).max()


def test_physical_rotation_and_reflection(series):
    """Rotating the cell by pi/2 shifts G(theta) by pi/2; reflecting x -> -x maps G(theta) to G(-theta)."""
    cell = series["fxw"][-1].cell
    th = np.linspace(0, np.pi, 9)
    G = E.elastic(cell).G(th)
    rot = cell.copy()
    rot.rotate(-np.pi / 2)                       # counter-clockwise by pi/2
    assert np.allclose(E.elastic(rot).G(th - np.pi / 2), G, rtol=1e-9, atol=1e-12)
    ref = cell.copy()
    ref.affine(np.diag([-1.0, 1.0]))
    ref.verts = ref.verts[::-1].copy()           # keep the vertices counter-clockwise
    assert np.allclose(E.elastic(ref).G(-th), G, rtol=1e-9, atol=1e-12)


# ------------------------------------------------------------------ compression and lambda
def test_compression_reaches_targets_and_tracks_network(series, cells):
    for states in series.values():
        for s in states:
            assert abs(s.pressure - s.target) < 2e-4 * s.target
            assert s.max_force < 1e-14
    # a network change is seen: open one contact by pulling a disk away
    c = cells[("fxw", 4)].copy()
    k0 = CP.network_key(c)
    c.pos[0] += 0.05 * (c.pos[0] - c.pos.mean(axis=0))
    assert CP.network_key(c) != k0


def test_lambda_fits_recover_known_parameters():
    th = CP.theta_grid(32)
    lam = 0.7 * np.sin(4 * (th - 0.3)) - 0.2
    la, th0, dc, r2 = CP.fit_sinusoid(th, lam)
    assert np.allclose([la, th0, dc, r2], [0.7, 0.3, -0.2, 1.0])
    p = CP.pressure_grid(1e-7, 1e-2, 6)
    G = np.outer(np.ones_like(p), 1 + th) + np.outer(p, lam)
    G0, lm, q = CP.fit_lambda(p, G)
    assert np.allclose(G0, 1 + th) and np.allclose(lm, lam) and np.all(q < 1e-20)
    with pytest.raises(EnumjamError):
        CP.fit_lambda(p, G, use=[True] + [False] * 5)


def test_lambda_period_pi_part_is_the_deviatoric_prestress(cells):
    """lambda(theta) holds 1, cos 4t, sin 4t (from C) plus cos 2t, sin 2t, whose coefficients are
    d/dp of (Sxx - Syy)/2 and Sxy: two computations of the same numbers."""
    rec = CP.modulus_study(cells[("flw", 4)], CP.theta_grid(8), [1e-7, 1e-5, 1e-4])
    f, s = rec["lambda_fourier"], rec["lambda_period_pi_from_stress"]
    scale = max(abs(v) for v in f.values())
    assert abs(f["cos2"] - s["cos2"]) < 1e-6 * scale and abs(f["sin2"] - s["sin2"]) < 1e-6 * scale
    G = np.array(rec["G"])
    assert np.allclose(G[0], rec["G0"], rtol=1e-4)
    # G linear in p at low pressure: the fit residual is tiny on the scale of G (p: the pressure the
    # record names, the total one for flw under the default fixed rest lengths)
    assert rec["pressure_kind"] == "total"
    pr = np.array(rec["pressure_" + rec["pressure_kind"]])
    fit = np.array(rec["G0"])[None, :] + pr[:, None] * np.array(rec["lambda"])[None, :]
    assert np.abs(G - fit).max() < 1e-7 * np.abs(G).max()
    for key in ("theta", "pressures", "G", "G0", "lambda", "lambda_a", "lambda_dc", "theta_0", "fit_r2",
                "rearrangements", "method", "C"):
        assert key in rec


# ------------------------------------------------------------------ modes
@pytest.mark.parametrize("name,n", [("flw", 2), ("flw", 4), ("flw4hyper", 4), ("fxw", 4), ("pbc", 4)])
def test_quartic_modes_count_is_Nd_minus_Nc(cells, name, n):
    rec = MD.quartic_analysis(cells[(name, n)], deltas=np.geomspace(1e-10, 1e-2, 25), scan_all=True, dps=40)
    assert rec["n_quartic"] == max(rec["n_dof"] - rec["n_contacts"], 0)
    assert rec["n_zero"] == {"pbc": 2, "fxw": 0, "flw": 3}[name[:3]]
    assert np.all(np.abs(rec["zero_eigenvalues"]) < 1e-12)
    if rec["stability"] == "hypostatic":
        assert rec["n_quartic"] >= 1
    for q in rec["quartic_modes"]:
        assert abs(q["exponent_small"] - 2.0) < 0.01
        assert q["exponent_large"] > 3.7
        assert 1e-5 < q["delta_c"] < 1e-2
    for s in rec["scanned"]:
        # quadratic regime: Delta U / delta^2 -> lambda / 2 (eigenvalue vs mpmath energy)
        assert abs(s["dU"][0] / rec["deltas"][0] ** 2 / (0.5 * s["eigenvalue"]) - 1) < 1e-5


@pytest.mark.parametrize("name", ["pbc", "flw4hyper"])
def test_scan_below_the_working_precision_fits_only_resolved_amplitudes(cells, name):
    """Amplitudes from 1e-30 at 20 digits: below ~1e-10 Delta U is rounding noise (or exactly 0); the
    scan marks those unresolved and fits the rest, where Delta U / delta^2 is lambda / 2 (the float64
    eigenvalue against the mpmath energy) and the small-delta exponent is 2 for every mode."""
    deltas = np.geomspace(1e-30, 1e-2, 29)
    rec = MD.quartic_analysis(cells[(name, 4)], deltas=deltas, scan_all=True, dps=20)
    assert rec["scanned"]
    for s in rec["scanned"]:
        ok, dU = np.array(s["resolved"]), np.array(s["dU"])
        assert not ok[deltas < 1e-17].any() and ok[deltas >= 1e-6].all()
        quad = ok & (deltas <= 1e-8)       # below the contact overlaps (~p = 1e-7): the quadratic regime
        assert quad.sum() >= 2
        assert np.allclose(dU[quad] / deltas[quad] ** 2, 0.5 * s["eigenvalue"], rtol=1e-4)
        assert abs(s["exponent_small"] - 2.0) < 1e-3
        assert np.all(np.isnan(np.array(s["alpha"], dtype=float)[~ok]))


def test_mpmath_energy_matches_float64(cells):
    m = MD.vibrational_modes(cells[("flw", 4)])
    Em = MD.MpEnergy(m.cell, dps=30)
    x = m.cell.x
    for delta in (1e-3, 1e-2):
        xd = x + delta * m.vectors[:, 0]
        # float64 overlaps ~1e-7 carry ~1e-9 relative error
        assert abs(float(Em.energy(Em.to_mp(xd))) - P.energy(m.cell, xd)) < 1e-8 * P.energy(m.cell, xd)
    _, F = Em.energy(Em.to_mp(x), grad=True)
    assert np.allclose([float(f) for f in F], P.energy_forces(m.cell)[1], atol=1e-15)
    _, fres = MD.mp_polish(Em, m)
    assert fres < 1e-25   # dps 30


# ------------------------------------------------------------------ CLI
@pytest.fixture(scope="module")
def cell_file(cells, tmp_path_factory):
    p = tmp_path_factory.mktemp("cells") / "flw4.json"
    p.write_text(json.dumps(cell_to_dict(cells[("flw", 4)])))
    return p


def test_cli_modulus_and_modes_json(cell_file, capsys, tmp_path):
    png = tmp_path / "g.png"
    assert main(["modulus", "--cell", str(cell_file), "--theta-steps", "4", "--pressures", "1e-7:1e-5:3",
                 "--json", "--plot", str(png)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert len(rec["G"]) == 3 and len(rec["G"][0]) == 4 and rec["method"] == "linear"
    assert np.allclose(rec["theta"], np.arange(4) * np.pi / 8) and png.stat().st_size > 0
    assert main(["modes", "--cell", str(cell_file), "--json", "--delta-range", "1e-9:1e-2:15"]) == 0
    m = json.loads(capsys.readouterr().out)
    assert m["n_quartic"] == m["expected_quartic"] == 1 and m["n_zero"] == 3


@pytest.mark.parametrize("argv,msg", [
    (["modulus"], "give --catalog"),
    (["modes", "--catalog", "x.json"], "needs --id"),
    (["modulus", "--cell", "nope.json"], "not found"),
    (["modulus", "--cell", "CELL", "--pressures", "1e-7:abc"], "--pressures"),
    (["modulus", "--cell", "CELL", "--theta-steps", "0"], "theta-steps"),
])
def test_cli_errors_are_one_line(cell_file, capsys, argv, msg):
    argv = [str(cell_file) if a == "CELL" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and "\n" not in err


def test_analyze_catalog_writes_companion(cells, tmp_path):
    from enumjam.commands.analyze import analyze_catalog, catalog_key, companion_path
    cat = {"bc": "fxw", "n": 4, "packings": [{"id": 0, "n_rattlers": 0}, {"id": 1, "n_rattlers": 1}]}
    doc = analyze_catalog(cat, CP.theta_grid(4), [1e-7, 1e-6], lambda c, i: cells[("fxw", 4)].copy())
    assert [p["id"] for p in doc["packings"]] == [0] and doc["skipped"][0]["id"] == 1
    assert doc["packings"][0]["n_quartic"] == 0 and len(doc["packings"][0]["lambda"]) == 4
    # the default companion lies in the user's cache, outside the repository, one per reading and catalog
    root = Path(__file__).resolve().parents[1]
    for rest in ("fixed", "scaled"):
        path = companion_path(cat, rest).resolve()
        assert root not in path.parents and path.name == f"N4.{rest}.{catalog_key(cat)}.mechanics.json"
    assert catalog_key(dict(cat, eps_pb=2.0)) != catalog_key(cat)
    committed = root / "catalog" / "fxw" / "N4.json"
    assert companion_path(committed) == companion_path(json.loads(committed.read_text())) != companion_path(cat)


def test_an_interrupted_analysis_resumes_from_its_finished_packings(tmp_path, monkeypatch, capsys):
    """`enumjam analyze` keeps each packing's record as it is computed: interrupted (Ctrl-C, here raised
    at the third packing) it exits 130 with the first two kept in the partial file and no companion
    written; run again it computes only the rest and writes the companion an uninterrupted run writes
    (timings aside); a record cut by a kill -9 at the end of the file is computed again."""
    from enumjam.commands import analyze as AN

    cat = Path(__file__).resolve().parents[1] / "catalog" / "fxw" / "N4.json"
    args = ["--theta-steps", "4", "--pressures", "1e-7:1e-5:2"]
    whole = tmp_path / "whole.json"
    assert main(["analyze", "--catalog", str(cat), "--out", str(whole)] + args) == 0
    real, calls = AN._analyze_one, []

    def interrupted(*a, **kw):
        calls.append(a[1]["id"])
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*a, **kw)

    out = tmp_path / "resumed.json"
    monkeypatch.setattr(AN, "_analyze_one", interrupted)
    assert main(["analyze", "--catalog", str(cat), "--out", str(out)] + args) == 130
    assert not out.exists()
    (part,) = tmp_path.glob("resumed.json.*.partial.jsonl")
    assert len(part.read_text().splitlines()) == 2
    with open(part, "a") as fh:                     # what a kill -9 in the middle of a write leaves
        fh.write('{"kind": "packing", "id": 3, "G0": [0.1')
    calls.clear()
    monkeypatch.setattr(AN, "_analyze_one", lambda *a, **kw: calls.append(a[1]["id"]) or real(*a, **kw))
    # interrupted again after one more packing: the cut line was removed, so the new lines stay readable
    monkeypatch.setattr(AN, "_analyze_one", lambda *a, **kw: (calls.append(a[1]["id"]) or real(*a, **kw))
                        if len(calls) < 1 else (_ for _ in ()).throw(KeyboardInterrupt))
    assert main(["analyze", "--catalog", str(cat), "--out", str(out)] + args) == 130
    assert len(part.read_text().splitlines()) == 3
    monkeypatch.setattr(AN, "_analyze_one", lambda *a, **kw: calls.append(a[1]["id"]) or real(*a, **kw))
    assert main(["analyze", "--catalog", str(cat), "--out", str(out)] + args) == 0
    n = len(json.loads(cat.read_text())["packings"])
    assert len(calls) == n - 2 and not part.exists()

    def strip(doc):
        for p in doc["packings"]:
            p.pop("seconds")
        return {k: v for k, v in doc.items() if k != "catalog"}

    assert strip(json.loads(out.read_text())) == strip(json.loads(whole.read_text()))


def test_analyze_replaces_only_its_own_companion(tmp_path, capsys):
    """`--out` on an existing file: a companion of the same catalog is replaced by the rerun; a catalog
    file, another catalog's companion and a stray file are refused in one line (exit 2), unchanged."""
    root = Path(__file__).resolve().parents[1] / "catalog"
    args = ["--theta-steps", "4", "--pressures", "1e-7:1e-5:2"]
    own = tmp_path / "own.json"
    assert main(["analyze", "--catalog", str(root / "fxw" / "N4.json"), "--out", str(own)] + args) == 0
    assert main(["analyze", "--catalog", str(root / "fxw" / "N4.json"), "--out", str(own)] + args) == 0
    other = tmp_path / "other.json"
    assert main(["analyze", "--catalog", str(root / "fxw" / "N2.json"), "--out", str(other)] + args) == 0
    stray = tmp_path / "notes.txt"
    stray.write_text("my notes")
    victim = tmp_path / "N4.json"
    victim.write_bytes((root / "fxw" / "N4.json").read_bytes())
    scaled = tmp_path / "scaled.json"                 # the same catalog under the other reading
    assert main(["analyze", "--catalog", str(root / "fxw" / "N4.json"), "--out", str(scaled), "--rest",
                 "scaled"] + args) == 0
    bad = tmp_path / "bad.json"                       # a catalog whose entries are not valid cells
    doc = json.loads(victim.read_text())
    doc["eps_pb"] = -1.0
    bad.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["analyze", "--catalog", str(bad), "--out", str(tmp_path / "x.json")] + args) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not list(tmp_path.glob("x.json*"))
    bare = tmp_path / "bare.json"                     # a mechanics document that names no boundary or N
    bare.write_text(json.dumps({"format": "enumjam-mechanics-1", "packings": [], "note": "keep me"}))
    for target in (victim, other, stray, scaled, bare):
        before = target.read_bytes()
        assert main(["analyze", "--catalog", str(root / "fxw" / "N4.json"), "--out", str(target)] + args) == 2
        err = capsys.readouterr().err.strip()
        assert "not a mechanics companion of this catalog" in err and "\n" not in err
        assert target.read_bytes() == before


def test_stiffness_change_keeps_the_packing(cells):
    c = cells[("fxw", 4)]
    for eps_pb in (0.5, 2.0):
        s = CP.with_stiffness(c, eps_pb=eps_pb)
        assert s.eps_pb == eps_pb
        assert abs(P.pressure(s) - 1e-7) < 1e-4 * 1e-7 * 1.01
        assert CP.network_key(s)[:2] == CP.network_key(c)[:2]


def test_linear_fit_quality():
    x = np.arange(5.0)
    a, b, q = linear_fit(x, 2 + 3 * x)
    assert np.allclose([a, b], [2, 3]) and q < 1e-25


def test_saddle_states_are_flagged_and_left_out_of_fits(catalog_cell, catalog_ids):
    """An isostatic N=4 pbc packing compressed to p = 1e-2 relaxes onto a saddle of U (same contact
    network, a negative Hessian eigenvalue): it must be reported as unstable, not fitted."""
    from enumjam.mechanics.compression import compress_series, fit_lambda, modulus_study, usable_pressures

    c = catalog_cell("pbc", 4, catalog_ids("pbc", 4, stability="isostatic", n_rattlers=0)[0])
    states = compress_series(c, [1e-7, 1e-3, 1e-2])
    assert [s.rearranged for s in states] == [False, False, False]
    assert states[0].stable and states[0].min_eig > 0
    assert not states[-1].stable and states[-1].min_eig < 0
    out = modulus_study(c, [0.0, 0.4], [1e-7, 1e-3, 1e-2])
    assert out["n_used"] == 2 and [u["pressure"] for u in out["unstable"]] == [1e-2]
    # the mask read back from the record is the one its fit used: the same lambda, bit for bit
    use = usable_pressures(out)
    assert use.tolist() == [True, True, False]
    assert fit_lambda(out["pressure_fit"], out["G"], use)[1].tolist() == out["lambda"]


def test_shear_states_get_their_hessian_test_where_the_compression_left_it(catalog_cell, catalog_ids, monkeypatch):
    """Above SPARSE_DOFS (made 0 here) `compress_series` leaves the Hessian test to the modulus step;
    with ``shear`` that step has no Hessian of its own, so `G_map` takes the smallest eigenvalue from
    `elastic`: every state then carries the same min_eig as the linear-response path gives it (a saddle
    among them would be left out of the fit instead of passing as stable)."""
    c = catalog_cell("pbc", 4, catalog_ids("pbc", 4, stability="isostatic", n_rattlers=0)[0])
    monkeypatch.setattr(CP, "SPARSE_DOFS", 0)
    sheared = CP.compress_series(c, [1e-7, 1e-3, 1e-2])
    assert all(np.isnan(s.min_eig) for s in sheared)
    CP.G_map(sheared, [0.0, 0.4], "shear")
    linear = CP.compress_series(c, [1e-7, 1e-3, 1e-2])
    CP.G_map(linear, [0.0, 0.4], "linear")
    assert [s.min_eig for s in sheared] == pytest.approx([s.min_eig for s in linear], rel=1e-9)
    assert [s.stable for s in sheared] == [s.stable for s in linear] == [True, True, False]


def test_the_shear_protocol_sees_a_contact_change_at_any_step(catalog_cell, catalog_ids, monkeypatch):
    """A contact that opens at one shear step and closes again by the last is a network change of the
    protocol: `shear_modulus` compares the contact signature after every step, not at the end only
    (here the signature is made to differ at the second of six one-sided steps only)."""
    from enumjam.mechanics import shear as SH

    c = E.mechanics_cell(catalog_cell("pbc", 4, catalog_ids("pbc", 4, stability="isostatic", n_rattlers=0)[0]))
    E.relax(c)
    assert not SH.shear_modulus(c, 0.3, prepared=True, n_steps=6, centered=False).network_changed
    real, calls = SH._signature, []

    def blinking(cell, x, it=None):
        calls.append(1)
        sig = real(cell, x, it)
        return sig + (("opened",),) if len(calls) == 3 else sig     # call 1: gamma = 0; 2, 3: steps 1, 2

    monkeypatch.setattr(SH, "_signature", blinking)
    assert SH.shear_modulus(c, 0.3, prepared=True, n_steps=6, centered=False).network_changed


def test_a_state_the_shear_steps_rearrange_is_left_out_of_the_fit(catalog_cell, catalog_ids, monkeypatch):
    """With ``shear`` a G measured across a contact change is not a modulus of the onset network: the
    state whose shear steps changed the network (here those at p = 1e-6, flagged on the real
    `ShearResult`) is reported under ``rearrangements`` (during shear, with its angles) and left out
    of the fit, and the record's ``usable`` is the mask the fit used."""
    import dataclasses

    from enumjam import potentials as P
    from enumjam.mechanics import compression as CPM
    from enumjam.mechanics.compression import fit_lambda, modulus_study, usable_pressures

    c = catalog_cell("pbc", 4, catalog_ids("pbc", 4, stability="isostatic", n_rattlers=0)[0])
    real = CPM.shear_modulus

    def flagged(mc, theta, **kw):
        r = real(mc, theta, **kw)
        return dataclasses.replace(r, network_changed=bool(5e-7 < P.pressure(mc) < 5e-6))

    monkeypatch.setattr(CPM, "shear_modulus", flagged)
    thetas = [0.0, 0.4, 0.9]
    states = CPM.compress_series(c, [1e-7, 1e-6, 1e-5])
    out = modulus_study(c, thetas, [1e-7, 1e-6, 1e-5], method="shear", states=states)
    assert out["usable"] == [True, False, True] and out["n_used"] == 2
    assert [(x["index"], x["during"], x["theta"]) for x in out["rearrangements"]] == [(1, "shear", thetas)]
    # the same series mapped again: the verdict is that map's, not accumulated
    again = modulus_study(c, thetas, [1e-7, 1e-6, 1e-5], method="shear", states=states)
    assert again["rearrangements"] == out["rearrangements"]
    assert modulus_study(c, thetas, [1e-7, 1e-6, 1e-5], states=states)["usable"] == [True, True, True]
    assert usable_pressures(out).tolist() == out["usable"]
    assert fit_lambda(out["pressure_fit"], out["G"], usable_pressures(out))[1].tolist() == out["lambda"]


def test_paper_spring_convention_is_the_literal_printed_stress(cells):
    """G_paper - G = -2 sum_stretched g_s must equal the finite-difference derivative of the printed
    paper spring stress minus that of the signed one, under affine simple shear of a clamped flw cell."""
    from enumjam import potentials as P
    from enumjam.mechanics.conventions import (
        paper_G,
        spring_shear_moduli,
        spring_terms_paper_literal,
        stretched,
    )

    cell = cells[("flw", 4)].copy()
    cell.clamp_vertices()
    assert stretched(cell).any()                          # disks push the walls out at jamming
    thetas = np.array([0.0, 0.3, 0.9])
    g = spring_shear_moduli(cell, thetas)
    # the springs are stretched by only ~1e-7 at p = 1e-7: the stencil must not flip any of them
    # (the printed convention is discontinuous at the rest length)
    h = 1e-9
    for t, th in enumerate(thetas):
        def shear_stresses(gam, th=th):
            c = cell.copy()
            c.rotate(th)
            c.shear(gam)
            return -spring_terms_paper_literal(c)[0, 1], -P.stress_terms(c)["bb"][0, 1]
        (pp, sp), (pm, sm) = shear_stresses(h), shear_stresses(-h)
        d_paper, d_signed = (pp - pm) / (2 * h), (sp - sm) / (2 * h)
        assert d_signed == pytest.approx(g[:, t].sum(), rel=1e-5, abs=1e-8)
        G = np.array([1.0])
        assert paper_G(cell, [th], G)[0] - 1.0 == pytest.approx(d_paper - d_signed, rel=1e-5, abs=1e-8)


def test_a_failed_top_compression_keeps_the_family_below_it(cells, monkeypatch):
    """Protocol 2 failing at the highest pressure must not discard the packing: the series stops there,
    says so, and lambda is fitted over the pressures reached."""
    from enumjam import protocols
    from enumjam.mechanics.compression import modulus_study

    real = protocols.compress_to

    def failing(cell, p_target, **kw):
        res = real(cell, p_target, **kw)
        if p_target > 5e-3:
            res.status = 1
        return res

    monkeypatch.setattr(protocols, "compress_to", failing)
    out = modulus_study(cells[("fxw", 4)], [0.0, 0.5], [1e-7, 1e-5, 1e-3, 1e-2])
    assert out["compression_failed"] == {"pressure": 1e-2, "status": 1}
    assert out["pressures"] == [1e-7, 1e-5, 1e-3] and out["n_used"] == 3 and out["lambda"] is not None


# ------------------------------------------------------------------ rest lengths above onset
@pytest.fixture(scope="module")
def rest_series(cells):
    """One flw packing at eps_bb = 1 and re-jammed at eps_bb = 100, compressed under both readings."""
    out = {}
    for eps in (1.0, 100.0):
        c = cells[("flw", 4)] if eps == 1.0 else CP.with_stiffness(cells[("flw", 4)], eps_bb=eps)
        out[eps] = (c, {r: CP.compress_series(c, [1e-7, 1e-4, 1e-2], rest=r) for r in CP.RESTS})
    return out


@pytest.mark.parametrize("eps", [1.0, 100.0])
def test_fixed_rest_moves_no_disk_and_changes_only_the_spring_stress(rest_series, eps):
    """Vertices clamped, no spring touches a free DOF: `fixed` puts the disks exactly where `scaled`
    does; only the spring stress differs (compressed further under `fixed`); `scaled` shrinks L0 by
    the linear scale of the compression sqrt(A / A0), `fixed` keeps the onset L0."""
    c, ser = rest_series[eps]
    A0 = ser["scaled"][0].cell.area()
    for fx, sc in zip(ser["fixed"], ser["scaled"]):
        assert np.array_equal(fx.cell.pos, sc.cell.pos) and np.array_equal(fx.cell.verts, sc.cell.verts)
        tf, ts = P.stress_terms(fx.cell), P.stress_terms(sc.cell)
        assert np.array_equal(tf["pp"], ts["pp"]) and np.array_equal(tf["pb"], ts["pb"])
        assert fx.pressure == sc.pressure
        np.testing.assert_array_equal(fx.cell.rest, c.rest)
        np.testing.assert_allclose(sc.cell.rest, c.rest * np.sqrt(sc.cell.area() / A0), rtol=1e-12)
    top_f, top_s = ser["fixed"][-1], ser["scaled"][-1]
    assert top_f.pressure_total - top_f.pressure > 10 * abs(top_s.pressure_total - top_s.pressure)


def test_stress_is_the_strain_derivative_with_fixed_rest(rest_series):
    """Sigma_ab = -(1/A) dU/d eps_ab (central differences of affine strains, L0 held) on the top state
    of the stiff cell under `fixed`, where the springs carry most of the stress."""
    st = rest_series[100.0][1]["fixed"][-1]
    c = st.cell
    Sig = P.stress(c)
    A, h = c.area(), 1e-7
    for a in range(2):
        for b in range(2):
            dU = []
            for sgn in (1, -1):
                d = c.copy()
                F = np.eye(2)
                F[a, b] += sgn * h
                d.affine(F, scale_rest=False)
                dU.append(P.energy(d))
            fd = -(dU[0] - dU[1]) / (2 * h) / A
            assert fd == pytest.approx(Sig[a, b], abs=1e-6 * np.abs(Sig).max())
    assert abs(P.stress_terms(c)["bb"]).max() > 10 * abs(P.stress_terms(c)["pp"]).max()


@pytest.mark.parametrize("bc,rest,kind", [("flw", "fixed", "total"), ("flw", "scaled", "granular"),
                                          ("fxw", "fixed", "granular")])
def test_lambda_is_fitted_against_the_pressure_the_record_names(cells, bc, rest, kind):
    """lambda = the least-squares slope of G against rec['pressure_' + pressure_kind] (numpy polyfit);
    for flw under `fixed` the total pressure, which differs from the granular one; fxw has no springs,
    so its total pressure is the granular one."""
    th = CP.theta_grid(4)
    rec = CP.modulus_study(cells[(bc, 4)], th, [1e-7, 1e-5, 1e-3], rest=rest)
    assert rec["pressure_kind"] == kind and rec["rest"] == rest
    p = np.array(rec["pressure_" + kind])
    np.testing.assert_array_equal(rec["pressure_fit"], p)
    G = np.array(rec["G"])
    slopes = [np.polyfit(p, G[:, j], 1)[0] for j in range(len(th))]
    np.testing.assert_allclose(rec["lambda"], slopes, rtol=1e-7)
    pg, pt = np.array(rec["pressure_granular"]), np.array(rec["pressure_total"])
    if bc == "fxw":
        np.testing.assert_allclose(pt, pg, rtol=1e-12)
    elif rest == "fixed":
        other = [np.polyfit(pg, G[:, j], 1)[0] for j in range(len(th))]
        assert not np.allclose(other, slopes, rtol=1e-2)


def test_cli_modulus_names_the_rest_reading(cell_file, capsys):
    assert main(["modulus", "--cell", str(cell_file), "--theta-steps", "2", "--pressures", "1e-7:1e-5:2",
                 "--rest", "scaled", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["rest"] == "scaled" and rec["pressure_kind"] == "granular"
    # argparse usage error: main returns 2, one line
    assert main(["modulus", "--cell", str(cell_file), "--rest", "bogus"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--rest" in err and "\n" not in err


# ------------------------------------------------------------------ bad states (failure mode 8)
def test_elastic_refuses_a_loaded_chain(cells):
    """Two disks in a row between fxw walls: both are rattlers by the spanning test but carry load.
    elastic() refuses to strip them, and with prepared=True the (singular) Hessian is a one-line
    EnumjamError, not a numpy error or a silent G."""
    from enumjam.cell import square_cell
    c = square_cell("fxw", np.array([0.5, 0.5]), np.array([[0.495, 0.99], [1.485, 0.99]]), 1.98)
    assert analyze(c).loaded_rattlers == [0, 1]
    with pytest.raises(EnumjamError, match="carry load"):
        E.elastic(c)
    with pytest.raises(EnumjamError, match="singular"):
        E.elastic(c, prepared=True)
    # a packing without loaded rattlers is unaffected, and its rattler-free copy keeps every disk
    ok = E.strip_rattlers(cells[("fxw", 4)])
    assert ok.n == 4 and ok.cell_start.tolist() == [0, 4]
