"""phi_J of a periodic cell in mpmath does not depend on the float64 rounding of the box area."""
import mpmath as mp

from enumjam.protocols import jam, jam_cell
from enumjam.refine import jamming_point


def test_pbc_jamming_point_is_independent_of_the_box_scale():
    # the same packing reached in two boxes of different size (the paper protocol shrinks the box, the
    # re-jam below starts from the jammed state scaled by 7/5): phi_J is scale invariant, so the two
    # mpmath values agree far beyond float64 only if the box area is taken exactly, not as a rounded det
    a = jam("pbc", 4, 1.4, 3).cell
    b = a.copy()
    b.lattice = b.lattice * 1.4
    b.set_x(b.x * 1.4)
    jam_cell(b, p_target=1e-7)
    pa, pb = jamming_point(a, dps=50), jamming_point(b, dps=50)
    assert abs(pa - pb) < mp.mpf(10) ** -35
