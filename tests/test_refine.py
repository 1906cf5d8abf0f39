"""Newton refinement with the contact network fixed: convergence, precision, two methods for phi_J."""
import math

import mpmath as mp
import numpy as np
import pytest

from enumjam.contacts import analyze
from enumjam.potentials import energy_forces, pressure
from enumjam.protocols import jam
from enumjam.refine import jamming_point, jamming_point_contacts, phi_j_float, refine

# (bc, seed) giving an isostatic/hyperstatic pbc, an isostatic fxw and a hypostatic flw N=4 packing
CASES = [("pbc", 1), ("fxw", 1), ("flw", 5)]


@pytest.fixture(scope="module", params=CASES, ids=[c[0] for c in CASES])
def jammed(request):
    bc, seed = request.param
    res = jam(bc, 4, seed=seed)
    assert res.ok
    net = analyze(res.cell)
    assert net.stable
    return res.cell, net


def test_mpmath_newton_converges_quadratically(jammed):
    cell, net = jammed
    rm = refine(cell, 1e-7, precision="mp", dps=50, net=net)
    # digits of the residual relative to the force scale p_t: e_k = log10(r_k / p_t)
    e = [float(mp.log10(h / mp.mpf(1e-7))) for h in rm.residuals]
    assert e[0] > -7 and e[-1] < -33           # from the FIRE residual to the 50-digit floor
    # quadratic convergence: each step above the floor at least ~doubles the correct digits
    # (linear convergence would add a fixed number of digits: ratio -> 1)
    above = [(e[k], e[k + 1]) for k in range(len(e) - 1) if e[k + 1] > -38]
    # (asymptotically: the first step from a FIRE state of a hypostatic cell is pre-asymptotic,
    # since FIRE leaves the quartic directions outside Newton's quadratic regime)
    asymptotic = above[1:] if len(above) > 1 else above
    assert asymptotic, e
    for old, new in asymptotic:
        assert new / old > 1.7, e


def test_float64_refinement_reaches_force_balance_at_target(jammed):
    cell, net = jammed
    rf = refine(cell, 1e-7, net=net)
    _, F = energy_forces(rf.cell)
    keep = rf.cell.free.copy()
    for j in net.rattlers:
        keep[2 * j: 2 * j + 2] = False
    assert np.abs(F[keep]).max() < 1e-13      # the FIRE tolerance, beaten by orders of magnitude
    assert pressure(rf.cell) == pytest.approx(1e-7, rel=1e-9)
    assert analyze(rf.cell).edges() == net.edges()


def test_float64_and_mpmath_phi_j_agree(jammed):
    cell, net = jammed
    phi_mp = jamming_point(cell, dps=50, net=net)
    phi_f = phi_j_float(cell, 1e-7, net=net)
    assert abs(float(phi_mp) - phi_f) < 1e-12
    assert phi_mp < refine(cell, 1e-7, net=net).phi        # compression raises phi above phi_J


def test_contact_equations_and_force_continuation_give_the_same_jamming_point():
    """Two independent definitions of phi_J for an isostatic packing agree to ~40 digits."""
    res = jam("fxw", 4, seed=1)
    net = analyze(res.cell)
    assert net.n_contacts == net.n_dof
    a = jamming_point_contacts(res.cell, net, dps=50)
    # continuation of force balance (the hypostatic path), forced here for the comparison
    from enumjam import refine as R
    topo = R.topology(res.cell, net)
    mp.mp.dps = 90
    x, rho = None, 1.0
    for p in [mp.mpf(10) ** (-k) for k in (7, 13, 19, 25, 31, 37, 40)]:
        x, rho, _, _ = R.newton(topo, p, "mp", 90, x_start=x, rho_start=rho)
    b = R._phi(topo, x, rho, "mp")
    mp.mp.dps = 50
    assert abs(a - b) < mp.mpf(10) ** -35


def test_hypostatic_contact_equations_are_refused():
    res = jam("flw", 4, seed=5)
    net = analyze(res.cell)
    assert net.stability == "hypostatic"
    from enumjam.errors import EnumjamError
    with pytest.raises(EnumjamError):
        jamming_point_contacts(res.cell, net)
    assert math.isfinite(float(jamming_point(res.cell, net=net)))


