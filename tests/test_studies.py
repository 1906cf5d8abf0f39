"""The sampling studies of studies/ (seed agreement, unreached classes, compression grid): their input
checks and one property each that their numbers rest on."""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

STUDIES = Path(__file__).resolve().parents[1] / "studies"


@pytest.fixture(scope="module")
def study():
    sys.path.insert(0, str(STUDIES))
    try:
        yield importlib.import_module
    finally:
        sys.path.remove(str(STUDIES))


@pytest.mark.parametrize("name, argv", [
    ("seed_agreement", ["--bc", "flw", "--n", "4", "--vertex-mass", "0"]),
    ("seed_agreement", ["--bc", "flw", "--n", "4", "--version", "99"]),
    ("seed_agreement", ["--bc", "pbc", "--n", "5"]),
    ("unreached_classes", ["--bc", "pbc", "--n", "8", "--variant", "fxw-v5"]),
    ("unreached_classes", ["--bc", "pbc", "--n", "8", "--samples", "0"]),
    ("compression_grid", ["--bc", "fxw", "--n", "4", "--shift", "1.0"]),
    ("compression_grid", ["--bc", "fxw", "--n", "3"]),
])
def test_a_study_refuses_bad_input_in_one_line(study, capsys, name, argv):
    assert study(name).main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"{name}.py:")


def test_the_vertex_mass_changes_nothing_where_the_vertices_are_clamped(study):
    """A fixed-wall cell has no free vertex: a search with wall vertices of mass 3 is the search with
    mass 1, step for step (the mass divides only free vertex velocities)."""
    agreement = study("seed_agreement").agreement
    one = agreement("fxw", 4, 4, None, None, 1.0)
    three = agreement("fxw", 4, 4, None, None, 3.0)
    for key in ("seeds", "same", "lost", "steps"):
        assert one[key] == three[key]
    assert one["same"] + one["lost"] <= one["seeds"] == 4


def test_the_vertex_mass_changes_the_path_of_a_flexible_ring(study):
    """The same search with free vertices of mass 3 takes another path (FIRE step counts differ), so the
    test above is not vacuous."""
    agreement = study("seed_agreement").agreement
    assert agreement("flw", 4, 3, None, None, 1.0)["steps"] != agreement("flw", 4, 3, None, None, 3.0)["steps"]


def test_the_unshifted_grid_is_the_paper_protocol_and_the_split_probability_is_binomial(study):
    """Shift 0 of the compression-grid study is the paper protocol: from the paper pass's seeds it ends in
    the classes the paper log records.  Its split probability is the two-sided binomial tail at 1/2."""
    import math

    grid = study("compression_grid")
    r = grid.run("fxw", 4, 6, 0, [0.0], progress=False)
    assert r["ends"][0.0] == [r["paper"][s] for s in range(6)]
    assert grid.split_p(5, 0) == grid.split_p(0, 5) == 2 / 32
    assert grid.split_p(3, 3) == 1.0 and grid.split_p(0, 0) == 1.0
    assert math.isclose(grid.split_p(1, 9), 2 * (1 + 10) / 1024)
    assert grid.split_p(1500, 1500) == 1.0 and 0.0 <= grid.split_p(1000, 1400) < 1e-9   # past 2.0 ** 1024
