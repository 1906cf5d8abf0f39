"""The discovery protocol: it reaches the paper's packings, by a shorter route, and extends catalogs safely."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from enumjam import catalog as C
from enumjam.classify import contact_graph, same_graph
from enumjam.contacts import analyze
from enumjam.discover import discover_cell
from enumjam.fire import FireParams
from enumjam.potentials import pressure
from enumjam.protocols import jam, jam_cell
from enumjam.refine import phi_j_float
from enumjam.sampling import enumerate_packings

CATALOG = Path(__file__).resolve().parents[1] / "catalog"
BCS = ("pbc", "fxw", "flw")


@pytest.mark.parametrize("bc", BCS)
def test_discovered_states_are_packings_at_the_target(bc):
    """Every accepted state is a FIRE minimum (max |F_free| < ftol) inside the pressure band, and its
    pressure recomputed from scratch (potentials.pressure) is the one the loop reports."""
    ftol = FireParams().ftol
    for seed in range(4):
        r = jam(bc, 6, seed=seed, protocol="discover")
        assert r.ok, (seed, r.status)
        assert abs(r.pressure - 1e-7) < 1e-4 * 1e-7
        assert r.max_force < ftol
        assert pressure(r.cell) == pytest.approx(r.pressure, rel=1e-9)
        assert r.seconds > 0


@pytest.mark.parametrize("bc", ("pbc", "fxw"))
def test_secant_gives_the_ladders_packing_where_the_network_holds(bc):
    """From one state just below onset (a discovered packing decompressed by 2e-4 in ln phi: every
    contact opens, the network is held on recompression), the paper's restore-and-halve ladder and the
    discovery secant reach the same packing: same contact graph and phi_J to 1e-9."""
    res = jam(bc, 6, seed=1, protocol="discover")
    start = res.cell.copy()
    start.affine(np.eye(2) * np.exp(0.5 * 2e-4), scale_rest=True)
    a, b = start.copy(), start.copy()
    ra = jam_cell(a, dphi=2e-5)                 # the ladder, from below
    rb = discover_cell(b, dq0=2e-5)             # growth, bracket and secant
    assert ra.ok and rb.ok
    na, nb = analyze(ra.cell), analyze(rb.cell)
    assert na.stable and nb.stable
    assert same_graph(contact_graph(ra.cell, na), contact_graph(rb.cell, nb))
    assert phi_j_float(ra.cell, net=na) == pytest.approx(phi_j_float(rb.cell, net=nb), rel=1e-9)
    assert rb.n_fire_steps < ra.n_fire_steps


def _copy_catalog(bc, n, tmp_path):
    """The committed paper pass of (bc, n) in a scratch folder: its resume log, and the catalog file
    rebuilt from that log alone (the committed file also records a discovery pass, whose log is not
    copied: a catalog that claims a pass without its log is refused as a target, rightly)."""
    d = tmp_path / bc
    d.mkdir()
    shutil.copy(CATALOG / bc / f"N{n}.log.jsonl", d / f"N{n}.log.jsonl")
    committed = json.loads((CATALOG / bc / f"N{n}.json").read_text())
    meta = json.loads((d / f"N{n}.log.jsonl").read_text().splitlines()[0])
    meta.pop("type", None)
    log = C.ResumeLog(d / f"N{n}.log.jsonl", meta)
    C.atomic_write_json(d / f"N{n}.json", C.build(meta, log.classes, log.samples, committed["samples"]))
    log.close()
    return d / f"N{n}.json"


@pytest.mark.parametrize("bc", BCS)
def test_discovery_at_n4_finds_only_the_paper_classes(bc, tmp_path):
    """A discovery pass over a committed paper catalog (10^4 paper samples) finds no class the paper
    protocol did not find, keeps every id and count of the paper pass, and hits the common classes."""
    out = _copy_catalog(bc, 4, tmp_path)
    paper = C.load(out)
    cat = enumerate_packings(bc, 4, 150, out, protocol="discover", progress=False)
    old = {e["id"]: e["count"] for e in paper["packings"]}
    new = {e["id"]: (e["count"], e["discover_count"]) for e in cat["packings"]}
    assert set(new) == set(old)                                  # nothing new, nothing lost
    assert all(new[i][0] == old[i] for i in old)                 # paper counts kept
    assert sum(d for _, d in new.values()) + cat["discover_rejected"] + cat["discover_failed"] == 150
    common = [i for i in old if old[i] > 0.1 * paper["samples"]]
    assert all(new[i][1] > 0 for i in common)


def test_extending_a_catalog_by_discovery_keeps_ids_and_counts(tmp_path):
    """Paper pass, then a discovery pass that finds new classes: every paper id, count, phi_J and seed
    is kept; new classes get the next ids with count 0; the compact log costs a few bytes a sample; a
    resumed discovery pass equals an uninterrupted one."""
    out = tmp_path / "a" / "N6.json"
    paper = enumerate_packings("fxw", 6, 30, out, seed=5, progress=False)
    cat = enumerate_packings("fxw", 6, 60, out, seed=5, protocol="discover", progress=False)
    before = {e["id"]: e for e in paper["packings"]}
    after = {e["id"]: e for e in cat["packings"]}
    for i, e in before.items():
        assert after[i]["count"] == e["count"]
        assert after[i]["phi_J"] == e["phi_J"] and after[i]["seed"] == e["seed"]
    only = [e for e in cat["packings"] if e["id"] not in before]
    assert only, "60 discovery samples at fxw N=6 find classes 30 paper samples did not"
    assert all(e["count"] == 0 and e["discover_count"] > 0 and e["seed_protocol"] == "discover" for e in only)
    assert min(e["id"] for e in only) > max(before)
    assert cat["samples"] == 30 and cat["discover_samples"] == 60
    log = C.discover_log_path(out)
    body = log.read_text().splitlines()[1:]
    assert len(body) == 60 and log.stat().st_size - len(log.read_text().splitlines()[0]) < 6 * 60
    # the same two passes, the discovery one cut in two
    out2 = tmp_path / "b" / "N6.json"
    enumerate_packings("fxw", 6, 30, out2, seed=5, progress=False)
    enumerate_packings("fxw", 6, 25, out2, seed=5, protocol="discover", progress=False)
    cat2 = enumerate_packings("fxw", 6, 60, out2, seed=5, protocol="discover", progress=False)
    keep = ("id", "count", "discover_count", "phi_J", "seed")
    assert [{k: e[k] for k in keep} for e in cat2["packings"]] == [{k: e[k] for k in keep} for e in cat["packings"]]
    assert cat2["completeness"] == cat["completeness"]


@pytest.mark.parametrize("bc", BCS)
def test_the_candidate_list_kept_across_trials_changes_nothing(bc):
    """Discovery keeps the candidate list when it restores a bracket end the list was not rebuilt
    since (scaled, expansions included); the skin only sets how often the list is rebuilt, so a tiny
    skin (a rebuild almost every step) must give bitwise the same trajectory."""
    from enumjam.discover import discover

    for seed in range(3):
        a = discover(bc, 8, seed=seed, fire=FireParams())
        b = discover(bc, 8, seed=seed, fire=FireParams(skin=1e-3))
        assert (a.status, a.n_fire_steps, a.n_compressions) == (b.status, b.n_fire_steps, b.n_compressions)
        assert np.array_equal(a.cell.x, b.cell.x) and a.pressure == b.pressure


def test_a_ring_closed_around_part_of_the_disks_is_not_a_packing():
    """flw N = 6 seed 12362 (discovery): the ring shrank around one disk and left five outside (phi of
    the polygon 6.97, a "stable isostatic" network of one disk).  Such a state fails (status 6) and is
    never classified; geometrically, moving a disk of a good packing out of its ring is detected."""
    from enumjam.discover import discover, sample
    from enumjam.protocols import ESCAPED
    from enumjam.sampling import process_sample

    r = discover("flw", 6, seed=12362, version=2)          # the search itself, before any restart
    assert r.status == ESCAPED and r.cell.phi() > 1
    assert process_sample("flw", 6, 1.4, 12362, 1.0, 1.0, "discover", 1e-7, version=2)["status"] == "failed"
    # version 3 retakes the lost seed by its fallback: a packing whose ring holds every disk
    res, net, _ = sample("flw", 6, seed=12362, version=3)
    assert res.ok and net.stable and res.cell.encloses_disks()
    good = jam("flw", 6, seed=0)
    assert good.ok and good.cell.encloses_disks()
    out = good.cell.copy()
    out.pos[2] = out.verts.max(axis=0) + 1.0
    assert not out.encloses_disks()


def test_a_ring_closing_around_nothing_stops_instead_of_collapsing():
    """flw N = 6 seed 155131 (discovery): the disks leave the ring and the growth steps go on while
    nothing is loaded; before, ring and disks shrank to one point (rest lengths 4e-292, area 0) and the
    restart divided by zero, which ended a catalog pass.  Unloaded beyond phi = PHI_RUNAWAY the search
    stops: the sample fails, the cell stays finite."""
    from enumjam.sampling import process_sample

    r = jam("flw", 6, seed=155131, protocol="discover", version=2)
    assert not r.ok and r.cell.area() > 0 and r.cell.rest.min() > 0.01
    assert process_sample("flw", 6, 1.4, 155131, 1.0, 1.0, "discover", 1e-7, version=2)["status"] == "failed"


def test_a_discovery_log_of_another_sampler_is_not_resumed(tmp_path):
    """A discovery log records its sampler's version; a pass of another version (one that does not extend
    it) refuses to extend it (its samples come from a different distribution), before any work, and
    leaves every file as it was."""
    from enumjam.discover import SAMPLERS, VERSION

    out = tmp_path / "N4.json"
    enumerate_packings("fxw", 4, 10, out, protocol="discover", progress=False)
    log = C.discover_log_path(out)
    meta, *body = log.read_text().splitlines()
    assert json.loads(meta)["discover_version"] == VERSION["fxw"]
    other = VERSION["fxw"] - 2
    assert SAMPLERS["fxw"][VERSION["fxw"]].get("extends") != other
    old = json.dumps({**json.loads(meta), "discover_version": other}, separators=(",", ":"))
    log.write_text("\n".join([old, *body]) + "\n")
    before = {f.name: f.read_bytes() for f in tmp_path.iterdir() if f.is_file()}
    with pytest.raises(C.EnumjamError, match="version"):
        enumerate_packings("fxw", 4, 20, out, protocol="discover", progress=False)
    assert {f.name: f.read_bytes() for f in tmp_path.iterdir() if f.is_file() and f.name in before} == before


def test_a_lost_discovery_log_is_not_recounted_from_zero(tmp_path):
    """A catalog with discovery counts whose discovery log is gone (and not archived): a new pass would
    recount from sample 0 and replace those counts, so it is refused and the catalog left as it was."""
    out = tmp_path / "N4.json"
    enumerate_packings("pbc", 4, 10, out, protocol="discover", progress=False)
    C.discover_log_path(out).unlink()
    before = out.read_bytes()
    with pytest.raises(C.EnumjamError, match="discovery log"):
        enumerate_packings("pbc", 4, 20, out, protocol="discover", progress=False)
    assert out.read_bytes() == before


def test_an_archived_discovery_pass_keeps_its_packings(tmp_path):
    """The log of an earlier sampler, renamed <stem>.discover-v1.log, is read beside the new pass: every
    packing keeps its samples of that pass (discover_v1_count), a packing only it found stays in the
    catalog, and completeness is the new pass's own."""
    from enumjam.discover import VERSION

    out = tmp_path / "N4.json"
    first = enumerate_packings("fxw", 4, 30, out, protocol="discover", progress=False)
    log = C.discover_log_path(out)
    meta, *body = log.read_text().splitlines()
    old = json.dumps({**json.loads(meta), "discover_version": VERSION["fxw"] - 1}, separators=(",", ":"))
    (tmp_path / "N4.discover-v1.log").write_text("\n".join([old, *body]) + "\n")
    log.unlink()
    cat = enumerate_packings("fxw", 4, 20, out, protocol="discover", progress=False)
    was = {e["id"]: e["discover_count"] for e in first["packings"]}
    assert {e["id"]: e["discover_v1_count"] for e in cat["packings"] if e["id"] in was} == was
    assert cat["discover_samples"] == 20 and cat["discover_archived"]["v1"]["samples"] == 30
    assert cat["completeness"]["good_turing_unseen"] == C.completeness(
        [e["discover_count"] for e in cat["packings"]], 20)["good_turing_unseen"]
    C.check(cat)
    # a packing that only the archived pass found (build from the logs' pieces)
    classes = [dict(e) for e in cat["packings"]]
    lone = max(was)
    doc = C.build({k: cat[k] for k in ("bc", "n", "ratio", "eps_pb", "eps_bb", "protocol", "p_target", "seed")},
                  classes, {}, 0, discover=[c for c in range(lone) for _ in range(2)], n_discover=2 * lone,
                  archived={"v1": [lone]})
    e = next(e for e in doc["packings"] if e["id"] == lone)
    assert (e["count"], e["discover_count"], e["discover_v1_count"]) == (0, 0, 1)
    C.check(doc)