def test_extrapolated_and_continued_jamming_points_agree(monkeypatch):
    """Hypostatic phi_J two ways from the same refined state: the polynomial extrapolation of phi(p)
    from eight pressures p_t 10^-k (the default) and the continuation of force balance to p = 1e-40
    (forced by refusing the extrapolation) agree to the continuation's own accuracy at 50 digits."""
    from enumjam import onset
    from enumjam.potentials import pressure
    from enumjam.refine import topology

    cell = jam("flw", 4, seed=0).cell
    net = analyze(cell)
    assert net.stability == "hypostatic"
    ext = onset._extrapolated(topology(cell, net), pressure(cell), 50, 90)
    assert ext is not None
    assert jamming_point(cell, dps=50, net=net) == ext
    monkeypatch.setattr(onset, "_extrapolated", lambda *a, **k: None)
    cont = jamming_point(cell, dps=50, net=net)
    assert abs(ext - cont) < mp.mpf(10) ** -38
    assert ext < refine(cell, 1e-7, net=net).phi


def test_phi_j_does_not_depend_on_the_pressure_it_is_continued_from():
    """The jamming point is a property of the packing: a hypostatic flw cell refined from p = 1e-7 to
    1e-9 (same contact network) gives the same phi_J as continuing from 1e-7."""
    a = jam("flw", 4, seed=0).cell
    na = analyze(a)
    low = refine(a, 1e-9, net=na)
    assert low.converged and low.network_ok and na.stability == "hypostatic"
    assert abs(jamming_point(a, dps=30, net=na) - jamming_point(low.cell, dps=30)) < mp.mpf(10) ** -18


def test_jamming_point_refuses_a_state_far_out_along_a_quartic_mode():
    """FIRE at p = 1e-9 leaves a hypostatic cell ~1e-4 out along its quartic mode (residual force
    1e-13 against a stiffness ~p); the continuation must say it failed rather than return a number."""
    from enumjam.errors import EnumjamError
    b = jam("flw", 4, seed=0, p_target=1e-9).cell
    try:
        phi = jamming_point(b, dps=30)
    except EnumjamError:
        return
    assert abs(phi - jamming_point(jam("flw", 4, seed=0).cell, dps=30)) < mp.mpf(10) ** -18


def test_refinement_far_from_the_cell_pressure_reports_a_broken_network():
    """Held fixed as two-sided springs, contacts can go into tension when refined at a very different
    pressure: the result must say so rather than pass for a packing."""
    cell = jam("fxw", 8, seed=1).cell
    assert refine(cell, 1e-7).network_ok
    far = refine(cell, 1e-2)
    assert not far.network_ok


def test_float64_refinement_accepts_the_float64_floor_of_stiff_walls():
    """eps_pb = 100: Newton's residual stalls at the float64 floor U_ROUND k_max |x| (~1e-12), above
    the absolute 1e-6 p_t = 1e-13 that refused every such jam; the floor-scaled acceptance takes it,
    and the refined state is still a force-balanced packing at p_t with the sample's network."""
    from enumjam.contacts import analyze
    from enumjam.potentials import energy_forces, pressure
    from enumjam.protocols import jam
    from enumjam.refine import float64_floor, refine

    r = jam("fxw", 8, seed=0, eps_pb=100.0)
    assert r.ok
    net = analyze(r.cell)
    rf = refine(r.cell, 1e-7, net=net)
    assert rf.residuals[-1] > 1e-13                      # below what the old acceptance asked for
    assert rf.converged and rf.residuals[-1] < float64_floor(r.cell)
    assert analyze(rf.cell).n_contacts == net.n_contacts
    assert pressure(rf.cell) == pytest.approx(1e-7, rel=1e-4)
    _, F = energy_forces(rf.cell)
    assert abs(F[rf.cell.free]).max() < 1e-3 * 1e-7      # far below the contact forces (~p_t)


