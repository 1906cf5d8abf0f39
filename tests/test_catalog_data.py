"""The committed catalog: every entry is a mechanically stable packing that its seed reproduces.

These tests read catalog/<bc>/N<n>.json instead of regenerating them.
"""
from pathlib import Path

import mpmath as mp
import numpy as np
import pytest
from enumjam.analytic.maxwell import n_dof, stability

from enumjam import catalog as C
from enumjam.contacts import analyze
from enumjam.criterion import evaluation_floor
from enumjam.potentials import energy_forces, pressure
from enumjam.protocols import jam
from enumjam.refine import phi_j_float, refine

ROOT = Path(__file__).resolve().parent.parent / "catalog"
FILES = sorted(p for p in ROOT.glob("*/N*.json"))


def test_small_catalogs_are_committed():
    for bc in ("pbc", "fxw", "flw"):
        for n in (2, 4):
            assert (ROOT / bc / f"N{n}.json").is_file()


def _recount(classes, cat) -> tuple:
    """Samples per class id from a raw list of logged classes, with the file's verdicts applied: a repaired
    class counts in the class it was repaired into, a class shown not to be a packing is rejected (-1)."""
    into = {r["id"]: r["into"] for r in cat.get("repaired", [])}
    into.update({r["id"]: -1 for r in cat.get("not_packings", [])})
    counts = {}
    for c in classes:
        c = into.get(c, c)
        counts[c] = counts.get(c, 0) + 1
    return counts


@pytest.mark.parametrize("path", FILES, ids=[f"{p.parent.name}-{p.stem}" for p in FILES])
def test_the_files_counts_are_its_sample_logs(path):
    """Every count of a catalog file, recounted from its sample logs line by line (not from the file):
    ``count`` from N<n>.log.jsonl (one line per paper sample), ``discover_count`` from N<n>.discover.log
    (one class per line), rejected (-1) and failed (-2) samples likewise, and the unverified classes'
    samples apart.  The loader checks that the file adds up; this checks that it adds up to its logs."""
    import json

    cat = C.load(path)
    unverified = {u["id"]: u for u in cat.get("unverified", [])}
    paper = {}
    for line in path.with_name(path.stem + ".log.jsonl").read_text().splitlines():
        rec = json.loads(line)
        if rec.get("type") == "sample" and rec["i"] < cat["samples"]:
            paper[rec["i"]] = rec["class"]
    passes = [(paper.values(), "count", "rejected", "failed", cat["samples"])]
    if "discover_samples" in cat:
        lines = C.discover_log_path(path).read_text().splitlines()
        assert json.loads(lines[0])["type"] == "meta"
        passes.append(([int(x) for x in lines[1:]], "discover_count", "discover_rejected", "discover_failed",
                       cat["discover_samples"]))
    for classes, key, rej, fail, total in passes:
        counts = _recount(classes, cat)
        assert sum(counts.values()) == total
        assert counts.get(-1, 0) == cat[rej] and counts.get(-2, 0) == cat[fail]
        for e in cat["packings"]:
            assert counts.get(e["id"], 0) == e[key], (key, e["id"])
        for i, u in unverified.items():
            assert counts.get(i, 0) == u.get(key, 0), (key, i)