def test_completeness_is_computed_on_the_discovery_samples(tmp_path):
    """With discovery samples the estimates use discover_count; the paper pass's own are kept beside;
    a paper class the discovery pass never reached makes the catalog incomplete whatever the estimate."""
    out = tmp_path / "N4.json"
    enumerate_packings("pbc", 4, 20, out, progress=False)
    cat = enumerate_packings("pbc", 4, 40, out, protocol="discover", progress=False)
    d = [e["discover_count"] for e in cat["packings"]]
    missed = sorted(e["id"] for e in cat["packings"] if e["count"] > 0 and e["discover_count"] == 0)
    est = C.completeness(d, sum(d))
    assert cat["completeness"] == {**est, "paper_classes_not_reached_by_discovery": missed,
                                   "min_discover_samples": 100_000,
                                   "complete": est["complete"] and not missed and sum(d) >= 100_000}
    assert not cat["completeness"]["complete"]          # 40 samples are never enough
    assert cat["completeness_paper"] == C.completeness([e["count"] for e in cat["packings"]], 20)
    json.dumps(cat)


def test_discovery_through_a_dask_local_cluster_equals_serial(tmp_path):
    """The recipe of docs/discovery.md for large N on a cluster, run on a LocalCluster: the discovery
    pass through the dask scheduler gives the serial pass's catalog (every id, count and phi_J)."""
    distributed = pytest.importorskip("distributed")
    kw = {"bc": "pbc", "n": 6, "samples": 24, "seed": 2, "protocol": "discover", "progress": False}
    serial = enumerate_packings(out=tmp_path / "s" / "N6.json", **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dk = enumerate_packings(out=tmp_path / "d" / "N6.json", scheduler=cluster.scheduler_address, **kw)
    keep = ("id", "count", "discover_count", "phi_J", "seed")
    assert [{k: e[k] for k in keep} for e in dk["packings"]] == [{k: e[k] for k in keep} for e in serial["packings"]]


def test_a_collapsed_ring_fails_the_sample_and_is_not_restarted(capsys):
    """flw N = 6 discovery seed 354695: with version 2 of the sampler FIRE runs out of steps while ring and
    disks shrink apart, down to rest lengths and polygon area 0.  The sample fails (its restart used to
    divide by zero and end the pass with a traceback); `enumjam jam` says so in one line and exits 2.
    Version 3 keeps that search and retakes the lost seed by its fallback: a stable packing at p_t."""
    from enumjam.cli import main
    from enumjam.protocols import degenerate, jam
    from enumjam.sampling import process_sample

    r = jam("flw", 6, seed=354695, protocol="discover", version=2)
    assert r.status != 0 and degenerate(r.cell) and float(r.cell.rest.min()) == 0.0
    assert process_sample("flw", 6, 1.4, 354695, 1.0, 1.0, "discover", 1e-7, version=2)["status"] == "failed"
    assert main(["jam", "--bc", "flw", "--n", "6", "--seed", "354695", "--protocol", "discover",
                 "--discover-version", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert "collapsed" in err and "\n" not in err
    assert process_sample("flw", 6, 1.4, 354695, 1.0, 1.0, "discover", 1e-7, version=3)["status"] == "ok"


def test_a_failed_fixed_wall_cell_is_not_a_collapsed_ring():
    """Fixed walls have vertices and no springs: a failed fxw search is not a collapsed ring (that test
    took every fxw cell for one, so fxw searches were never restarted), and its one-line error says
    what failed without speaking of a ring."""
    from enumjam.protocols import degenerate

    res = discover_cell(__import__("enumjam.cell", fromlist=["random_cell"]).random_cell("fxw", 8, 1.4, 529, 0.05),
                        version=3)
    assert res.status == 2 and np.isfinite(res.cell.x).all() and not degenerate(res.cell)


def test_the_generator_records_every_part_of_a_discovery_pass(tmp_path, monkeypatch):
    """catalog/generate.py: a paper pass, then a discovery pass in two chunks; each chunk appends one line
    to N<n>.discover.runs.jsonl whose sample ranges tile the discovery log, whose class counts chain to
    the catalog's, and whose seconds are positive, so rates can be read off the committed data."""
    gen = _generator(tmp_path, monkeypatch)
    gen.paper_pass("pbc", 4, 20, 1)
    paper_classes = len(C.load(tmp_path / "pbc" / "N4.json")["packings"])
    cat = gen.discover_pass("pbc", 4, 30, 60, 1)
    runs = [json.loads(line) for line in (tmp_path / "pbc" / "N4.discover.runs.jsonl").read_text().splitlines()]
    assert [r["samples"] for r in runs] == [[0, 30], [30, 60]] and cat["discover_samples"] == 60
    assert [r["classes"] for r in runs] == [[paper_classes, runs[0]["classes"][1]],
                                            [runs[0]["classes"][1], len(cat["packings"])]]
    assert all(r["wall_s"] > 0 and r["cpu_s"] > 0 and r["discover_version"] >= 1 for r in runs)


def test_a_signal_while_the_run_record_is_made_is_raised_once_it_is_written(tmp_path, monkeypatch):
    """SIGTERM (or SIGINT) arriving while `record_part` reads the pass's files (a catalog of thousands of
    classes takes seconds to load) is held back until the record is appended, then raised as it would
    have been: the part is recorded, and the run still stops."""
    import os
    import signal
    import time

    from enumjam.guard import Terminated, install_signal_handlers

    gen = _generator(tmp_path, monkeypatch)
    gen.discover_pass("pbc", 4, 20, 20, 1)
    out = tmp_path / "pbc" / "N4.json"
    runs = C.discover_runs_path(out)
    before = runs.read_text().splitlines()
    real = gen._n_classes
    for sig, exc in ((signal.SIGTERM, Terminated), (signal.SIGINT, KeyboardInterrupt)):
        def signalled(path, sig=sig):
            os.kill(os.getpid(), sig)          # delivered at once to a Python handler, unless held
            time.sleep(0.05)
            return real(path)

        monkeypatch.setattr(gen, "_n_classes", signalled)
        old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        install_signal_handlers()
        try:
            with pytest.raises(exc):
                gen.record_part(out, "pbc", 4, 1, {"samples": 10, "classes": 1, "wall": time.time(), "cpu": 0.0}, 4)
        finally:
            for s, h in old.items():
                signal.signal(s, h)
        rec = json.loads(runs.read_text().splitlines()[-1])
        assert rec["samples"] == [10, 20] and rec["classes"] == [1, len(C.load(out)["packings"])]
    assert len(runs.read_text().splitlines()) == len(before) + 2
    assert signal.getsignal(signal.SIGTERM) == old[signal.SIGTERM]


def test_the_generator_rebuilds_a_pass_stopped_mid_chunk_without_sampling(tmp_path, monkeypatch):
    """A discovery pass with no paper pass under it (as at N = 10), interrupted inside a chunk, logs
    fewer samples than its file says it asked for; `rebuild` rewrites that file from its logs as the pass
    left it (the request kept), samples nothing (the discovery log is unchanged), and the pass then
    resumes to the chunk it was in."""
    from enumjam import sampling

    gen = _generator(tmp_path, monkeypatch)
    out = tmp_path / "pbc" / "N4.json"
    real = sampling.windowed

    def stopped(runner, todo, args, fn=None):          # SIGINT after the 13th sample of the chunk
        for k, item in enumerate(real(runner, todo, args, fn)):
            if k == 13:
                raise KeyboardInterrupt
            yield item

    monkeypatch.setattr(sampling, "windowed", stopped)
    with pytest.raises(KeyboardInterrupt):
        gen.discover_pass("pbc", 4, 30, 30, 1)
    monkeypatch.setattr(sampling, "windowed", real)
    left = C.load(out)
    log = C.discover_log_path(out).read_bytes()
    assert (left["discover_samples"], left["discover_samples_requested"]) == (13, 30)
    rebuilt = gen.rebuild("pbc", 4)
    assert C.discover_log_path(out).read_bytes() == log
    assert (rebuilt["discover_samples"], rebuilt["discover_samples_requested"]) == (13, 30)
    assert rebuilt["packings"] == left["packings"] and rebuilt["completeness"] == left["completeness"]
    assert gen.discover_pass("pbc", 4, 30, 30, 1)["discover_samples"] == 30
    # ``requested`` rewrites a cut pass only: it never shrinks one, never lets a run that samples record
    # a request it was not making, is never below what is taken, and is for discovery passes only
    files = {p: p.read_bytes() for p in (out, C.discover_log_path(out), C.log_path(out))}
    kw = {"protocol": "discover", "progress": False}
    for samples, requested, match in ((5, 100, "beyond --samples"), (40, 45, "holds exactly 40"),
                                      (40, 35, "requested must be")):
        with pytest.raises(C.EnumjamError, match=match):
            enumerate_packings("pbc", 4, samples, out, requested=requested, **kw)
    with pytest.raises(C.EnumjamError, match="discovery pass"):
        enumerate_packings("pbc", 4, 40, tmp_path / "paper.json", progress=False, requested=40)
    assert all(p.read_bytes() == b for p, b in files.items()) and not (tmp_path / "paper.json").exists()


def _generator(tmp_path, monkeypatch):
    import importlib.util

    spec = importlib.util.spec_from_file_location("generate", CATALOG / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    monkeypatch.setattr(gen, "HERE", tmp_path)
    return gen


def test_a_pass_in_chunks_describes_each_exact_key_once_and_logs_what_one_pass_logs(tmp_path, monkeypatch):
    """catalog/generate.py carries the exact keys (`quick_key` -> class) from chunk to chunk: over three
    chunks no key takes the float64 description twice (without the carry every chunk describes its keys
    again), and the log is line for line that of the same pass without the carry and of one
    uninterrupted call."""
    from enumjam import sampling

    real = sampling.describe
    described = []

    def counting(res, p_target, cell=None):
        described.append(res["key"])
        return real(res, p_target, cell)

    monkeypatch.setattr(sampling, "describe", counting)
    logs = {}
    for name, carry in (("carried", True), ("dropped", False)):
        gen = _generator(tmp_path / name, monkeypatch)
        if not carry:
            monkeypatch.setattr(gen, "enumerate_packings",
                                lambda *a, keys=None, **kw: enumerate_packings(*a, **kw))
        described.clear()
        gen.discover_pass("pbc", 4, 20, 60, 1)
        logs[name] = C.discover_log_path(tmp_path / name / "pbc" / "N4.json").read_text().splitlines()
        keys = list(described)
        if carry:
            assert len(keys) == len(set(keys)) > 0
        else:
            assert len(keys) > len(set(keys))
    enumerate_packings("pbc", 4, 60, tmp_path / "one" / "N4.json", protocol="discover", progress=False)
    one = C.discover_log_path(tmp_path / "one" / "N4.json").read_text().splitlines()
    assert len(one) == 61 and logs["carried"] == logs["dropped"] == one


def test_the_generator_resumes_a_discovery_pass_at_its_own_sampler_version(tmp_path, monkeypatch):
    """A pass started with an older sampler (pbc version 4, the N <= 6 passes') is resumed by
    catalog/generate.py with that sampler, not refused and not mixed with the current one: the resumed log
    equals, line for line, an uninterrupted pass of that version, and its run record names the version."""
    from enumjam.discover import VERSION

    old = VERSION["pbc"] - 1
    gen = _generator(tmp_path / "a", monkeypatch)
    kw = {"protocol": "discover", "discover_version": old, "progress": False}
    enumerate_packings("pbc", 4, 20, tmp_path / "a" / "pbc" / "N4.json", **kw)
    cat = gen.discover_pass("pbc", 4, 30, 40, 1)
    fresh = enumerate_packings("pbc", 4, 40, tmp_path / "b" / "pbc" / "N4.json", **kw)
    assert cat["discover_version"] == fresh["discover_version"] == old and cat["discover_samples"] == 40
    resumed = C.discover_log_path(tmp_path / "a" / "pbc" / "N4.json").read_text().splitlines()
    assert resumed == C.discover_log_path(tmp_path / "b" / "pbc" / "N4.json").read_text().splitlines()
    runs = [json.loads(line) for line in (tmp_path / "a" / "pbc" / "N4.discover.runs.jsonl").read_text().splitlines()]
    assert [(r["samples"], r["discover_version"]) for r in runs] == [([20, 30], old), ([30, 40], old)]
    assert gen.pass_version(tmp_path / "c" / "pbc" / "N4.json", "pbc") == VERSION["pbc"]   # no log: current


def test_the_generator_upgrades_only_a_log_the_current_sampler_extends(tmp_path, monkeypatch):
    """`pass_version`: a log of the version the current one ``extends`` is taken by the current version
    (the pass upgrades it); a log of any other version keeps its own; a line that is not a log's meta line
    leaves the refusal to the pass."""
    from enumjam import discover as D

    gen = _generator(tmp_path, monkeypatch)
    cur = D.VERSION["pbc"]
    monkeypatch.setitem(D.SAMPLERS, "pbc", {**D.SAMPLERS["pbc"], cur + 1: {**D.SAMPLERS["pbc"][cur], "extends": cur}})
    monkeypatch.setitem(D.VERSION, "pbc", cur + 1)
    out = tmp_path / "pbc" / "N4.json"
    log = C.discover_log_path(out)
    log.parent.mkdir(parents=True)
    for have, want in ((cur, cur + 1), (cur - 1, cur - 1), (None, cur + 1)):
        log.write_text(("not json" if have is None else json.dumps({"discover_version": have})) + "\n0\n")
        assert gen.pass_version(out, "pbc") == want


@pytest.mark.parametrize("args", [["--only", "pbc"], ["--only", "pbc:x"], ["--only", "pbc:2", "foo:8"],
                                  ["--chunk", "0"], ["--samples", "-1"], ["--workers", "two"]])
def test_the_generator_refuses_bad_input_in_one_line_before_any_work(args):
    import subprocess
    import sys

    watched = [CATALOG / "README.md", CATALOG / "pbc" / "N2.json", CATALOG / "pbc" / "N2.discover.log"]
    before = [f.stat().st_mtime_ns for f in watched]
    r = subprocess.run([sys.executable, str(CATALOG / "generate.py"), "--pass", "discover", *args],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("generate.py: error:")
    assert [f.stat().st_mtime_ns for f in watched] == before


def test_a_packing_reached_from_below_and_missed_from_above():
    """fxw N = 6, paper seed 596, from the paper's own start (phi0 = 5e-4) with the paper's step (0.002):
    retaking every overshoot from below, as the paper's ladder does (version 3 of the fxw sampler), ends
    in the paper protocol's packing; decompressing from the overshoot (version 2's rule) ends in another
    packing with as many contacts.  Which route the last stretch takes selects the packing."""
    from enumjam.discover import discover

    def phi_j(r):
        net = analyze(r.cell)
        assert r.ok and net.stable
        return net.n_contacts, phi_j_float(r.cell, 1e-7, net=net)

    steps = {"phi0": 5e-4, "dq0": 0.002, "dq_max": 0.002, "dq_slow": 0.002}
    paper = phi_j(jam("fxw", 6, seed=596))
    below = phi_j(discover("fxw", 6, seed=596, p_over=0.0, **steps))
    above = phi_j(discover("fxw", 6, seed=596, p_over=1e4, **steps))
    assert below[0] == paper[0] and below[1] == pytest.approx(paper[1], rel=1e-10)
    assert above[0] == paper[0] and abs(above[1] - paper[1]) > 1e-4


def test_an_upgraded_discovery_log_equals_a_fresh_pass_of_the_extending_sampler(tmp_path, monkeypatch, capsys):
    """fxw version 4 extends version 3: it keeps every sample 3 accepts and retakes the ones 3 loses by
    the fallback search.  A version-3 pass of 320 N = 4 samples (rejected: 71, 306 of the committed log),
    upgraded by a version-4 pass, must equal a version-4 pass run from scratch, sample by sample (phi_J of
    each sample's class); the old log is kept as a backup and the meta line says what was retaken."""
    from enumjam import discover

    def phis(cat, log):
        phi = {e["id"]: e["phi_J"][:20] for e in cat["packings"]}
        return [phi.get(c, c) for c in C.DiscoverLog(log, json.loads(log.read_text().split("\n")[0])).classes]

    old, fresh = tmp_path / "old", tmp_path / "fresh"
    old.mkdir()
    fresh.mkdir()
    monkeypatch.setitem(discover.VERSION, "fxw", 3)
    enumerate_packings("fxw", 4, 320, old / "N4.json", protocol="discover", progress=False)
    log = C.discover_log_path(old / "N4.json")
    base = log.read_text()
    lost = [i for i, c in enumerate(base.split("\n")[1:-1]) if int(c) < 0]
    assert 71 in lost and 306 in lost
    monkeypatch.setitem(discover.VERSION, "fxw", 4)
    up = enumerate_packings("fxw", 4, 320, old / "N4.json", protocol="discover", progress=False)
    assert "upgraded to version 4" in capsys.readouterr().err
    new = enumerate_packings("fxw", 4, 320, fresh / "N4.json", protocol="discover", progress=False)
    assert phis(up, log) == phis(new, C.discover_log_path(fresh / "N4.json"))
    head = json.loads(log.read_text().split("\n")[0])
    assert (head["discover_version"], head["upgraded_from"], head["retaken"]) == (4, 3, len(lost))
    backups = list(old.glob("N4.discover.log.bak-*"))
    assert len(backups) == 1 and backups[0].read_text() == base
    kept = [c for i, c in enumerate(base.split("\n")[1:-1]) if i not in lost]
    assert [c for i, c in enumerate(log.read_text().split("\n")[1:-1]) if i not in lost] == kept
    assert up["discover_version"] == 4
    C.check(up)


def test_the_fallback_reaches_a_packing_where_the_loose_stage_sticks():
    """fxw N = 8 discovery seed 529 (failed in the committed version-3 pass): after an unloaded state
    decided at the loose tolerance (max |F| < 1e-9, p ~ 1e-9) the overshoot bracket shrinks onto it
    without end (10^4 trials, status 2).  Version 4 keeps that search and retakes the seed by the
    fallback (no loose stage), which ends on a mechanically stable packing at p_t."""
    from enumjam.discover import sample

    res, net, _ = sample("fxw", 8, seed=529, version=3)
    assert res.status == 2 and net is None
    res, net, _ = sample("fxw", 8, seed=529, version=4)
    assert res.status == 0 and net.stable
    assert abs(pressure(res.cell) / 1e-7 - 1) < 1e-4


@pytest.mark.parametrize("bc", ["pbc", "fxw"])
def test_the_ladder_with_the_papers_steps_lands_in_the_papers_packing(bc):
    """The discovery loop's ladder (pbc version 4's end game) is the paper's restore-and-halve ladder: from
    the paper protocol's start, with its step (phi -> phi (1 + 2e-3)) throughout, no secant and no loose
    stage, it must end in the state of the paper protocol (`protocols.jam_cell`, an independent loop),
    the same contact network at the same phi to ~1e-10."""
    import math

    from enumjam.cell import random_cell
    from enumjam.discover import PAPER_PATH

    assert PAPER_PATH["dq_slow"] == PAPER_PATH["dq_max"] == PAPER_PATH["dq0"] == math.log1p(2e-3)
    for seed in range(3):
        a = random_cell(bc, 4, 1.4, seed, 5e-4)
        b = a.copy()
        ra = jam_cell(a)
        rb = discover_cell(b, **PAPER_PATH)
        assert ra.ok and rb.ok
        assert abs(ra.cell.phi() - rb.cell.phi()) < 1e-9
        assert same_graph(contact_graph(ra.cell, analyze(ra.cell)), contact_graph(rb.cell, analyze(rb.cell)))



def test_a_hyperstatic_state_whose_contact_equations_stall_gets_its_phi_j_from_the_force_balance_family():
    """fxw N = 6 discovery seed 5000032 (version 5) ends in the contact graph of committed class 1
    (hyperstatic, 14 contacts).  From this state the contact equations stall at a residual 8e-16 (no
    common solution to 50 digits, also with the cell shifted to the origin: one contact closes only to
    ~1e-15); `onset.jamming_point` then follows the state's force-balance family to p -> 0.  Its phi_J
    must agree with the committed one (from the contact equations of another state) far inside the
    classifier's tolerance -- measured: 1.6e-29 -- and its entry must verify."""
    from enumjam.entries import new_entry
    from enumjam.errors import EnumjamError
    from enumjam.io import cell_from_dict
    from enumjam.onset import jamming_point, jamming_point_contacts
    from enumjam.sampling import describe, process_sample

    res = process_sample("fxw", 6, 1.4, 5000032, 1.0, 1.0, "discover", 1e-7, version=5)
    assert res["status"] == "ok" and res["stability"] == "hyperstatic"
    cell = cell_from_dict(res["cell"])
    with pytest.raises(EnumjamError, match="did not converge"):
        jamming_point_contacts(cell, dps=50)
    committed = {e["id"]: e for e in C.load(CATALOG / "fxw" / "N6.json")["packings"]}[1]
    assert committed["stability"] == "hyperstatic" and committed["n_contacts"] == 14
    import mpmath as mp

    with mp.workdps(50):
        assert abs(jamming_point(cell, dps=50) - mp.mpf(committed["phi_J"])) < mp.mpf("1e-25")
    describe(res, 1e-7)
    entry = new_entry(0, res, 1e-7, 50)
    assert entry["verified"] and entry["phi_J"][:25] == committed["phi_J"][:25]


def test_a_fixed_wall_box_scaled_past_its_disks_is_not_restarted():
    """fxw N = 4 discovery seed 48386 (version 5): the search fails with the box scaled down to an area
    of ~1e-13, far below its disks' (a restart from it divided by zero and ended the pass).  That end
    state is degenerate, so it is not restarted; the fallback from the seeded start then reaches a
    stable packing at p_t."""
    from enumjam.discover import discover, sample
    from enumjam.protocols import degenerate

    r = discover("fxw", 4, seed=48386, version=5)
    assert not r.ok and r.cell.area() < r.cell.disk_area() and degenerate(r.cell)
    res, net, _ = sample("fxw", 4, seed=48386, version=5)
    assert res.ok and net.stable and abs(pressure(res.cell) / 1e-7 - 1) < 1e-4


@pytest.mark.parametrize("bc, version", [("pbc", 5), ("fxw", 6), ("flw", 5)])
def test_the_grid_phase_shifts_the_packing_fractions_a_search_visits_by_a_fraction_of_its_step(bc, version):
    """A ``phase`` sampler (pbc version 5, fxw 6, flw 5) starts seed s at phi0 e^(u dq_slow), u in [0, 1)
    drawn from the seed: the centres are the same uniform draws (fractions of the cell, of its inner square
    in walled cells), every trial
    keeps its q = ln(phi / phi_start), so the grid of packing fractions visited before the first loaded
    state is the phase-free grid times e^(u dq_slow).  The version before has no phase (its logs stay
    reproducible)."""
    import math

    from enumjam.cell import random_cell
    from enumjam.discover import P_LOAD, sampler, start_phi

    dq = sampler(bc, version)["dq_slow"]
    phi0 = start_phi(bc, version - 1)
    assert sampler(bc, version - 1).get("phi0", phi0) == phi0
    us = [math.log(start_phi(bc, version, s) / phi0) / dq for s in range(60)]
    assert all(0.0 <= u < 1.0 for u in us) and min(us) < 0.2 and max(us) > 0.8
    assert start_phi(bc, version, 7) == start_phi(bc, version, 7) != start_phi(bc, version, 8)
    assert start_phi(bc, version - 1, 7) == phi0
    seed = 3
    a = random_cell(bc, 8, 1.4, seed, start_phi(bc, version, seed))
    b = random_cell(bc, 8, 1.4, seed, phi0)
    phi_a, phi_b = a.phi(), b.phi()
    # the same uniform draws: centres in [m, L - m] (m = 0 periodic, the large radius walled), vertices at
    # the corners of [0, L]
    m = 0.0 if bc == "pbc" else a.radii.max()
    La, Lb = (math.sqrt(math.pi * np.sum(a.radii ** 2) / phi) for phi in (phi_a, phi_b))
    assert La < Lb              # the phase only compresses
    np.testing.assert_allclose((a.x[:16] - m) / (La - 2 * m), (b.x[:16] - m) / (Lb - 2 * m), rtol=0, atol=1e-14)
    np.testing.assert_allclose(a.x[16:] / La, b.x[16:] / Lb, rtol=0, atol=1e-14)
    ta, tb = np.full((3000, 4), np.nan), np.full((3000, 4), np.nan)
    discover_cell(a, version=version, trace=ta)
    discover_cell(b, version=version, trace=tb)
    # the schedule is the same up to the first state that carries load (p > p_load p_t; p_load inf: the
    # first overshoot), after which the secant or the ladder takes over
    p_load = min(sampler(bc, version).get("p_load", P_LOAD), 1.0) * 1e-7
    first = min(np.argmax(ta[:, 1] > p_load), np.argmax(tb[:, 1] > p_load))
    assert first > 50
    np.testing.assert_array_equal(ta[:first, 0], tb[:first, 0])
    ratio = (phi_a * np.exp(ta[:first, 0])) / (phi_b * np.exp(tb[:first, 0]))
    np.testing.assert_allclose(ratio, math.exp(us[seed] * dq), rtol=1e-12)