@pytest.mark.parametrize("n, seed", [(4, 0), (8, 7)])
def test_hypostatic_flw_refinement_at_stiff_walls_leaves_the_backtracking_crawl(n, seed):
    """eps_pb = 1000, hypostatic flw: backtracking Newton (each step must lower the residual) crawls
    along a curved valley (5e-10 -> 4e-10 in 200 steps); full steps leave the valley for one step and
    then converge.  The refinement converges, and independently of Newton's own residual the state is
    a force-balanced packing at p_t with the sample's contact network."""
    from enumjam import refine as R
    from enumjam.refine import float64_floor, topology

    r = jam("flw", n, seed=seed, eps_pb=1000.0)
    net = analyze(r.cell)
    assert r.ok and net.stability == "hypostatic" and net.stable
    topo = topology(r.cell, net)
    x0 = list(r.cell.x)
    u0 = [x0[i] for i in topo.unknown] + [1.0]
    ok_tol = max(1e-13, float64_floor(r.cell))
    assert not R._newton_loop(topo, x0, u0, 1e-7, "float64", 200, 5e-14, ok_tol, True)[3]  # the crawl
    rf = refine(r.cell, 1e-7, net=net)
    assert rf.converged and rf.network_ok
    _, F = energy_forces(rf.cell)
    keep = rf.cell.free.copy()
    for j in net.rattlers:
        keep[2 * j: 2 * j + 2] = False
    assert np.abs(F[keep]).max() < float64_floor(r.cell) < 1e-2 * 1e-7
    assert abs(pressure(rf.cell) - 1e-7) < float64_floor(r.cell)     # p_t, to the float64 floor


def test_refinement_leaves_no_rattler_loaded():
    """A rattler rests on a neighbour at the FIRE residual level; the refinement moves and resizes the
    neighbours, and with stiff walls (contact overlaps ~1e-10, so the loaded-rattler threshold is
    tiny) that overlap became load: `elastic` refused the refined cell (stability matrix, eps_pb = 1000
    fxw N = 8 seed 0).  The refined rattlers are relaxed: each overlaps nothing and feels no force,
    the rest of the network is the sample's, and the modulus of the refined cell is computed."""
    from enumjam.contacts import analyze
    from enumjam.mechanics.elastic import elastic
    from enumjam.potentials import energy_forces
    from enumjam.protocols import jam
    from enumjam.refine import refine

    r = jam("fxw", 8, seed=0, eps_pb=1000.0)
    assert r.ok
    net = analyze(r.cell)
    assert net.stable and net.rattlers
    rf = refine(r.cell, 1e-7, net=net)
    assert rf.converged and rf.network_ok
    after = analyze(rf.cell)
    assert after.rattlers == net.rattlers and not after.loaded_rattlers
    _, F = energy_forces(rf.cell)
    for j in net.rattlers:
        assert np.all(F[2 * j: 2 * j + 2] == 0.0)
        assert rf.x[2 * j] == rf.cell.x[2 * j] and rf.x[2 * j + 1] == rf.cell.x[2 * j + 1]
    el = elastic(rf.cell)
    assert np.isfinite(el.G(0.37)[0]) and el.min_eig > 0


def test_a_rattler_of_a_cell_far_from_the_origin_is_relaxed_off_its_neighbours():
    """fxw N = 10 seed 53 (discovery sampler version 6) jams at |x| ~ 80, where one ulp of a coordinate
    (1.4e-14) is as large as the residual overlap its rattler 6 rests on: relaxed there, FIRE's steps
    rounded away and the stored representative kept the rattler pressed on disk 2, a force of ~40
    times the float64 evaluation floor on both.  The relaxation runs in a frame shifted (exactly) to
    the origin: the stored representative's forces, rattlers included, are at the floor."""
    from enumjam import catalog as C
    from enumjam.criterion import evaluation_floor
    from enumjam.entries import new_entry, rattlers_pressed
    from enumjam.io import cell_from_dict
    from enumjam.potentials import energy_forces
    from enumjam.refine import relaxed_rattlers_centred
    from enumjam.sampling import describe, process_sample

    res = process_sample("fxw", 10, 1.4, 53, 1.0, 1.0, "discover", 1e-7, version=6)
    cell, net = cell_from_dict(res["cell"]), res["net"]
    assert net.stable and net.rattlers and np.abs(cell.x).max() > 50
    centred, shift = relaxed_rattlers_centred(cell, net.rattlers)
    assert np.all(np.abs(shift) > 50)
    held = np.ones(cell.n, bool)
    held[net.rattlers] = False
    assert np.array_equal(centred.pos[held] + shift, cell.pos[held])        # the shift is exact
    assert np.array_equal(centred.verts + shift, cell.verts)
    assert not rattlers_pressed(centred, net.rattlers)
    e = new_entry(0, describe(res, 1e-7), 1e-7, 50)
    stored = C.entry_cell({"bc": "fxw", "eps_pb": 1.0, "eps_bb": 1.0, "packings": [e]}, 0)
    _, F = energy_forces(stored)
    assert e["verified"] and e["rattlers"]
    assert np.all(np.abs(F[stored.free]) <= evaluation_floor(stored)[stored.free])