@pytest.mark.parametrize("path", FILES, ids=[f"{p.parent.name}-{p.stem}" for p in FILES])
def test_entries_are_consistent_stable_packings(path):
    cat = C.load(path)
    for u in cat.get("unverified", []):          # listed apart, each with its seed and the reason
        assert u["reason"] and isinstance(u["seed"], int) and u["count"] + u.get("discover_count", 0) >= 1
    ids = {e["id"] for e in cat["packings"]}
    for r in cat.get("repaired", []):            # repaired into a listed packing, its samples counted there
        assert r["reason"] and r["into"] in ids and r["id"] not in ids and isinstance(r["seed"], int)
    if "discover_samples" in cat:
        archived = C.archived_discovery(path)    # earlier samplers' passes, kept beside the file
        for k, classes in archived.items():
            assert cat["discover_archived"][k]["samples"] == len(classes)
            assert all(e[f"discover_{k}_count"] == classes.count(e["id"]) for e in cat["packings"])
    assert cat["samples"] >= min(cat["samples_requested"], 1)
    for e in cat["packings"]:
        n_prime = cat["n"] - e["n_rattlers"]
        assert e["n_dof"] == n_dof(cat["bc"], n_prime)
        assert e["stability"] == stability(cat["bc"], n_prime, e["n_contacts"])
        cell = C.entry_cell(cat, e["id"])
        net = analyze(cell)
        if not mp.mpf(e["phi_J"]) < mp.mpf(e["phi_at_target"]):
            # only a flw ring (free, so its polygon area is not set by the compression) can have phi
            # falling with p along a packing's family: then phi_J lies where that family's line points
            assert cat["bc"] == "flw"
            a, b = refine(cell, cat["p_target"], net=net), refine(cell, 2 * cat["p_target"], net=net)
            assert a.network_ok and b.network_ok and b.phi < a.phi
            gap = float(mp.mpf(e["phi_J"]) - mp.mpf(e["phi_at_target"]))
            assert gap == pytest.approx(a.phi - b.phi, rel=1e-3)
        # the stored representative is the packing: same contacts, stable, in force balance at p_t
        assert net.stable and net.n_contacts == e["n_contacts"] and sorted(net.rattlers) == e["rattlers"]
        assert cell.encloses_disks()
        assert pressure(cell) == pytest.approx(cat["p_target"], rel=1e-9)
        # every free DOF in balance to the float64 evaluation of its rounded coordinates, rattlers too
        # (they touch nothing, so they press on no neighbour)
        _, F = energy_forces(cell)
        assert np.all(np.abs(F[cell.free]) <= evaluation_floor(cell)[cell.free])
        assert float(mp.mpf(e["phi_at_target"])) == pytest.approx(cell.phi(), rel=1e-14)


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_two_disk_cells_have_one_packing(bc):
    """The paper: for N = 2 there is one distinct jammed cell in each boundary."""
    cat = C.load(ROOT / bc / "N2.json")
    assert len(cat["packings"]) == 1


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_entries_reproduce_from_their_seed(bc):
    cat = C.load(ROOT / bc / "N4.json")
    for e in cat["packings"][:3]:
        res = jam(bc, cat["n"], cat["ratio"], e["seed"], cat["p_target"], cat["eps_pb"], cat["eps_bb"],
                  e.get("seed_protocol", cat["protocol"]))
        net = analyze(res.cell)
        assert net.stable and net.n_contacts == e["n_contacts"]
        assert phi_j_float(res.cell, cat["p_target"], net=net) == pytest.approx(float(mp.mpf(e["phi_J"])),
                                                                                 rel=1e-11)


@pytest.mark.parametrize("path", FILES, ids=[f"{p.parent.name}-{p.stem}" for p in FILES])
def test_packings_only_discovery_found_reproduce_with_the_sampler_that_found_them(path):
    """A packing first found by a discovery pass names the sampler version that found it (``seed_version``:
    samplers change between versions, so the current one need not reach it from that seed); one discovery
    sample of that version from its seed is that packing (same contact count, stable, phi_J to the
    classifier's tolerance)."""
    from enumjam.classify import PHI_RTOL
    from enumjam.sampling import HYPO_RTOL

    cat = C.load(path)
    found = [e for e in cat["packings"] if e.get("seed_protocol") == "discover"][:3]
    if not found:
        pytest.skip("no packing of this catalog was first found by discovery")
    for e in found:
        assert isinstance(e.get("seed_version"), int), e["id"]
        res = jam(cat["bc"], cat["n"], cat["ratio"], e["seed"], cat["p_target"], cat["eps_pb"], cat["eps_bb"],
                  "discover", version=e["seed_version"])
        net = analyze(res.cell)
        assert res.ok and net.stable and net.n_contacts == e["n_contacts"], e["id"]
        tol = HYPO_RTOL if e["stability"] == "hypostatic" else PHI_RTOL
        assert phi_j_float(res.cell, cat["p_target"], net=net) == pytest.approx(float(mp.mpf(e["phi_J"])), rel=tol)


DISCOVERED = [p for p in FILES if int(p.stem[1:]) <= 4 and C.load(p).get("discover_samples", 0) >= 100_000]


@pytest.mark.parametrize("path", DISCOVERED, ids=[f"{p.parent.name}-{p.stem}" for p in DISCOVERED])
def test_discovery_finds_exactly_the_paper_classes(path):
    """N <= 4 with a finished discovery pass (>= 10^5 samples): the discovery protocol found every class
    of the paper pass (10^4 samples) and no other."""
    cat = C.load(path)
    paper = {e["id"] for e in cat["packings"] if e["count"] > 0}
    found = {e["id"] for e in cat["packings"] if e["discover_count"] > 0}
    assert found == paper


# The paper's published N = 4 results (Results, "Jammed configurations" and "Contact Number"): an
# external reference, not a number enumjam computed.  (N', N_c) of every distinct packing.
PAPER_N4 = {
    "pbc": [(4, 7), (4, 8), (4, 9)],
    "fxw": [(4, 9)] * 4 + [(3, 7), (2, 5)],
    "flw": [(4, 9)] * 5 + [(4, 13), (3, 7)],
}


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_n4_packings_match_the_paper(bc):
    cat = C.load(ROOT / bc / "N4.json")
    found = sorted((cat["n"] - e["n_rattlers"], e["n_contacts"]) for e in cat["packings"])
    assert found == sorted(PAPER_N4[bc])


