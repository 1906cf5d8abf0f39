"""Sampling runs: resume after a kill, local workers and dask give the catalog of a serial run."""
import json
import math
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import pytest

from enumjam import catalog as C
from enumjam.sampling import enumerate_packings

ARGS = dict(bc="fxw", n=4, samples=40, seed=3, progress=False)


def essence(cat):
    """What must be identical between two runs: every packing, count and number."""
    keep = ("id", "phi_J", "phi_at_target", "count", "seed", "positions", "vertices", "graph", "n_contacts")
    return ([{k: e[k] for k in keep} for e in cat["packings"]], cat["samples"], cat["rejected"], cat["failed"])


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "N4.json"
    return enumerate_packings(out=out, **ARGS)


def test_serial_catalog_is_consistent(serial):
    assert serial["samples"] == 40
    assert sum(e["count"] for e in serial["packings"]) + serial["rejected"] + serial["failed"] == 40
    ids = [e["id"] for e in serial["packings"]]
    assert ids == sorted(set(ids))
    for e in serial["packings"]:
        assert len(e["phi_J"].replace("0.", "", 1).lstrip("0")) >= 30     # >= 30 significant digits


def _square_unless_13(a, b, c, seed, d):
    """A task of `windowed`'s form: fails at seed 13 (a module function: picklable for the pool)."""
    if seed == 13:
        raise ArithmeticError(f"seed {seed}")
    return (a, b, c, seed * seed, d)


@pytest.mark.parametrize("workers, batch", [(1, 1), (2, 1), (2, 3), (2, 8)])
def test_windowed_yields_in_sample_order_and_raises_at_the_failing_sample(workers, batch):
    """Samples sent in batches come back one by one in the order of ``todo`` (not of the seeds), and a
    sample that raises raises after exactly the samples before it were yielded, whatever the batch."""
    from enumjam.sampling import Runner, windowed

    order = [5, 0, 9, 2, 7, 1, 8, 3, 6, 4, 11, 10]
    todo = [(i, 100 + i) for i in order]
    with Runner(workers=workers, batch=batch) as r:
        got = list(windowed(r, todo, ("a", "b", "c", "d"), fn=_square_unless_13))
    assert got == [(i, ("a", "b", "c", (100 + i) ** 2, "d")) for i in order]
    todo = [(i, i) for i in range(20)]
    seen = []
    with Runner(workers=workers, batch=batch) as r, pytest.raises(ArithmeticError, match="seed 13") as err:
        for i, res in windowed(r, todo, (1, 2, 3, 4), fn=_square_unless_13):
            seen.append(i)
    assert seen == list(range(13))
    # the caller sees where the sample raised, in this process or in a worker's
    shown = "".join(traceback.format_exception(err.value))
    assert "_square_unless_13" in shown and 'raise ArithmeticError(f"seed {seed}")' in shown


def test_local_workers_equal_serial(serial, tmp_path):
    par = enumerate_packings(out=tmp_path / "N4.json", workers=2, **ARGS)
    assert essence(par) == essence(serial)


