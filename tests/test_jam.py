"""The jamming-onset protocol against geometry it must reproduce."""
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


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_jam_is_reproducible_and_reaches_target(bc):
    a = jam(bc, 4, seed=11)
    b = jam(bc, 4, seed=11)
    assert a.ok and b.ok
    assert np.array_equal(a.cell.x, b.cell.x)
    assert abs(a.pressure - 1e-7) < 1e-4 * 1e-7
    assert abs(pressure(a.cell) - a.pressure) < 1e-4 * 1e-7


def test_a_rattler_resting_at_the_residual_level_is_not_a_load_bearing_chain():
    """pbc N=8 seed 19: disk 1 is a rattler touching two neighbours with overlaps ~5e-14 (the FIRE
    residual), six orders below the contact overlaps; the full Hessian, rattler included, is positive
    definite, so this is a mechanically stable packing with a rattler, not a rejected chain."""
    from enumjam import potentials as P
    from enumjam.contacts import complement, rigid_modes

    cell = jam("pbc", 8, seed=19).cell
    net = analyze(cell)
    assert 1 in net.rattlers and net.loaded_rattlers == [] and net.stable
    H = P.hessian(cell)
    B = complement(rigid_modes(cell, cell.free.copy()), len(H))
    assert np.linalg.eigvalsh(B.T @ H @ B)[0] > 1e-3