def test_a_sample_held_by_residual_contacts_is_repaired_into_its_packing():
    """flw N = 8 seed 3527: FIRE ends with disks 0-3 touching each other and the walls by overlaps at
    its residual (~1e-13, the load-bearing contacts ~1e-7), so they pass the spanning test and the
    sample's network has 17 contacts and no rattler; refined with that network held, those contacts
    pull.  The catalog lists the class as repaired into the packing it is; independently, the jammed
    state refined with its own network relaxed (the weak contacts opened) is that packing: same graph,
    same phi_J."""
    from enumjam.classify import graph_from_edges, same_graph
    from enumjam.sampling import contact_graph

    cat = C.load(ROOT / "flw" / "N8.json")
    rep = {r["seed"]: r for r in cat.get("repaired", [])}
    assert 3527 in rep
    target = next(e for e in cat["packings"] if e["id"] == rep[3527]["into"])
    cell = jam("flw", 8, seed=3527).cell
    net = analyze(cell)
    assert net.stable and not net.rattlers and net.n_contacts == 17
    first = refine(cell, cat["p_target"], net=net)
    assert not first.network_ok                  # the held network does not survive refinement
    relaxed = analyze(first.cell)
    second = refine(first.cell, cat["p_target"], net=relaxed)
    assert second.converged and second.network_ok and analyze(second.cell).stable
    assert sorted(relaxed.rattlers) == [0, 1, 2, 3] and relaxed.n_contacts == target["n_contacts"]
    G = contact_graph(second.cell, relaxed)
    H = graph_from_edges(cat["n"], target["labels"], target["graph"], True)
    assert same_graph(G, H)
    assert phi_j_float(second.cell, cat["p_target"], net=relaxed) == pytest.approx(float(target["phi_J"]), rel=1e-6)


def test_a_sample_propped_by_a_rattler_is_counted_in_the_class_its_seed_reaches():
    """fxw N = 8 seed 982090 (discovery sampler version 6): the search ended on a ring of four disks
    (8 contacts, hypostatic) whose unstable mode a rattler's residual touch hid from the stability test of
    the time.  The catalog lists that class as repaired, into the class the seed reaches under the
    current test (which leaves rattlers' contacts out, so the sampler restarts past the ring);
    independently, the seed sampled again is that packing: stable, same graph, same phi_J."""
    from enumjam.classify import graph_from_edges, same_graph
    from enumjam.sampling import contact_graph

    cat = C.load(ROOT / "fxw" / "N8.json")
    rep = {r["seed"]: r for r in cat.get("repaired", [])}
    assert 982090 in rep and not any(u["seed"] == 982090 for u in cat.get("unverified", []))
    target = next(e for e in cat["packings"] if e["id"] == rep[982090]["into"])
    cell = jam("fxw", 8, seed=982090, protocol="discover", version=6).cell
    net = analyze(cell)
    assert net.stable and net.n_contacts == target["n_contacts"] and net.n_rattlers == target["n_rattlers"]
    rf = refine(cell, cat["p_target"], net=net)
    assert rf.converged and rf.network_ok
    H = graph_from_edges(cat["n"], target["labels"], target["graph"], True)
    assert same_graph(contact_graph(rf.cell, net), H)
    assert phi_j_float(rf.cell, cat["p_target"], net=net) == pytest.approx(float(target["phi_J"]), rel=1e-9)


def test_chains_braced_by_residual_touches_are_not_a_packing():
    """fxw N = 8 seed 1518722 (discovery sampler version 6): the sample's network has 17 contacts and
    passes the stability test, but several of them are touches at the FIRE residual overlap (below 1e-12,
    the loaded contacts ~1e-8..1e-6).  Refined with the network held, the touches carry no force, and
    the contacts that do carry it leave every disk a rattler with some of them loaded: chains of disks
    between the walls.  The catalog lists the class under ``not_packings`` and counts its sample as
    rejected."""
    from enumjam import potentials as P
    from enumjam.potentials.law import overlap

    cat = C.load(ROOT / "fxw" / "N8.json")
    assert 1518722 in {r["seed"] for r in cat.get("not_packings", [])}
    assert 1518722 not in {e["seed"] for e in cat["packings"]} | {u["seed"] for u in cat["unverified"]}
    cell = jam("fxw", 8, seed=1518722, protocol="discover", version=6).cell
    net = analyze(cell)
    assert net.stable and not net.rattlers

    def overlaps(c):
        it = P.interactions(c, 0.0)
        return np.concatenate([overlap(np.hypot(g[:, 0], g[:, 1]), g[:, 2]) for g in (it.pp_geo, it.pb_geo)])

    ov = overlaps(cell)
    touches = int((ov < 1e-12).sum())
    assert len(ov) == net.n_contacts and touches >= 3 and np.median(ov) > 1e-9
    rf = refine(cell, cat["p_target"], net=net)
    assert rf.converged
    after = analyze(rf.cell)
    assert len(after.rattlers) == cat["n"] and after.loaded_rattlers and not after.stable
    held = overlaps(rf.cell)
    assert (held > 1e-12).sum() == net.n_contacts - touches     # the loaded contacts stay, the touches carry nothing
    reason = next(r for r in cat["not_packings"] if r["seed"] == 1518722)["reason"]
    assert f"the other {touches} are touches" in reason
