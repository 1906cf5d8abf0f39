"""The sampling studies of studies/ (seed agreement, unreached classes): their input checks and one
property each that their numbers rest on."""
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
