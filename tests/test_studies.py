"""The sampling studies of studies/ (seed agreement, unreached classes, compression grid): their input
checks and one property each that their numbers rest on."""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

import numpy as np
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
    ("discovery_curves", ["--points", "0"]),
    ("discovery_curves", ["--out", "curves.txt"]),
    ("rattler_contacts", ["--seeds", "0"]),
    ("rattler_contacts", ["--n", "0"]),
    ("discovery_rates", ["--samples", "3"]),
    ("discovery_budget", ["--seeds", "0"]),
    ("discovery_budget", ["--n", "5"]),
    ("discovery_budget", ["--dt-start", "0"]),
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


@pytest.mark.parametrize("bc, n", [("pbc", 6), ("fxw", 4), ("flw", 8)])
def test_a_discovery_curve_ends_at_the_catalogs_own_completeness(study, bc, n):
    """Replaying a committed discovery log sample by sample ends where the catalog's own completeness
    (built from the same log by `catalog.build`, another code path) stands: accepted samples, packings,
    singletons, Good-Turing, and the paper classes discovery reached.  Along the way the packings and
    the paper classes reached never decrease, and the paper classes are among the packings."""
    from enumjam import catalog as C
    from enumjam.logs import RUN_OPTIONS, discovery_classes

    dc = study("discovery_curves")
    path = STUDIES.parent / "catalog" / bc / f"N{n}.json"
    cat = C.load(path)
    classes, _ = discovery_classes(C.discover_log_path(path), {k: cat[k] for k in RUN_OPTIONS})
    cv = dc.curve(cat, classes, points=30)
    comp = cat["completeness"]
    end = cv[-1]
    assert end["samples"] == sum(e["discover_count"] for e in cat["packings"])
    assert (end["classes"], end["singletons"]) == (comp["classes"], comp["singletons"])
    assert end["good_turing_unseen"] == pytest.approx(comp["good_turing_unseen"], rel=1e-12, abs=0)
    n_paper = sum(1 for e in cat["packings"] if e["count"] > 0)
    assert end["paper_reached"] == n_paper - len(comp["paper_classes_not_reached_by_discovery"])
    for a, b in zip(cv, cv[1:]):
        assert a["samples"] < b["samples"] and a["classes"] <= b["classes"] and a["paper_reached"] <= b["paper_reached"]
    assert all(p["paper_reached"] <= p["classes"] for p in cv)


def test_the_curves_forecasts_start_at_the_pass_and_cross_the_bound_where_the_forecasts_say(study, incomplete_pass):
    """The figure's forecast curves of an incomplete pass (pbc N = 10 at its first 10^6 samples): the
    coverage extrapolation starts at the pass's Good-Turing estimate (times A ~ 1) and the power law at
    its fitted line, both fall, and each ends just below 1e-5 at the samples its forecast names; a
    complete pass (fxw N = 8) has none."""
    from enumjam import catalog as C

    dc = study("discovery_curves")
    for path, has in ((incomplete_pass, True), (STUDIES.parent / "catalog" / "fxw" / "N8.json", False)):
        cat = C.load(path)
        fc = dc.forecasts(cat, C.pass_classes(path, cat)[0])
        assert bool(fc) == has
        if not has:
            continue
        gt = cat["completeness"]["good_turing_unseen"]
        for kind, (xs, ys) in fc.items():
            assert (np.diff(xs) > 0).all() and (np.diff(ys) < 0).all()
            assert ys[-1] < C.COMPLETE_P0 < ys[-2] and abs(ys[0] / gt - 1) < 0.2
        assert fc["coverage"][0][-1] == pytest.approx(C.samples_to_complete(
            [e["discover_count"] for e in cat["packings"]], cat["discover_samples"]))


def test_a_discovery_curve_counts_a_repaired_class_in_the_class_it_was_repaired_into(study):
    """Class 3 repaired into 1 counts as 1; rejected (-1), failed (-2) and unlisted classes are not
    accepted samples."""
    dc = study("discovery_curves")
    cat = {"packings": [{"id": 1, "count": 1}, {"id": 2, "count": 0}], "repaired": [{"id": 3, "into": 1}]}
    cv = dc.curve(cat, [1, 3, -1, 2, -2, 5], points=5)
    assert cv[-1]["samples"] == 3 and cv[-1]["classes"] == 2 and cv[-1]["singletons"] == 1
    assert cv[-1]["paper_reached"] == 1


def test_the_rattler_study_finds_the_state_a_rattler_propped(study):
    """The study's comparison flags a state whose verdict depends on the rattlers' contacts: fxw N = 8
    seed 982090 (discovery search of sampler version 6) is stable with rattler 0's residual touch counted
    and unstable without it; pbc N = 8 seed 19 (a rattler resting on two disks) keeps its verdict."""
    rc = study("rattler_contacts")
    fxw = rc.compare("fxw", 8, "discover", [982090], version=6)
    assert fxw["touching"] == 1 and [s for s, *_ in fxw["changed"]] == [982090]
    seed, old, new = fxw["changed"][0]
    assert old > 0 > new
    pbc = rc.compare("pbc", 8, "paper", [19])
    assert pbc["states"] == pbc["touching"] == 1 and pbc["changed"] == []


