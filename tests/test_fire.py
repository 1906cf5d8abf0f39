"""FIRE 2.0 and the jamming protocol.  Speed is never asserted here."""
from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from enumjam.cell import random_cell
from enumjam.contacts import analyze
from enumjam.fire import (
    FireParams,
    fire_minimize,
    list_forces,
    minimize,
    reference_fire_minimize,
)
from enumjam.potentials import energy_forces, forces
from enumjam.protocols import jam

BCS = ("pbc", "fxw", "flw")


def hard_start(bc, n, seed):
    """Random centres at phi = 0.95: heavy overlaps everywhere (pbc: disks wider than L/2)."""
    return random_cell(bc, n, 1.4, seed, 0.95)


@pytest.mark.parametrize("bc", BCS)
@pytest.mark.parametrize("n", [2, 4, 8])
def test_fire_reaches_tolerance_from_hard_starts(bc, n):
    for seed in range(3):
        cell = hard_start(bc, n, seed)
        steps, fmax, U, ok = minimize(cell, FireParams())
        assert ok, (bc, n, seed, steps, fmax)
        _, F = energy_forces(cell)
        assert np.abs(F[cell.free]).max() < 1e-13
        assert fmax < 1e-13
        # clamped vertices (fxw) never move
        if bc == "fxw":
            assert np.array_equal(cell.verts, hard_start(bc, n, seed).verts)


@pytest.mark.parametrize("bc", BCS)
@pytest.mark.parametrize("n", [2, 6])
def test_list_forces_bitwise_equal_to_potentials(bc, n):
    """The candidate-list force path of FIRE (gathered, vectorized terms, summed in list order,
    `enumjam.fire_terms`) is potentials.forces, bit for bit; pbc N = 2 at phi 1.1 has disks wider
    than half the box (several images per pair, self images), and the sheared pbc cells take the
    off-diagonal lattice terms."""
    for seed in range(4):
        for phi in (0.3, 0.8, 1.1):
            cell = random_cell(bc, n, 1.4, seed, phi)
            if bc == "pbc" and seed % 2:
                cell.affine(np.array([[1.0, 0.37], [0.05, 1.0]]), scale_rest=True)
            x = cell.x
            F1 = np.zeros_like(x)
            F2 = np.zeros_like(x)
            a = forces(x, *cell.kernel_args(), F1)
            b = list_forces(x, *cell.kernel_args(), F2, 0.3)
            assert a == b
            assert np.array_equal(F1, F2)


@pytest.mark.parametrize("bc", BCS)
def test_fire_trajectory_bitwise_equal_to_plain_loop(bc):
    """List, fused loops, free-DOF indexing: the same trajectory as the plain FIRE 2.0 loop."""
    prm = FireParams(max_steps=3000).array()
    for seed in range(2):
        cell = hard_start(bc, 6, seed)
        x1, x2 = cell.x, cell.x
        r1 = fire_minimize(x1, cell.free, *cell.kernel_args(), prm)
        r2 = reference_fire_minimize(x2, cell.free, *cell.kernel_args(), prm)
        assert r1 == r2
        assert np.array_equal(x1, x2)


@pytest.mark.parametrize("bc", BCS)
def test_jam_reproducible(bc):
    a = jam(bc, 4, seed=5)
    b = jam(bc, 4, seed=5)
    assert a.ok and b.ok
    assert np.array_equal(a.cell.x, b.cell.x)
    assert a.n_fire_steps == b.n_fire_steps and a.n_compressions == b.n_compressions
    assert abs(a.pressure - 1e-7) < 1e-4 * 1e-7


def _packings(bc, protocol, seeds):
    """Counter of (phi at target to 1e-6, contact count) over the stable jammed cells."""
    out = Counter()
    for s in seeds:
        r = jam(bc, 4, seed=s, protocol=protocol)
        if not r.ok:
            continue
        net = analyze(r.cell)
        if net.stable:
            out[(round(r.cell.phi(), 6), net.n_contacts)] += 1
    return out


@pytest.mark.parametrize("bc", BCS)
def test_paper_and_fast_protocols_reach_the_same_packings(bc):
    """Distinct N=4 packings (phi at target to 1e-6 plus contact count) of both protocols.

    Over 60 seeds each: every packing found at least 3 times by one protocol is found by the
    other (frequencies differ between protocols, docs/model.md; a packing seen once or twice in 60 may
    be missed by chance), and at most one rare packing is missing from either side.
    """
    seeds = range(60)
    paper = _packings(bc, "paper", seeds)
    fast = _packings(bc, "fast", seeds)
    for a, b in ((paper, fast), (fast, paper)):
        for key, count in a.items():
            if count >= 3:
                assert key in b, (key, sorted(paper.items()), sorted(fast.items()))
    assert len(set(paper) ^ set(fast)) <= 1, (sorted(paper.items()), sorted(fast.items()))


def _flw_start(n, seed):
    """A jammed flw cell, compressed by 1 % and perturbed: a minimization with a definite answer."""
    cell = jam("flw", n, seed=seed).cell
    cell.affine(np.eye(2) * 1.01 ** -0.5, scale_rest=True)
    rng = np.random.default_rng(seed)
    cell.set_x(cell.x + rng.normal(0.0, 1e-3, cell.x.shape) * cell.free)
    return cell


def test_vertex_mass_changes_the_path_not_the_minimum():
    """Masses change FIRE's dynamics, not the fixed points: from the same start near a minimum,
    vertex masses 1 and 3 reach force balance at the same state (energy and every distance between
    non-rattler bodies: a free-standing flw cell may end translated or rotated as a whole)."""
    for seed in range(3):
        a, b = _flw_start(8, seed), _flw_start(8, seed)
        sa, fa, Ua, oka = minimize(a, FireParams(ftol=1e-12))
        sb, fb, Ub, okb = minimize(b, FireParams(ftol=1e-12, vertex_mass=3.0))
        assert oka and okb and fa < 1e-12 and fb < 1e-12
        assert sa != sb                                  # a different trajectory ...
        assert abs(Ua - Ub) <= 1e-9 * Ua                 # ... to the same minimum
        keep = [j for j in range(a.n + a.nv) if j not in analyze(a).rattlers]   # rattlers float
        pa, pb = a.x.reshape(-1, 2)[keep], b.x.reshape(-1, 2)[keep]
        da = np.linalg.norm(pa[:, None] - pa[None], axis=2)
        db = np.linalg.norm(pb[:, None] - pb[None], axis=2)
        assert np.abs(da - db).max() < 1e-6


def test_vertex_mass_one_is_the_unit_mass_loop():
    """vertex_mass = 1 is bitwise the plain unit-mass reference loop (flw: vertices are free)."""
    cell = _flw_start(8, 0)
    x1, x2 = cell.x, cell.x
    prm = FireParams(ftol=1e-12, vertex_mass=1.0).array()
    assert fire_minimize(x1, cell.free, *cell.kernel_args(), prm) == \
        reference_fire_minimize(x2, cell.free, *cell.kernel_args(), prm)
    assert np.array_equal(x1, x2)
