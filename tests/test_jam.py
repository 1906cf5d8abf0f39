"""The jamming-onset protocol against geometry it must reproduce."""
import json

import numpy as np
import pytest

from enumjam.contacts import analyze
from enumjam.potentials import pressure
from enumjam.protocols import jam


def test_two_monodisperse_disks_jam_on_the_diagonal():
    """N=2 monodisperse fxw: every stable state has the disks touching each other and two walls each,
    on a diagonal: sqrt(2) (L - 2r) = 2r, so r/L = 1/(2 + sqrt 2) and phi_J = 2 pi (r/L)^2.

    The only other state that reaches the target pressure is the chain of two disks between two
    opposite walls (4r = L, phi = pi/8); it is not mechanically stable and must be rejected.
    """
    rl = 1.0 / (2.0 + np.sqrt(2.0))
    phi_diag = 2 * np.pi * rl ** 2
    n_stable = 0
    for seed in range(6):
        res = jam("fxw", 2, ratio=1.0, seed=seed)
        assert res.ok
        cell = res.cell
        net = analyze(cell)
        if not net.stable:
            assert cell.phi() == pytest.approx(np.pi / 8, rel=1e-5)
            assert net.loaded_rattlers == [0, 1]
            continue
        n_stable += 1
        # at p = 1e-7 the overlaps are ~1e-7, so phi exceeds phi_J by a relative O(1e-7)
        assert cell.phi() == pytest.approx(phi_diag, rel=1e-5) and cell.phi() > phi_diag
        L = cell.verts[1, 0] - cell.verts[0, 0]
        d = (cell.pos[0] - cell.pos[1]) / L
        assert abs(abs(d[0]) - abs(d[1])) < 1e-5              # separation along a diagonal
        assert net.n_contacts == 5 and net.stability == "isostatic"
        assert pressure(cell) == pytest.approx(1e-7, rel=1e-4)
    assert n_stable >= 3


def test_escape_leaves_the_buckling_chain_for_the_diagonal_packing():
    """The monodisperse fxw N = 2 chain (phi = pi/8) is a saddle: its Hessian has a negative eigenvalue
    (the disks slide sideways past each other).  `escape` displaces it along that mode and jams again:
    the end state is the diagonal packing, phi_J = 2 pi / (2 + sqrt 2)^2, stable and isostatic.  The
    default (escape = 0) is the paper protocol's own end state, unchanged."""
    from enumjam.protocols import softest_mode

    phi_diag = 2 * np.pi / (2.0 + np.sqrt(2.0)) ** 2
    chains = [s for s in range(6) if not analyze(jam("fxw", 2, ratio=1.0, seed=s).cell).stable]
    assert chains
    for seed in chains:
        plain = jam("fxw", 2, ratio=1.0, seed=seed)
        lam, v = softest_mode(plain.cell)
        assert lam < 0 and plain.escapes == 0 and plain.cell.phi() == pytest.approx(np.pi / 8, rel=1e-5)
        res = jam("fxw", 2, ratio=1.0, seed=seed, escape=3)
        net = analyze(res.cell)
        assert res.ok and res.escapes >= 1 and net.stable and net.stability == "isostatic"
        assert res.cell.phi() == pytest.approx(phi_diag, rel=1e-5) and res.cell.phi() > phi_diag
        assert pressure(res.cell) == pytest.approx(1e-7, rel=1e-4)
        assert res.n_fire_steps > plain.n_fire_steps          # the work of both attempts is counted