def test_dask_local_cluster_equals_serial(serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dk = enumerate_packings(out=tmp_path / "N4.json", scheduler=cluster.scheduler_address, **ARGS)
    assert essence(dk) == essence(serial)


def test_resume_after_kill_equals_uninterrupted(serial, tmp_path):
    out = tmp_path / "N4.json"
    cmd = [sys.executable, "-m", "enumjam", "enumerate", "--bc", "fxw", "--n", "4", "--samples", "40",
           "--seed", "3", "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = C.log_path(out)
    t0 = time.time()
    while time.time() - t0 < 120:
        if log.exists() and log.read_text().count('"type":"sample"') >= 12:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)        # the hardest interrupt: no cleanup at all
    proc.wait()
    n_done = log.read_text().count('"type":"sample"')
    assert 12 <= n_done < 40
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    resumed = C.load(out)
    assert essence(resumed) == essence(serial)
    # nothing was repeated: one log line per sample
    samples = [json.loads(x) for x in log.read_text().splitlines() if '"type":"sample"' in x]
    assert sorted(s["i"] for s in samples) == list(range(40))


def test_interrupt_keeps_finished_samples(tmp_path):
    out = tmp_path / "N4.json"
    cmd = [sys.executable, "-m", "enumjam", "enumerate", "--bc", "fxw", "--n", "4", "--samples", "400",
           "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = C.log_path(out)
    t0 = time.time()
    while time.time() - t0 < 120 and not (log.exists() and log.read_text().count('"type":"sample"') >= 5):
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    cat = C.load(out)                          # a valid partial catalog was written on the way out
    assert 5 <= cat["samples"] < 400


@pytest.mark.parametrize("content", ["", "{not json", json.dumps({"format": "other"}),
                                     json.dumps({"format": C.FORMAT, "packings": [{"id": 0}]})])
def test_corrupt_catalog_is_one_line_error(tmp_path, content):
    f = tmp_path / "bad.json"
    f.write_text(content)
    r = subprocess.run([sys.executable, "-m", "enumjam", "catalog", str(f)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert f.read_text() == content            # never touched


def test_missing_catalog_is_one_line_error(tmp_path):
    r = subprocess.run([sys.executable, "-m", "enumjam", "catalog", str(tmp_path / "nope.json")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "not found" in r.stderr and "Traceback" not in r.stderr


def test_resume_with_other_options_is_refused(serial, tmp_path):
    out = tmp_path / "N4.json"
    enumerate_packings(out=out, **ARGS)
    from enumjam.errors import EnumjamError
    with pytest.raises(EnumjamError):
        enumerate_packings(out=out, **{**ARGS, "seed": 4})


def test_the_coverage_extrapolation_is_the_chao_jost_formula():
    """`unseen_after` on counts small enough to do by hand: (f1 / n) A^(m + 1) with A from f1 and f2, the
    f2 = 0 form of A, and the cases with nothing to extrapolate from; `samples_to_complete` is the least
    total the forecast puts below the bound (n when Good-Turing already is, -1 when it cannot tell)."""
    # f1 = 2, f2 = 1, n = 9: A = 8 * 2 / (8 * 2 + 2)
    assert C.unseen_after([1, 1, 2, 5], 9, 3) == pytest.approx(2 / 9 * (16 / 18) ** 4, rel=1e-14)
    # f1 = 3, f2 = 0, n = 7: A = 6 * 2 / (6 * 2 + 2)
    assert C.unseen_after([1, 1, 1, 4], 7, 0) == pytest.approx(3 / 7 * (12 / 14), rel=1e-14)
    assert C.coverage_decay([1, 3, 5], 9) == 0.0 and C.samples_to_complete([1, 3, 5], 9) == -1
    assert C.unseen_after([3, 5], 8, 10) == 0.0 and C.samples_to_complete([3, 5], 8) == 8
    assert C.unseen_after([1], 1, 0) == 1.0 and C.samples_to_complete([1], 1) == -1
    assert C.samples_to_complete([1] * 3 + [2] * 40, 10**6) == 10**6       # Good-Turing 3e-6 < 1e-5
    counts = [1, 1, 2, 5, 9, 30]
    for p0 in (1e-2, 1e-3, 1e-4):
        total = C.samples_to_complete(counts, 48, p0)
        assert C.unseen_after(counts, 48, total - 48) < p0 <= C.unseen_after(counts, 48, total - 49)


def test_the_coverage_extrapolation_predicts_the_unseen_probability_of_a_longer_pass():
    """`unseen_after` against the truth.  For K equally likely classes the unseen probability after
    n + m samples is (1 - 1/K)^(n + m) exactly; averaged over 200 passes of n = 1000 the forecast made at
    n is within 3 % at m = 0 and m = n/2 (measured: 1 and 2 % over seeds 2-7) and within 10 % at m = n,
    the range Chao et al. (2014) trust (measured: 1-6 % high).  On a Zipf tail (p_i ~ i^-1.3, 4000
    classes) the truth is the probability of the classes a continued pass still has not drawn: within
    5 % at m = n/2 and 0-20 % low at m = n (measured 4 % and 13-14 % low over seeds 1-4): the
    extrapolation is optimistic on long tails."""
    rng = np.random.default_rng(2)
    K, n = 500, 1000
    for m, tol in ((0, 0.03), (n // 2, 0.03), (n, 0.10)):
        pred = np.mean([C.unseen_after(list(np.bincount(rng.integers(0, K, n), minlength=K)), n, m)
                        for _ in range(200)])
        assert abs(pred / (1 - 1 / K) ** (n + m) - 1) < tol
    p = np.arange(1, 4001) ** -1.3
    p /= p.sum()
    rng = np.random.default_rng(1)
    n = 20_000
    for m, lo, hi in ((n // 2, 0.95, 1.05), (n, 0.80, 1.0)):
        pred, true = [], []
        for _ in range(40):
            draw = rng.choice(len(p), size=n + m, p=p)
            pred.append(C.unseen_after(list(np.bincount(draw[:n], minlength=len(p))), n, m))
            true.append(p[np.bincount(draw, minlength=len(p)) == 0].sum())
        assert lo < np.mean(pred) / np.mean(true) < hi


def test_the_power_law_of_the_good_turing_curve():
    """`good_turing_curve` is f1(k) / k of the first k accepted samples (negative classes left out);
    `power_law_samples` is the least k where the fitted line e^a k^b drops below p0, n when the pass is
    already below (no singleton at all), -1 when the curve is zero somewhere in the fitted range or does
    not fall."""
    cls = [0, -1, 1, 0, 2, 3, 3, -1, 4]            # accepted: 0 1 0 2 3 3 4, singletons 1, 2, 4 at the end
    assert list(C.good_turing_curve(cls, [1, 2, 3, 7])) == [1.0, 1.0, 1 / 3, 3 / 7]
    rng = np.random.default_rng(0)
    p = np.arange(1, 20_001) ** -1.5
    draw = rng.choice(len(p), size=50_000, p=p / p.sum())
    b, a = C.power_law_fit(draw)
    p0 = C.good_turing_curve(draw, [len(draw)])[0] / 3
    k = C.power_law_samples(draw, p0)
    assert b < 0 and k > len(draw) and math.exp(a) * k ** b < p0 <= math.exp(a) * (k - 1) ** b
    assert C.power_law_samples(draw, 0.5) == len(draw)         # Good-Turing far below 0.5 already
    assert C.power_law_samples([0, 0, 1, 1] * 10, 1e-5) == 40                 # no singleton: below already
    assert math.isnan(C.power_law_fit([0] * 20 + [1])[0]) and C.power_law_samples([0] * 20 + [1]) == -1
    assert C.power_law_samples(list(range(50))) == -1                          # P0 = 1 throughout: b = 0
    assert C.power_law_samples(list(range(1000)) + [0, 1, 2, 3]) == -1        # b ~ -2e-3: beyond 10^15


def test_the_power_law_forecast_against_the_truth():
    """On a Zipf tail (p_i ~ i^-1.5, 10^6 classes) the expected unseen probability after k samples is
    U(k) = sum_i p_i (1 - p_i)^k exactly.  Fitted over the last half of passes of n = 2 x 10^5, the power
    law forecasts U(4n) and U(10n) within 15 % on average over six passes (measured 3 and 5 %), where the
    coverage extrapolation is too low by more than 1.5x at 4n and 5x at 10n (measured 0.60, 0.11): the
    reason both are reported.  For 500 equally likely classes (an exponential, not a power-law, decay)
    the power law is pessimistic: above U at m = n (measured 3x)."""
    K, n = 10**6, 200_000
    p = np.arange(1, K + 1) ** -1.5
    p /= p.sum()
    cdf = np.cumsum(p)
    rng = np.random.default_rng(1)

    def U(k):
        return float((p * np.exp(k * np.log1p(-p))).sum())

    law, cov = {4: [], 10: []}, {4: [], 10: []}
    for _ in range(6):
        draw = np.minimum(np.searchsorted(cdf, rng.random(n)), K - 1)
        b, a = C.power_law_fit(draw)
        counts = np.bincount(draw)
        counts = list(counts[counts > 0])
        for f in law:
            law[f].append(math.exp(a) * (f * n) ** b)
            cov[f].append(C.unseen_after(counts, n, (f - 1) * n))
    for f, low in ((4, 1.5), (10, 5.0)):
        assert abs(np.mean(law[f]) / U(f * n) - 1) < 0.15
        assert np.mean(cov[f]) * low < U(f * n)
    K, n = 500, 1000
    pred, true = [], (1 - 1 / K) ** (2 * n)
    for _ in range(50):
        b, a = C.power_law_fit(rng.integers(0, K, n))
        pred.append(math.exp(a) * (2 * n) ** b)
    assert np.mean(pred) > true


def test_completeness_estimates_behave():
    c = C.completeness([5, 3, 9], 17)
    assert c["singletons"] == 0 and c["chao1"] == 3 and c["good_turing_unseen"] == 0 and c["complete"]
    c = C.completeness([1, 1, 2, 7], 11)
    assert c["chao1"] > c["classes"] and c["good_turing_unseen"] == pytest.approx(2 / 11) and not c["complete"]


def test_class_entry_lost_in_an_interrupt_is_recomputed(serial, tmp_path):
    """A kill between a new class's first sample and its (asynchronous) entry leaves samples that name
    a class the log does not hold: resuming recomputes that entry from the first sample's seed."""
    out = tmp_path / "N4.json"
    enumerate_packings(out=out, **ARGS)
    log = C.log_path(out)
    lines = log.read_text().splitlines()
    class_lines = [k for k, x in enumerate(lines) if '"type":"class"' in x]
    drop = class_lines[-1]
    log.write_text("".join(x + "\n" for k, x in enumerate(lines) if k != drop))
    assert len(C.load(out)["packings"]) == len(serial["packings"])     # the old file is intact
    resumed = enumerate_packings(out=out, **ARGS)
    assert essence(resumed) == essence(serial)


@pytest.mark.parametrize("bc", ["flw", "fxw"])
def test_a_verdict_is_appended_once_and_rebuilt_the_same(tmp_path, bc):
    """The committed flw and fxw N = 8 logs carry verdicts (flw: a class repaired into another; fxw: one
    repaired by sampling its seed again, one rejected as not a packing).  Without them, a resumed run
    derives the same verdicts again (deterministic) and the same catalog; a verdict on a class the log
    does not have is refused in one line."""
    import shutil
    from pathlib import Path

    from enumjam.errors import EnumjamError

    src = Path(__file__).resolve().parent.parent / "catalog" / bc
    out = tmp_path / "N8.json"
    shutil.copy(src / "N8.json", out)
    for extra in src.glob("N8.discover*.log"):       # a discovery pass on it, kept through the rebuild
        shutil.copy(extra, tmp_path / extra.name)
    lines = (src / "N8.log.jsonl").read_text().splitlines()
    verdicts = [ln for ln in lines if '"type":"verdict"' in ln]
    assert verdicts
    (tmp_path / "N8.log.jsonl").write_text("\n".join(ln for ln in lines if ln not in verdicts) + "\n")
    cat = enumerate_packings(bc=bc, n=8, samples=10_000, out=out, progress=False)
    again = [ln for ln in (tmp_path / "N8.log.jsonl").read_text().splitlines() if '"type":"verdict"' in ln]
    assert again == verdicts
    committed = C.load(src / "N8.json")
    assert essence(cat) == essence(committed) and cat["repaired"] == committed["repaired"]
    assert cat.get("not_packings") == committed.get("not_packings") and cat["completeness"] == committed["completeness"]
    bad = json.loads(verdicts[0])
    bad["id"] = 10 ** 6
    with open(tmp_path / "N8.log.jsonl", "a") as f:
        f.write(json.dumps(bad) + "\n")
    with pytest.raises(EnumjamError, match="verdict on class"):
        enumerate_packings(bc=bc, n=8, samples=10_000, out=out, progress=False)


def test_the_table_of_a_discovered_catalog_counts_both_passes():
    """`enumjam catalog` on a catalog with a discovery pass: the header names both passes' samples and
    the discover column of its rows adds up, with the rejected and failed ones, to the discovery samples."""
    root = Path(__file__).resolve().parent.parent / "catalog"
    # the smallest committed catalog with a discovery pass (passes are archived when a sampler changes)
    found = [p for p in sorted(root.glob("*/N[2-6].json"), key=lambda p: (p.stem, p.parent.name))
             if "discover_samples" in C.load(p)]
    assert found, "no committed N <= 6 catalog has a discovery pass"
    path = found[-1]
    cat = C.load(path)
    r = subprocess.run([sys.executable, "-m", "enumjam", "catalog", str(path)], capture_output=True, text=True)
    assert r.returncode == 0
    head, cols, *rows = r.stdout.splitlines()
    assert f"{cat['discover_samples']:,} discovery samples" in head and f"{cat['samples']:,} paper samples" in head
    i = cols.split().index("discover")
    body = [line.split() for line in rows if not line.startswith("#")]
    assert len(body) == len(cat["packings"])
    assert (sum(int(b[i]) for b in body) + cat["discover_rejected"] + cat["discover_failed"]
            + cat.get("discover_unverified_samples", 0)) == cat["discover_samples"]
    assert sum(int(b[cols.split().index("count")]) for b in body) + cat["rejected"] + cat["failed"] == cat["samples"]


@pytest.mark.parametrize("bc", ["flw", "fxw"])
def test_the_table_names_every_class_that_is_not_a_packing_row(bc):
    """The N = 8 catalogs hold classes repaired into others or shown not to be packings: `enumjam
    catalog` lists no row for them and names each on its own line, with its seed, where its samples went
    and the reason."""
    path = Path(__file__).resolve().parent.parent / "catalog" / bc / "N8.json"
    cat = C.load(path)
    listed = [("repaired", r, f"counts in class {r['into']}") for r in cat.get("repaired", [])]
    listed += [("not a packing", r, "counted as rejected") for r in cat.get("not_packings", [])]
    listed += [("unverified", r, "not listed above") for r in cat.get("unverified", [])]
    assert listed
    out = C.table(cat).splitlines()
    ids = {line.split()[0] for line in out if not line.startswith("#")}
    for kind, r, where in listed:
        assert str(r["id"]) not in ids
        line = next(x for x in out if x.startswith(f"# {kind}: class {r['id']} (seed {r['seed']})"))
        assert where in line and line.endswith(r["reason"])


def test_the_table_forecasts_the_samples_an_incomplete_catalog_needs(incomplete_pass):
    """`enumjam catalog` ends a catalog whose Good-Turing estimate is not below the bound (pbc N = 10 at
    its first 10^6 samples) with the forecast of the samples it needs (more than it has), and a catalog
    below it (the committed ones) without one."""
    root = Path(__file__).resolve().parent.parent / "catalog"
    for path, has in ((incomplete_pass, True), (root / "pbc" / "N10.json", False), (root / "pbc" / "N2.json", False),
                      (root / "fxw" / "N8.json", False)):
        cat = C.load(path)
        assert (cat["completeness"]["good_turing_unseen"] >= C.COMPLETE_P0) == has
        last = C.table(cat).splitlines()[-1]
        assert last.startswith("# forecast: ~") == has
        if has:
            need = int(last.split("~")[1].split()[0].replace(",", ""))
            assert need > cat["discover_samples"]
            counts = [e["discover_count"] for e in cat["packings"]]
            assert C.unseen_after(counts, cat["discover_samples"], need - cat["discover_samples"]) < C.COMPLETE_P0
            # the command adds the power law of the pass's Good-Turing curve, read from its log
            r = subprocess.run([sys.executable, "-m", "enumjam", "catalog", str(path)], capture_output=True,
                               text=True, check=True)
            *_, coverage, law = r.stdout.splitlines()
            assert coverage == last and "power law" in law
            acc = C.accepted_classes(cat, C.pass_classes(path, cat)[0])
            assert len(acc) == sum(counts)
            assert int(law.split("~")[1].split()[0].replace(",", "")) == C.power_law_samples(acc) > need


def test_the_power_law_forecast_reads_only_the_catalogs_own_whole_log(tmp_path, incomplete_pass):
    """A copy of an incomplete pass (pbc N = 10 at its first 10^6 samples) beside a log that is cut short,
    or beside another catalog's log, prints its table with the coverage forecast alone (exit 0): the
    power law is drawn only from the log of exactly the catalog's accepted samples (beside its own log it
    prints both, `test_the_table_forecasts_the_samples_an_incomplete_catalog_needs`)."""
    import shutil

    root = Path(__file__).resolve().parent.parent / "catalog"
    for case in ("cut", "foreign"):
        d = tmp_path / case
        d.mkdir()
        shutil.copy(incomplete_pass, d / "N10.json")
        shutil.copy(C.log_path(incomplete_pass), d / "N10.log.jsonl")
        src = C.discover_log_path(incomplete_pass) if case == "cut" else root / "flw" / "N8.discover.log"
        lines = Path(src).read_text().splitlines(keepends=True)
        (d / "N10.discover.log").write_text("".join(lines[:1000] if case == "cut" else lines))
        r = subprocess.run([sys.executable, "-m", "enumjam", "catalog", str(d / "N10.json")], capture_output=True,
                           text=True)
        assert r.returncode == 0 and r.stderr == ""
        assert r.stdout.splitlines()[-1].startswith("# forecast: ~") and "power law" not in r.stdout


def test_the_summary_of_the_committed_catalogs_reads_each_file():
    """`enumjam catalog` without a path: one line per committed file with both passes' samples, the
    packings and the completeness the file itself records."""
    root = Path(__file__).resolve().parent.parent / "catalog"
    r = subprocess.run([sys.executable, "-m", "enumjam", "catalog"], capture_output=True, text=True)
    assert r.returncode == 0 and not r.stderr
    title, cols, *rows = r.stdout.splitlines()
    cols = cols.split()
    files = sorted(root.glob("*/N*.json"))
    files = [f for f in files if f.name.count(".") == 1]
    assert len(rows) == len(files)
    for line in rows:
        cell = dict(zip(cols, line.split()))
        cat = C.load(root / (cell["catalog"] + ".json"))
        k = cat["completeness"]
        assert int(cell["paper"]) == cat["samples"] and int(cell["discovery"]) == cat.get("discover_samples", 0)
        assert int(cell["packings"]) == len(cat["packings"]) and int(cell["singletons"]) == k["singletons"]
        assert cell["complete"] == ("yes" if k["complete"] else "no")
        assert float(cell["Good-Turing"]) == pytest.approx(k["good_turing_unseen"], rel=0.06, abs=1e-12)


def test_a_paper_pass_over_a_discovered_catalog_keeps_the_discovery_pass(tmp_path):
    """Rerunning the paper pass on a catalog that a discovery pass extended rewrites the file from both
    logs: every packing (those only discovery found included), every count and discover_count stay."""
    import shutil

    src = Path(__file__).resolve().parent.parent / "catalog" / "flw"
    for f in src.glob("N6.*"):
        shutil.copy(f, tmp_path / f.name)
    committed = C.load(src / "N6.json")
    assert any(e["count"] == 0 for e in committed["packings"])     # packings only discovery found
    cat = enumerate_packings(bc="flw", n=6, samples=committed["samples"], out=tmp_path / "N6.json",
                             progress=False)
    assert [(e["id"], e["count"], e["discover_count"]) for e in cat["packings"]] == [
        (e["id"], e["count"], e["discover_count"]) for e in committed["packings"]]
    for key in ("discover_samples", "discover_rejected", "discover_failed", "discover_samples_requested"):
        assert cat[key] == committed[key]
    assert cat["completeness"]["complete"] == committed["completeness"]["complete"]
    # the archived pass is counted too, and every packing discovery found first names its sampler
    archived = C.archived_discovery(tmp_path / "N6.json")
    assert archived and all(cat["discover_archived"][k]["samples"] == len(v) for k, v in archived.items())
    assert all(e[f"discover_{k}_count"] == v.count(e["id"]) for k, v in archived.items() for e in cat["packings"])
    assert all(isinstance(e.get("seed_version"), int) for e in cat["packings"] if e.get("seed_protocol") == "discover")


def test_a_stray_or_foreign_discovery_log_is_refused_in_one_line(tmp_path):
    """A discovery log beside a catalog counts that catalog's class ids: without its resume log (the
    catalog deleted by hand), or written with other options, a run onto the catalog is refused, one
    line, nothing changed; --force moves it aside with the catalog."""
    import shutil

    from enumjam.sampling import enumerate_packings

    src = tmp_path / "src"                     # a discovery log of another catalog (seed 0)
    enumerate_packings("pbc", 2, 8, src / "N2.json", protocol="discover", progress=False)
    tmp_path = tmp_path / "run"
    tmp_path.mkdir()
    shutil.copy(src / "N2.discover.log", tmp_path / "N2.discover.log")
    cmd = [sys.executable, "-m", "enumjam", "enumerate", "--bc", "pbc", "--n", "2", "--samples", "20",
           "--out", str(tmp_path / "N2.json"), "--no-progress"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "N2.discover.log" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["N2.discover.log"]
    r = subprocess.run(cmd + ["--seed", "1", "--force"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "N2.discover.log").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith("N2.discover.log.bak-")]   # kept aside
    assert "discover_samples" not in C.load(tmp_path / "N2.json")
    # a discovery log of other options beside a catalog with its resume log: refused by the paper pass too
    meta, *rest = (src / "N2.discover.log").read_text().splitlines(keepends=True)
    (tmp_path / "N2.discover.log").write_text(meta + "".join(rest[:5]))
    r = subprocess.run(cmd + ["--seed", "1", "--samples", "30"], capture_output=True, text=True)
    assert r.returncode == 2 and "seed=0, not 1" in r.stderr and len(r.stderr.strip().splitlines()) == 1



def _fxw4_copy(tmp_path):
    """A copy of the committed fxw N = 4 catalog with its logs (paper pass, current and archived
    discovery passes)."""
    import shutil

    src = Path(__file__).resolve().parent.parent / "catalog" / "fxw"
    for f in src.glob("N4.*"):
        if not f.name.endswith(".lock"):
            shutil.copy(f, tmp_path / f.name)
    return tmp_path / "N4.json", C.load(src / "N4.json")


def test_a_rejected_class_moves_every_pass_s_samples_to_rejected(tmp_path):
    """A ``rejected`` verdict on a class (not a packing): the rebuilt catalog no longer lists it as a
    packing, lists it under ``not_packings`` with its paper, discovery and archived discovery counts,
    and adds those to the rejected samples of each pass; every balance of `catalog.check` still holds
    and the completeness estimates leave it out."""
    out, before = _fxw4_copy(tmp_path)
    victim = before["packings"][-1]
    with open(C.log_path(out), "a") as f:
        f.write(json.dumps({"type": "verdict", "id": victim["id"], "rejected": True, "reason": "a test"}) + "\n")
    cat = enumerate_packings(bc="fxw", n=4, samples=before["samples"], out=out, seed=before["seed"], progress=False)
    C.check(cat)
    assert victim["id"] not in {e["id"] for e in cat["packings"]}
    (row,) = cat["not_packings"]
    archived = {k: v for k, v in victim.items() if k.startswith("discover_v") and k.endswith("_count")}
    assert archived and all(row[k] == v for k, v in archived.items())
    assert (row["id"], row["count"], row["discover_count"]) == (victim["id"], victim["count"], victim["discover_count"])
    assert cat["rejected"] == before["rejected"] + victim["count"]
    assert cat["discover_rejected"] == before["discover_rejected"] + victim["discover_count"]
    assert cat["completeness"]["classes"] == before["completeness"]["classes"] - 1
    assert C.load(out) == cat


@pytest.mark.parametrize("verdict, why", [
    ({"rejected": "no"}, "only true"),
    ({"rejected": True, "into": 0}, "exactly one"),
    ({"into": 10 ** 6}, "not a logged packing class"),
    ({"into": "0"}, "not a logged packing class"),
    ({"verified": "yes"}, "true or false"),
])
def test_a_malformed_verdict_is_refused_in_one_line(tmp_path, verdict, why):
    from enumjam.errors import EnumjamError

    out, before = _fxw4_copy(tmp_path)
    victim = before["packings"][-1]["id"]
    with open(C.log_path(out), "a") as f:
        f.write(json.dumps({"type": "verdict", "id": victim, "reason": "a test", **verdict}) + "\n")
    with pytest.raises(EnumjamError, match=why):
        enumerate_packings(bc="fxw", n=4, samples=before["samples"], out=out, seed=before["seed"], progress=False)


def test_a_second_verdict_and_a_repair_into_a_rejected_class_are_refused(tmp_path):
    """A class has one verdict, and a repair names a packing class: after class A is rejected, a second
    verdict on A and a repair of class B into A are both refused (the balance would count B's samples
    twice)."""
    from enumjam.errors import EnumjamError

    out, before = _fxw4_copy(tmp_path)
    a, b = before["packings"][-1]["id"], before["packings"][-2]["id"]
    log = C.log_path(out)
    base = log.read_text()
    for extra in ({"id": a, "verified": True}, {"id": b, "into": a}):
        log.write_text(base + json.dumps({"type": "verdict", "id": a, "rejected": True, "reason": "a test"}) + "\n"
                       + json.dumps({"type": "verdict", "reason": "a test", **extra}) + "\n")
        with pytest.raises(EnumjamError, match="second verdict|not a logged packing class"):
            enumerate_packings(bc="fxw", n=4, samples=before["samples"], out=out, seed=before["seed"], progress=False)


def test_a_catalog_of_discovery_samples_only_names_that_pass_alone():
    """pbc N = 10 has no paper pass: its provenance (the header of `enumjam catalog`, the gallery, the
    Catalog repr) names its discovery samples and no paper samples; a catalog with both names both."""
    root = Path(__file__).resolve().parent.parent / "catalog"
    ten = C.load(root / "pbc" / "N10.json")
    assert ten["samples"] == 0
    text = C.provenance(ten)
    assert "paper" not in text and text.startswith(f"{ten['discover_samples']:,} discovery samples")
    four = C.load(root / "fxw" / "N4.json")
    both = C.provenance(four)
    assert both.startswith(f"{four['samples']:,} paper samples") and f"{four['discover_samples']:,} discovery" in both
