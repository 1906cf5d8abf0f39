"""`enumjam survey`: its N = 4 statistics against the committed catalog, resume, workers, the CLI."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from enumjam import catalog as C
from enumjam.survey import records_path, summarize, survey, wilson

ROOT = Path(__file__).resolve().parent.parent
FEW_P = [1e-7, 1e-5, 1e-3]          # protocol-2 pressures of the test runs (the statistics do not use them)


def catalog_probs(bc):
    """Count-weighted P(iso), P(hyper), P(hypo), P(rattler) of catalog/<bc>/N4.json (10^4 samples)."""
    cat = C.load(ROOT / "catalog" / bc / "N4.json")
    P = cat["packings"]
    w = np.array([e["count"] for e in P], dtype=float)
    W = w.sum()
    st = np.array([e["stability"] for e in P])
    return {"p_iso": w[st == "isostatic"].sum() / W, "p_hyper": w[st == "hyperstatic"].sum() / W,
            "p_hypo": w[st == "hypostatic"].sum() / W,
            "p_rattler": w[np.array([e["n_rattlers"] > 0 for e in P])].sum() / W}


def test_wilson_interval():
    """Wilson score interval: known value (k=5, n=10 -> [0.2366, 0.7634]) and the edge cases."""
    lo, hi = wilson(5, 10)
    assert lo == pytest.approx(0.23659309, abs=1e-6) and hi == pytest.approx(0.76340691, abs=1e-6)
    assert wilson(0, 50)[0] == 0.0 and 0 < wilson(0, 50)[1] < 0.1
    assert wilson(50, 50)[1] == 1.0 and 0.9 < wilson(50, 50)[0] < 1.0


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_n4_statistics_agree_with_catalog(bc, tmp_path):
    """A 400-cell survey (base seed 0, the seed rule of `enumerate`) agrees with the 10^4-sample
    catalog within its 95 % Wilson intervals, and each of its cells is the catalog's sample of the same
    index: same status, and for an accepted cell the phi_J (to 1e-9) and stability of the catalog class
    that sample was counted in."""
    out = tmp_path / "N4.json"
    doc = survey(bc, 4, 400, out, seed=0, pressures=FEW_P, theta_steps=8, progress=False)
    assert doc["samples"] == 400 and doc["accepted"] + doc["rejected"] + doc["failed"] == 400
    ref = catalog_probs(bc)
    for name, p in ref.items():
        lo, hi = doc[name + "_ci"]
        assert lo - 1e-12 <= p <= hi + 1e-12, (bc, name, p, doc[name], (lo, hi))
    cat = C.load(ROOT / "catalog" / bc / "N4.json")
    assert doc["classes"] <= len(cat["packings"])
    by_id = {e["id"]: e for e in cat["packings"]}
    log = [json.loads(s) for s in (ROOT / "catalog" / bc / "N4.log.jsonl").read_text().splitlines()]
    cls = {r["i"]: r["class"] for r in log if r.get("type") == "sample"}
    recs = [json.loads(s) for s in records_path(out).read_text().splitlines()[1:]]
    assert len(recs) == 400
    for r in recs:
        c = cls[r["i"]]
        assert (r["s"] == "ok") == (c >= 0) and (r["s"] == "rejected") == (c == -1), (r, c)
        if r["s"] == "ok" and c in by_id:
            e = by_id[c]
            assert abs(r["phi"] - float(e["phi_J"])) <= 1e-9 * float(e["phi_J"]), (r, e["id"])
            assert e["stability"].startswith(r["st"]) and r["nr"] == e["n_rattlers"], (r, e["id"])
    # rattler-free cells carry a lambda fit and P_+ is a proportion of them
    m = doc["mechanics"]
    assert m["fitted"] + m["no_fit"] + m["compression_failed"] == m["rattler_free"]
    assert doc["p_plus_counts"][1] == m["fitted"] > 0


def _records(path):
    return records_path(path).read_text().splitlines()


def _strip(doc):
    return {k: v for k, v in doc.items() if k != "seconds_per_cell"}


def test_resume_after_interrupt_gives_the_same_file(tmp_path):
    kw = {"pressures": FEW_P, "theta_steps": 8, "progress": False}
    a = tmp_path / "a" / "N4.json"
    full = survey("flw", 4, 16, a, **kw)
    b = tmp_path / "b" / "N4.json"
    part = survey("flw", 4, 16, b, stop_after=6, **kw)            # an interrupt after 6 cells
    assert part["samples"] == 6
    lines = _records(b)
    records_path(b).write_text("\n".join(lines) + "\n" + lines[-1][:25])    # plus a line cut by kill -9
    resumed = survey("flw", 4, 16, b, **kw)
    ra, rb = _records(a), _records(b)
    strip_t = [json.dumps({k: v for k, v in json.loads(s).items() if k != "t"}) for s in ra]
    assert strip_t == [json.dumps({k: v for k, v in json.loads(s).items() if k != "t"}) for s in rb]
    assert _strip(resumed) == _strip(full)
    assert _strip(json.loads(b.read_text())) == _strip(full)


def test_two_workers_equal_serial(tmp_path):
    kw = {"pressures": FEW_P, "theta_steps": 8, "progress": False}
    s = survey("fxw", 4, 12, tmp_path / "s" / "N4.json", **kw)
    p = survey("fxw", 4, 12, tmp_path / "p" / "N4.json", workers=2, **kw)
    assert _strip(s) == _strip(p)
    def no_t(path):
        return [{k: v for k, v in json.loads(x).items() if k != "t"} for x in _records(path)]
    assert no_t(tmp_path / "s" / "N4.json") == no_t(tmp_path / "p" / "N4.json")


def test_summary_counts_follow_the_records():
    """summarize() on hand-made records: the proportions, their bases and the class rule."""
    meta = {"bc": "flw", "n": 4}
    recs = {0: {"i": 0, "s": "ok", "nc": 7, "nr": 1, "nd": 8, "st": "hypos", "phi": 0.8, "g": "a"},
            1: {"i": 1, "s": "ok", "nc": 9, "nr": 0, "nd": 10, "st": "hypos", "phi": 0.8 * (1 + 5e-10), "g": "a",
                "mech": "ok", "pos": True, "pk": "granular"},
            2: {"i": 2, "s": "ok", "nc": 13, "nr": 0, "nd": 10, "st": "hyper", "phi": 0.8 * (1 + 1e-8), "g": "a",
                "mech": "ok", "pos": False, "pk": "granular"},
            3: {"i": 3, "s": "rejected"}, 4: {"i": 4, "s": "failed"}}
    d = summarize(meta, recs, 5, "N4.cells.jsonl")
    assert (d["accepted"], d["rejected"], d["failed"]) == (3, 1, 1)
    assert d["p_hypo_counts"] == [2, 3] and d["p_hyper_counts"] == [1, 3] and d["p_rattler_counts"] == [1, 3]
    assert d["p_plus_counts"] == [1, 2] and d["p_plus"] == 0.5
    assert d["classes"] == 2 and d["singletons"] == 1          # 0 and 1 share hash and phi to 1e-9; 2 does not


def test_cli_bad_input_is_one_line(tmp_path):
    for args in (["--bc", "box", "--n", "4", "--samples", "3"], ["--bc", "pbc", "--n", "4", "--samples", "0"],
                 ["--bc", "flw", "--n", "4", "--samples", "3", "--rest", "loose"]):
        r = subprocess.run([sys.executable, "-m", "enumjam", "survey", *args, "--out", str(tmp_path / "x.json")],
                           check=False, capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "x.json").exists()


def test_rest_reading_reaches_mechanics_and_files_do_not_mix(tmp_path, monkeypatch):
    """The survey passes the asked flw reading to `compress_series`, records it as used, and fits
    against the pressure mechanics names (total under `fixed`); a records file written under one
    reading refuses to be resumed under the other."""
    import enumjam.mechanics.compression as M

    orig, seen = M.compress_series, []

    def compress_series(cell, pressures, **kw):
        seen.append(kw.get("rest"))
        return orig(cell, pressures, **kw)

    monkeypatch.setattr(M, "compress_series", compress_series)
    doc = survey("flw", 4, 6, tmp_path / "N4.json", rest="fixed", pressures=FEW_P, theta_steps=8, progress=False)
    assert doc["rest"] == doc["rest_used"] == "fixed"
    assert seen and set(seen) == {"fixed"}
    assert doc["mechanics"]["pressure_kind"] == ["total"]
    monkeypatch.undo()
    with pytest.raises(Exception, match="rest"):
        survey("flw", 4, 8, tmp_path / "N4.json", rest="scaled", pressures=FEW_P, theta_steps=8, progress=False)


def test_sigterm_writes_the_summary_and_resumes(tmp_path):
    import signal
    import time

    out = tmp_path / "N4.json"
    cmd = [sys.executable, "-m", "enumjam", "survey", "--bc", "pbc", "--n", "4", "--samples", "5000", "--out",
           str(out), "--pressures", "1e-7:1e-5:2", "--theta-steps", "5", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rp = records_path(out)
    t0 = time.time()
    while (not rp.exists() or len(rp.read_text().splitlines()) < 6) and time.time() - t0 < 240:
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err
    done = len(_records(out)) - 1
    doc = json.loads(out.read_text())
    assert doc["samples"] == done >= 5 and doc["samples_requested"] == 5000
    r = subprocess.run(cmd[:9] + [str(done + 3)] + cmd[10:], check=False, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["samples"] == done + 3 == len(_records(out)) - 1


def test_one_writer_per_summary_and_a_smaller_request_keeps_the_cells(tmp_path):
    """A second run onto a summary another run is writing is refused before any work (one line from
    the CLI, exit 2; the records untouched); a finished run asked again for fewer cells summarizes every
    cell it has instead of replacing the summary by a shorter one."""
    from enumjam.errors import EnumjamError
    from enumjam.guard import CatalogLock

    kw = {"pressures": FEW_P, "theta_steps": 8, "progress": False}
    out = tmp_path / "N4.json"
    full = survey("fxw", 4, 6, out, **kw)
    before = records_path(out).read_text()
    with CatalogLock(out):
        with pytest.raises(EnumjamError, match="being written"):
            survey("fxw", 4, 8, out, **kw)
        r = subprocess.run([sys.executable, "-m", "enumjam", "survey", "--bc", "fxw", "--n", "4", "--samples", "8",
                            "--out", str(out)], check=False, capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert records_path(out).read_text() == before
    again = survey("fxw", 4, 3, out, **kw)
    assert again["samples"] == full["samples"] == 6 and _strip(again) == _strip(full)


def test_the_surveys_lambda_is_the_modulus_studys(catalog_cell, catalog_ids):
    """One flw packing under `fixed`: the survey's lambda(theta) (its 5-term Fourier coefficients, kept to 7
    digits) equals `modulus_study`'s (the `enumjam modulus` fit against the total pressure) at every
    angle, to the coefficients' rounding; the same fit against the granular pressure is off by far
    more, so the survey's abscissa is tested, not only its label."""
    from enumjam.mechanics.compression import compress_series, fit_lambda, modulus_study, theta_grid
    from enumjam.survey import _basis, mechanics_record

    cell = catalog_cell("flw", 4, catalog_ids("flw", 4, stability="hypostatic", n_rattlers=0)[0])
    th = theta_grid(8)
    rec = mechanics_record(cell.copy(), FEW_P, th, "fixed")
    ref = modulus_study(cell.copy(), th, FEW_P, rest="fixed")
    assert rec["mech"] == "ok" and rec["pk"] == ref["pressure_kind"] == "total"
    lam = np.asarray(ref["lambda"])
    scale = np.abs(lam).max()
    assert np.abs(_basis(th) @ np.asarray(rec["lf"]) - lam).max() < 1e-6 * scale
    states = compress_series(cell.copy(), FEW_P, rest="fixed")
    use = np.array([s.usable for s in states])
    _, granular, _ = fit_lambda([s.pressure for s in states], np.asarray(ref["G"]), use)
    assert np.abs(granular - lam).max() > 1e-2 * scale


def test_a_saddle_the_linear_response_finds_is_left_out_of_the_fit(catalog_cell, catalog_ids, monkeypatch):
    """A state the linear response finds unstable (`G_map` marks it, its G is NaN; it happens where the
    compression does not test every state itself) is not fitted: the survey counts it as a saddle and
    fits lambda over the other pressures, and lambda is finite."""
    import enumjam.mechanics.compression as M
    from enumjam.mechanics.compression import theta_grid
    from enumjam.survey import mechanics_record

    real = M.G_map

    def G_map(states, thetas, *a, **kw):
        G, C = real(states, thetas, *a, **kw)
        states[-1].stable = False                    # as G_map does when elastic() fails there
        G[-1] = np.nan
        return G, C

    monkeypatch.setattr(M, "G_map", G_map)
    cell = catalog_cell("flw", 4, catalog_ids("flw", 4, stability="hypostatic", n_rattlers=0)[0])
    rec = mechanics_record(cell, FEW_P, theta_grid(8), "fixed")
    assert rec["mech"] == "ok" and rec["us"] == 1 and rec["nu"] == len(FEW_P) - 1
    assert np.all(np.isfinite(rec["lf"]))