def test_cli_jam_escape(capsys):
    from enumjam.cli import main

    seed = next(s for s in range(6) if not analyze(jam("fxw", 2, ratio=1.0, seed=s).cell).stable)
    assert main(["jam", "--bc", "fxw", "--n", "2", "--ratio", "1", "--seed", str(seed), "--escape", "2",
                 "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["stable"] and rec["escapes"] == 1
    assert main(["jam", "--bc", "fxw", "--n", "2", "--escape", "-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--escape" in err and "\n" not in err


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_jam_is_reproducible_and_reaches_target(bc):
    a = jam(bc, 4, seed=11)
    b = jam(bc, 4, seed=11)
    assert a.ok and b.ok
    assert np.array_equal(a.cell.x, b.cell.x)
    assert abs(a.pressure - 1e-7) < 1e-4 * 1e-7
    assert abs(pressure(a.cell) - a.pressure) < 1e-4 * 1e-7


@pytest.mark.parametrize("n, seed, eps_pb", [(4, 3, 100.0), (4, 9, 1000.0)])
def test_a_rattler_touching_at_the_residual_of_a_stiff_wall_cell_is_not_a_load(n, seed, eps_pb):
    """Stiff walls: a wall contact carries the disks' force at an overlap eps_pb times smaller, and
    FIRE's state-scaled tolerance leaves net forces ~1e-3 of the contact forces.  A rattler touching
    a neighbour at that residual carries no load: the reduced Hessian is positive definite, and the
    rattler's contact forces are below the residual bound, far below the network's forces."""
    from enumjam import potentials as P
    from enumjam.potentials import law

    cell = jam("fxw", n, seed=seed, eps_pb=eps_pb).cell
    net = analyze(cell)
    assert net.rattlers and net.loaded_rattlers == [] and net.stable
    it = P.interactions(cell, 0.0)
    d = law.overlap(np.hypot(it.pp_geo[:, 0], it.pp_geo[:, 1]), it.pp_geo[:, 2])
    f = -law.dudr(cell.eps_pp, d, it.pp_geo[:, 2])
    rat = set(net.rattlers)
    touch = [fk for (j, k), fk in zip(it.pp_ij, f) if fk > 0 and (j in rat or k in rat)]
    net_forces = [fk for (j, k), fk in zip(it.pp_ij, f) if fk > 0 and j not in rat and k not in rat]
    F = P.energy_forces(cell)[1][: 2 * cell.n].reshape(-1, 2)
    assert touch and max(touch) < 10 * np.hypot(F[:, 0], F[:, 1]).max() < 1e-2 * np.median(net_forces)


def test_a_loaded_rattler_of_a_stiff_wall_cell_buckles():
    """fxw N = 16 seed 6 at eps_pb = 100 ends at p_t with disk 8 held between a disk and a wall by
    contact forces of the network's size: a load-bearing chain.  It is rejected, and rightly: the
    Hessian with the chain included has a negative eigenvalue (the chain buckles sideways)."""
    from enumjam import potentials as P
    from enumjam.contacts import complement, rigid_modes

    cell = jam("fxw", 16, seed=6, eps_pb=100.0).cell
    net = analyze(cell)
    assert net.loaded_rattlers and not net.stable
    H = P.hessian(cell)
    B = complement(rigid_modes(cell, cell.free.copy()), len(H))
    assert np.linalg.eigvalsh(B.T @ H @ B)[0] < -1e-3 * cell.eps_pb * P.pressure(cell)


def test_a_rattler_resting_at_the_residual_level_is_not_a_load_bearing_chain():
    """pbc N=8 seed 19: disk 1 is a rattler touching two neighbours with overlaps ~5e-14 (the FIRE
    residual), six orders below the contact overlaps; the full Hessian, rattler and its contacts
    included, is positive definite (the stability test itself leaves them out), so this is a
    mechanically stable packing with a rattler, not a rejected chain."""
    from enumjam import potentials as P
    from enumjam.contacts import complement, rigid_modes

    cell = jam("pbc", 8, seed=19).cell
    net = analyze(cell)
    assert 1 in net.rattlers and net.loaded_rattlers == [] and net.stable
    H = P.hessian(cell)
    B = complement(rigid_modes(cell, cell.free.copy()), len(H))
    assert np.linalg.eigvalsh(B.T @ H @ B)[0] > 1e-3



def _rattler_resting_state(case):
    """pbc N = 8 seed 19 (paper protocol): a stable packing with rattler 1 resting on two neighbours at
    ~5e-14.  fxw N = 8 seed 982090, the discovery search of sampler version 6 without its restarts:
    rattler 0 rests on disk 7 at ~8e-14 and the backbone is four disks in a ring, 8 contacts."""
    if case == "pbc-19":
        return jam("pbc", 8, seed=19).cell
    from enumjam.discover import discover
    return discover("fxw", 8, seed=982090, version=6).cell


@pytest.mark.parametrize("case", ["pbc-19", "fxw-982090"])
def test_the_stability_test_does_not_see_the_rattlers(case):
    """Rattlers are not part of the packing, so neither are their contacts: the packing's Hessian
    eigenvalues (rattlers removed, rigid modes projected out) are the same wherever the rattlers sit,
    resting on a neighbour at the FIRE residual overlap or relaxed off every neighbour.  A harmonic
    contact adds its full stiffness k = eps / sigma^2 at any positive overlap, so counting a rattler's
    residual touch would stiffen the disk it rests on."""
    from enumjam import potentials as P
    from enumjam.refine import relax_rattlers

    cell = _rattler_resting_state(case)
    net = analyze(cell)
    rat = set(net.rattlers)
    it = P.interactions(cell, 0.0)
    assert any(j in rat or k in rat for j, k in it.pp_ij), "no rattler touches a disk in this state"
    relaxed = relax_rattlers(cell, net.rattlers)
    it2 = P.interactions(relaxed, 0.0)
    assert not any(j in rat or k in rat for j, k in it2.pp_ij)
    again = analyze(relaxed)
    assert again.rattlers == net.rattlers and again.n_contacts == net.n_contacts
    np.testing.assert_allclose(net.eigenvalues, again.eigenvalues, rtol=0, atol=1e-9)
    assert net.stable == again.stable


def test_a_backbone_propped_only_by_a_rattler_is_not_a_packing():
    """fxw N = 8 seed 982090 (discovery search, version 6, no restarts): the four disks of the backbone
    (8 contacts, one short of isostatic) have a floppy mode that the prestress makes unstable, with an
    eigenvalue of the order of -p.  With rattler 0's residual touch on disk 7 counted, its stiffness
    k ~ 1 / sigma^2 would hide that mode.  The state is rejected; the sampler restarts past it."""
    from enumjam import potentials as P
    from enumjam.contacts import packing_eigenvalues
    from enumjam.discover import sample

    cell = _rattler_resting_state("fxw-982090")
    net = analyze(cell)
    assert net.stability == "hypostatic" and net.rattlers == [0, 1, 2, 3]
    assert not net.stable and -1e-5 < net.eigenvalues[0] < 0
    counted, _ = packing_eigenvalues(cell, net.rattlers, P.interactions(cell, 0.0))   # rattler contact kept
    assert counted[0] > 1e-2
    res, net2, restarts = sample("fxw", 8, seed=982090, version=6)
    assert restarts >= 1 and net2.stable


# ------------------------------------------------------------------ convergence criterion
def _relative_residual(res):
    """max |F_free| over the contact-force scale p_t sigma_s of the jammed state."""
    from enumjam.potentials import energy_forces

    _, F = energy_forces(res.cell)
    return float(np.abs(F[res.cell.free]).max()) / res_p(res)


def _assert_verified_packing(res):
    """At p_t (1 %), forces balanced to 1 % of the contact-force scale, stable, and refined at p_t
    with its network."""
    from enumjam.refine import refine

    assert res.status == 0, res.status
    assert abs(pressure(res.cell) / 1e-7 - 1) < 1e-2
    assert _relative_residual(res) < 1e-2
    net = analyze(res.cell)
    assert net.stable
    rf = refine(res.cell, 1e-7, net=net)
    assert rf.converged and rf.network_ok


def res_p(res):
    return res.pressure


@pytest.mark.parametrize("bc,n,eps_pb,p_t,seed", [
    ("fxw", 8, 100.0, 1e-11, 1),   # stiff walls at low pressure: 'too many compressions' before
    ("fxw", 4, 1.0, 1e-12, 0),     # 'too many compressions' before (FIRE left p noisy by 10 %)
    ("pbc", 4, 1.0, 1e-12, 1),     # 'bisection exhausted' before
    ("flw", 4, 1.0, 1e-12, 0),     # 'bisection exhausted' before; needs the step budget too
])
def test_relative_tolerance_converges_where_the_absolute_one_failed(bc, n, eps_pb, p_t, seed):
    """With the absolute ftol = 1e-13 these jams failed (statuses above, benchmarks/stress_stability.py
    finds the same); the tolerance relative to p_t, bounded by the float64 floor, reaches the target
    with residual forces a small fraction of the contact forces."""
    res = jam(bc, n, seed=seed, eps_pb=eps_pb, p_target=p_t)
    assert res.status == 0, res.status
    assert abs(res.pressure / p_t - 1) < 1e-2
    assert _relative_residual(res) < 1e-2
    assert abs(pressure(res.cell) / p_t - 1) < 1e-2         # the state, not only the loop's number


@pytest.mark.parametrize("bc,p_t,seed", [("fxw", 1e-11, 0), ("pbc", 1e-10, 2)])
def test_relative_tolerance_resolves_forces_at_low_pressure(bc, p_t, seed):
    """The absolute ftol = 1e-13 stops at residual forces 1e-13 / p_t of the contact forces (1 % and
    0.1 % here, 9.7e-14 and 9.9e-14 before); the relative one goes to the float64 floor (the pbc
    cell runs out of FIRE steps there and is accepted as at the floor, `jam_loop`)."""
    res = jam(bc, 4, seed=seed, p_target=p_t)
    assert res.ok
    assert _relative_residual(res) < 1e-4


@pytest.mark.parametrize("eps_bb", [100.0, 1000.0])
def test_stiff_springs_converge(eps_bb):
    """flw rest lengths shrink ~40x on the way from phi0 = 5e-4 to jamming, so eps_bb / L0^2 grows
    ~1,600x: taken at the start (as before) the time step suited the disks, not the jammed springs,
    and every eps_bb >= 100 jam ran out of FIRE steps (status 3).  Taken at the jammed density, the jam
    reaches p_t, the residual is a small fraction of the contact forces, and the state is a stable
    packing that the float64 Newton refinement keeps."""
    _assert_verified_packing(jam("flw", 4, seed=0, eps_bb=eps_bb))


def test_a_flw_compression_fire_cannot_finish_is_redone_with_heavier_vertices():
    """flw N = 16 seed 0: with unit vertex masses one compression runs out of FIRE steps (the ring sits
    near the integrator's stability limit; it ended in status 3 before).  Redone from its start with
    vertex mass 3 (same minima, another path) the jam reaches p_t in a stable packing.  The same
    compression with the retry impossible (vertex mass 3 from the start is not a retry) converges too,
    to a state at the same pressure: the retry changes the path, not what counts as converged."""
    from enumjam.contacts import analyze
    from enumjam.fire import FireParams

    r = jam("flw", 16, seed=0)
    assert r.status == 0, r.status
    assert abs(pressure(r.cell) / 1e-7 - 1) < 1e-3
    assert _relative_residual(r) < 1e-2
    assert analyze(r.cell).stable
    heavy = jam("flw", 16, seed=0, fire=FireParams(vertex_mass=3.0))
    assert heavy.status == 0 and abs(pressure(heavy.cell) / 1e-7 - 1) < 1e-3


def test_a_stiff_wall_flw_compression_gets_a_second_heavier_retry():
    """flw N = 8 seed 1 at eps_pb = 1000: a compression fails with unit vertex masses and again with
    mass 3 (every stiff wall contact on a vertex's two walls loads it by the lever rule); redone with
    mass 10 and four times the step budget it converges, and the jam ends at p_t in a force-balanced,
    stable packing, refined at p_t with its network."""
    _assert_verified_packing(jam("flw", 8, seed=1, eps_pb=1000.0))


def test_spring_stiffness_is_taken_at_the_jammed_density():
    """k_max of a dilute flw cell is the one it has at phi = PHI_DENSE: scaling the cell to that
    density (rest lengths with it) gives the same k_max, computed from the cell as it is there."""
    from enumjam import criterion as C
    from enumjam.cell import random_cell
    from enumjam.protocols import PROTOCOLS

    cell = random_cell("flw", 4, 1.4, 0, PROTOCOLS["paper"], eps_bb=1000.0)
    k_dilute = C.stiffest(cell)
    s = (cell.phi() / C.PHI_DENSE) ** 0.5
    cell.affine(np.eye(2) * s, scale_rest=True)
    assert cell.phi() == pytest.approx(C.PHI_DENSE, rel=1e-12)
    assert k_dilute == pytest.approx(1000.0 / cell.rest.min() ** 2, rel=1e-9)
    assert C.stiffest(cell) == pytest.approx(k_dilute, rel=1e-9)


def test_criterion_is_the_old_absolute_tolerance_at_the_defaults():
    """ftol * p_t / P_REF is exactly 1e-13 at p_t = 1e-7, and the float64 floor stays below it for
    the paper protocol's default cells (so nothing is recentred and trajectories are unchanged)."""
    from enumjam import criterion as C
    from enumjam.cell import random_cell
    from enumjam.protocols import PROTOCOLS

    assert C.relative_ftol(1e-13, 1e-7) == 1e-13
    for bc in ("pbc", "fxw", "flw"):
        for n in (2, 4, 8, 16):
            cell = random_cell(bc, n, 1.4, 0, PROTOCOLS["paper"])
            assert not C.needs_recentring(cell, 1e-13)
            assert C.floor_coefficient(cell) * C.jammed_extent(cell) < 1e-13
    stiff = random_cell("fxw", 4, 1.4, 0, PROTOCOLS["paper"], eps_pb=100.0)
    assert C.needs_recentring(stiff, 1e-13)


# ------------------------------------------------------------------ status codes
def test_every_failure_has_its_own_status():
    """Construct each way the jamming loop and FIRE can fail and check the status that names it."""
    from enumjam.cell import random_cell
    from enumjam.fire import FireParams
    from enumjam.protocols import STATUS, jam_cell

    def cell():
        return random_cell("fxw", 4, 1.4, 0, 0.5)      # overlapping already: FIRE has work to do

    got = {
        "max steps": jam_cell(cell(), fire=FireParams(max_steps=5)).status,
        "uphill": jam_cell(cell(), fire=FireParams(n_uphill_max=0)).status,
        "too many compressions": jam_cell(cell(), max_compressions=3).status,
        # jammed from the start (phi 0.95): every compression overshoots until dphi < 1e-15
        "bisection": jam_cell(random_cell("fxw", 4, 1.4, 0, 0.95), dphi=1e-14).status,
    }
    c = cell()
    c.pos[1] = c.pos[0]                                 # coincident disks: 0/0 in the force
    got["non-finite"] = jam_cell(c).status
    ring = random_cell("flw", 4, 1.4, 0, 0.5)
    ring.pos[3] = ring.verts.max(axis=0) + 2.0          # a disk outside the flexible ring
    got["escaped"] = jam_cell(ring).status
    assert got == {"max steps": 3, "uphill": 4, "too many compressions": 2, "bisection": 1,
                   "non-finite": 5, "escaped": 6}
    assert len(set(STATUS.values())) == len(STATUS) and set(got.values()) | {0} == set(STATUS)
    assert "uphill" in STATUS[4] and "max steps" in STATUS[3] and "non-finite" in STATUS[5]
    assert "outside the walls" in STATUS[6]


def test_the_rattler_rule_is_the_positive_span_of_the_contact_normals():
    """`contacts._spans_plane` against an independent test: unit normals positively span the plane
    exactly when the origin lies strictly inside their convex hull (every facet of scipy's hull,
    a . x + b <= 0 inside, has b < 0).  Random sets, half of them inside an arc shorter than pi."""
    from scipy.spatial import ConvexHull

    from enumjam.contacts import _spans_plane

    rng = np.random.default_rng(7)
    seen = {True: 0, False: 0}
    for t in range(400):
        k = int(rng.integers(3, 9))
        th = rng.uniform(0.0, 0.9 * np.pi, k) + rng.uniform(0, 2 * np.pi) if t % 2 else rng.uniform(0, 2 * np.pi, k)
        pts = np.column_stack([np.cos(th), np.sin(th)])
        inside = bool((ConvexHull(pts).equations[:, 2] < -1e-9).all())
        assert _spans_plane([tuple(p) for p in pts]) == inside
        seen[inside] += 1
    assert min(seen.values()) > 50
    assert not _spans_plane([(1.0, 0.0), (-1.0, 0.0)])                  # two normals never span
    assert not _spans_plane([(1.0, 0.0), (0.0, 1.0), (float("nan"), 0.0)])


def test_rattlers_are_removed_until_none_is_left():
    """A cascade.  Disk 0 touches disks 1, 2, 3 (normals 120 degrees apart); 1 and 2 are held by three
    walls each; 3 touches only 0.  Round one removes 3, which leaves 0 two contacts: round two removes
    0, and 1 and 2 stand on their walls.  With a wall contact of 0 where 3 touched it, only 3 goes."""
    from enumjam.contacts import rattlers_of

    def unit(deg):
        return [np.cos(np.radians(deg)), np.sin(np.radians(deg))]

    ij = np.array([[1, 0], [2, 0], [3, 0]])      # pair (j, k): x_j - x_k along the normal, j gets +n, k -n
    geo = np.array([unit(a) + [1.2] for a in (0, 120, 240)])
    jw = np.array([1, 1, 1, 2, 2, 2])
    walls = np.array([unit(a) + [0.5] for a in (90, 210, 330) * 2])
    assert rattlers_of(4, ij, geo, jw, walls) == [0, 3]
    jw0 = np.append(jw, 0)
    walls0 = np.vstack([walls, unit(60) + [0.5]])   # -u_3: where disk 3 pushed on disk 0
    assert rattlers_of(4, ij, geo, jw0, walls0) == [3]
    assert rattlers_of(4, ij, geo, np.zeros(0, dtype=int), np.zeros((0, 3))) == [0, 1, 2, 3]