def test_an_entry_whose_rattler_presses_on_a_neighbour_is_relaxed_once_on_load():
    """`with_margins` relaxes the rattlers of a logged entry that still press on a neighbour (entries
    made before the relaxation ran at the origin): a rattler of a committed fxw N = 8 packing pushed
    onto its nearest disk to a residual overlap is relaxed off it, nothing else moves, and a second
    pass leaves the entry as it is."""
    from pathlib import Path

    from enumjam import catalog as C
    from enumjam.entries import rattlers_pressed, with_margins

    cat = C.load(Path(__file__).resolve().parents[1] / "catalog" / "fxw" / "N8.json")
    meta = {k: cat[k] for k in ("bc", "eps_pb", "eps_bb", "p_target")}
    e = next(e for e in cat["packings"] if len(e["rattlers"]) == 1)
    j = e["rattlers"][0]
    cell = C.entry_cell(cat, e["id"])
    others = [k for k in range(cell.n) if k != j]
    d = [np.hypot(*(cell.pos[k] - cell.pos[j])) - cell.radii[k] - cell.radii[j] for k in others]
    k = others[int(np.argmin(d))]
    s = cell.radii[j] + cell.radii[k]
    u = (cell.pos[j] - cell.pos[k]) / np.hypot(*(cell.pos[j] - cell.pos[k]))
    pressed = dict(e, positions=[list(p) for p in e["positions"]])
    pressed["positions"][j] = [repr(float(v)) for v in cell.pos[k] + u * s * (1 - 1e-13)]
    assert rattlers_pressed(C.entry_cell({**meta, "packings": [pressed]}, e["id"]), [j])
    fixed = with_margins(pressed, meta)
    assert not rattlers_pressed(C.entry_cell({**meta, "packings": [fixed]}, e["id"]), [j])
    moved = [i for i, (a, b) in enumerate(zip(fixed["positions"], e["positions"])) if a != b]
    assert moved == [j]
    assert with_margins(fixed, meta) == fixed


@pytest.mark.parametrize("name", ["pbc/N8", "fxw/N8", "flw/N8"])
def test_the_evaluation_floor_holds_rounding_and_catches_an_ulp_scale_imbalance(name):
    """`criterion.evaluation_floor` bounds the float64 forces of an exact force balance read from its
    decimals (a catalog's representatives: refined in mpmath to residuals ~1e-49), and is tight: moving
    one disk of it by 1e-12 (a few thousand ulps) gives a force above the floor of that disk."""
    from enumjam import catalog as C
    from enumjam.criterion import evaluation_floor
    from enumjam.library import resolve
    from enumjam.potentials import energy_forces

    cat = C.load(resolve(name))
    for e in cat["packings"][:40]:
        cell = C.entry_cell(cat, e["id"])
        floor = evaluation_floor(cell)
        _, F = energy_forces(cell)
        assert np.all(np.abs(F[cell.free]) <= floor[cell.free])
        j = next(k for k in range(cell.n) if k not in e["rattlers"])
        moved = cell.copy()
        moved.pos[j, 0] += 1e-12
        _, G = energy_forces(moved)
        assert abs(G[2 * j]) > floor[2 * j]