def test_the_rates_table_backtests_each_pass_from_its_own_log(study):
    """studies/discovery_rates.py over the committed catalogs: the backtests' predicted values are the
    Chao-Jost formula and the power law through the Good-Turing curve on the first half of the pass's
    accepted samples, recomputed here from the log file itself (line i + 2 is sample i's class;
    negative: rejected or failed; the catalog's verdicts applied), and a pass whose Good-Turing estimate
    is below the bound gets no forecast."""
    import json

    from enumjam import catalog as C

    rates = study("discovery_rates")
    checked = 0
    for path in rates.catalog_paths():
        cat = C.load(path)
        r = rates.row(path, cat)
        if r is None:
            continue
        need, law, coverage, power = r[-4:]
        if cat["completeness"]["good_turing_unseen"] < C.COMPLETE_P0:
            assert need == law == "-"
        if coverage == "-":
            continue
        lines = C.discover_log_path(path).read_text().splitlines()
        assert json.loads(lines[0])["type"] == "meta"
        classes = [int(x) for x in lines[1:]]
        acc = C.accepted_classes(cat, classes)
        assert len(acc) == sum(e["discover_count"] for e in cat["packings"])
        counts = {}
        for c in acc[:len(acc) // 2]:
            counts[c] = counts.get(c, 0) + 1
        n = sum(counts.values())
        f1 = sum(1 for v in counts.values() if v == 1)
        f2 = sum(1 for v in counts.values() if v == 2)
        A = (n - 1) * f1 / ((n - 1) * f1 + 2 * f2)
        m = len(acc) - n
        assert coverage.split(" / ")[0] == f"{f1 / n * A ** (m + 1):.1e}"
        # the power law through the Good-Turing curve of the first half of the accepted samples
        half = np.array(acc[:len(acc) // 2])
        ks = np.unique(np.geomspace(len(half) / 2, len(half), 40).astype(int))
        gt = [sum(1 for v in np.bincount(half[:k]) if v == 1) / k for k in ks]
        b, a = np.polyfit(np.log(ks), np.log(gt), 1)
        assert power.split(" / ")[0] == f"{np.exp(a) * len(acc) ** b:.1e}"
        checked += 1
    assert checked >= 2


def test_the_statistics_refit_reproduces_the_companions_lambda_against_the_total_pressure(study, tmp_path):
    """flw under fixed rest lengths: `enumjam analyze` fits G(theta, p) = G0 + lambda p against the total
    pressure (granular + springs), which differs from the target pressures by O(1); the statistics
    study's own refit over the same usable points, from the companion's G, gives the companion's lambda
    to rounding.  Refitting against the targets instead is off by tens of per cent, so the test tells
    the two abscissae apart."""
    import json

    import numpy as np

    from enumjam.cli import main
    from enumjam.library import resolve
    from enumjam.mechanics.compression import fit_lambda, usable_pressures

    out = tmp_path / "flw2.json"
    assert main(["analyze", "--catalog", str(resolve("flw/N2")), "--out", str(out), "--theta-steps", "4",
                 "--pressures", "1e-7:1e-3:3", "--rest", "fixed"]) == 0
    doc = json.loads(out.read_text())
    stats = study("catalog_statistics")
    for pack in doc["packings"]:
        assert pack["pressure_kind"] == "total"
        r = stats.summarize_packing(doc, pack)
        assert r["refit_full_err"] < 1e-10
        use = usable_pressures(pack)
        _, wrong, _ = fit_lambda(pack["pressures"], pack["G"], use)
        lam = np.asarray(pack["lambda"])
        assert np.abs(wrong - lam).max() > 1e-2 * np.abs(lam).max()


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_the_budget_phases_add_up_to_the_search(study, bc):
    """Every trial of a traced search is given to exactly one phase: the phases' trials and FIRE steps
    add up to the search's own counts (`JamResult`), and the last trial is the final phase."""
    budget = study("discovery_budget").budget
    for seed in (0, 1):
        b = budget(bc, 4, seed)
        assert sum(t for t, _ in b["phases"].values()) == b["trials"]
        assert sum(s for _, s in b["phases"].values()) == b["steps"] > 0
        assert b["phases"]["final"][0] == 1 and b["status"] == 0


def test_the_budget_dt_start_reaches_fire(study):
    """--dt-start is FIRE's first step of every trial: the sampler's own 0.05 is the default search step
    for step, and a larger start changes the trials' FIRE step counts."""
    budget = study("discovery_budget").budget
    from enumjam.fire import FireParams

    assert budget("pbc", 4, 3, dt_start=FireParams().dt_start) == budget("pbc", 4, 3)
    assert budget("pbc", 4, 3, dt_start=0.5)["phases"] != budget("pbc", 4, 3)["phases"]
