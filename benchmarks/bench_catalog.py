"""Catalog throughput: samples per second per N and boundary, serial and with 2 workers.

    python benchmarks/bench_catalog.py [--samples 60] [--quick]
    python benchmarks/bench_catalog.py --dispatch [--samples 3000] [--repeats 3]

Each measurement runs `enumjam.sampling.enumerate_packings` into a fresh temporary catalog (so the
per-class mpmath work of a first run is included, as in a real run) and reports samples/s.  The
estimate of the whole catalog (3 boundaries x N = 2, 4, 6, 8 x 10^4 samples) is the sum of
10^4 / rate at 2 workers.  Also reads the wall time the committed catalog logs recorded, if any.

``--dispatch``: what a task costs the main process of a 2-worker discovery pass.  A copy of the committed
pbc N = 6 catalog (its classes known, as in a long pass) is extended by --samples discovery samples with
one sample a task and with `sampling.BATCH`, interleaved, --repeats times: samples per second and the
main process's CPU per sample (`time.process_time`, all its threads: the pool's queue and result
threads included).  Every extension logs the same classes (checked).
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from _results import machine, table, write_section

from enumjam.sampling import enumerate_packings


def rate(bc, n, samples, workers):
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        enumerate_packings(bc, n, samples, Path(d) / "c.json", seed=99, workers=workers, progress=False)
        return samples / (time.perf_counter() - t0)


def overhead(bc, n, samples):
    """Per-sample stages of a discovery sample (ms, medians over seeds 0..samples-1): the jam, the contact
    analysis (with its restart check), the exact key, and the full description a key miss costs
    (float64 refinement + phi_J + graph) with the classifier's hash + isomorphism test."""
    import json

    from enumjam.discover import retry_unstable
    from enumjam.io import cell_to_dict
    from enumjam.protocols import jam
    from enumjam.sampling import Classifier, describe, quick_key

    cat = json.loads((Path(__file__).resolve().parent.parent / "catalog" / bc / f"N{n}.json").read_text())
    clf = Classifier(cat["packings"])
    t = {k: [] for k in ("jam", "analyze", "key", "describe", "match")}
    for s in range(samples):
        t0 = time.perf_counter()
        r = jam(bc, n, seed=s, protocol="discover")
        t1 = time.perf_counter()
        r, net, _ = retry_unstable(r, s)
        t2 = time.perf_counter()
        if not (r.ok and net.stable):
            continue
        quick_key(r.cell, net)
        t3 = time.perf_counter()
        res = {"cell": cell_to_dict(r.cell), "net": net, "stability": net.stability}
        describe(res, 1e-7, r.cell)
        t4 = time.perf_counter()
        clf.match(res)
        t5 = time.perf_counter()
        for k, a, b in (("jam", t0, t1), ("analyze", t1, t2), ("key", t2, t3), ("describe", t3, t4),
                        ("match", t4, t5)):
            t[k].append(1e3 * (b - a))
    return {k: float(np.median(v)) for k, v in t.items()}


def dispatch(samples, batch):
    """(wall s, main-process CPU s, the extension's log lines) of a 2-worker discovery pass extending a
    copy of catalog/pbc/N6.json by ``samples``, ``batch`` samples a task."""
    import shutil

    from enumjam import catalog as C

    src = Path(__file__).resolve().parent.parent / "catalog" / "pbc"
    with tempfile.TemporaryDirectory() as d:
        for f in src.glob("N6.*"):
            shutil.copy(f, Path(d) / f.name)
        out = Path(d) / "N6.json"
        cat = C.load(out)
        have, version = cat["discover_samples"], C.pass_classes(out, cat)[1]     # the log's own sampler
        lines0 = C.discover_log_path(out).read_text().splitlines()
        t0, c0 = time.perf_counter(), time.process_time()
        enumerate_packings("pbc", 6, have + samples, out, workers=2, protocol="discover", progress=False,
                           batch=batch, discover_version=version)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        lines = C.discover_log_path(out).read_text().splitlines()[len(lines0):]
    return wall, cpu, lines


def main_dispatch(args):
    from enumjam.sampling import BATCH

    dispatch(50, 1)                                   # load the Numba cache in the workers' parent
    res = {1: [], BATCH: []}
    ref = None
    for _ in range(args.repeats):
        # the fixed cost (read the logs, build the classifier, write the file): an extension by nothing
        _, fixed, _ = dispatch(0, 1)
        for b in res:
            wall, cpu, lines = dispatch(args.samples, b)
            if ref is None:
                ref = lines
            elif lines != ref:
                raise SystemExit("bench_catalog.py: the batched pass logged other classes")
            res[b].append((args.samples / wall, 1e3 * (cpu - fixed) / args.samples))
            print(f"batch {b}: {res[b][-1][0]:.0f} samples/s, main process {res[b][-1][1]:.3f} CPU ms a "
                  f"sample (fixed {fixed:.2f} s left out)", flush=True)
    rows = []
    for b, v in res.items():
        r, c = np.array(v).T
        rows.append([b, len(v), f"{np.median(r):.0f} ({r.min():.0f}-{r.max():.0f})",
                     f"{np.median(c):.3f} ({c.min():.3f}-{c.max():.3f})"])
    r1, rb = np.median([r for r, _ in res[1]]), np.median([r for r, _ in res[BATCH]])
    md = "\n".join([
        "## bench_catalog: dispatch cost of a 2-worker discovery pass",
        (f"`python benchmarks/bench_catalog.py --dispatch --samples {args.samples} --repeats {args.repeats}` "
         f"on {machine()}: a copy of catalog/pbc/N6.json extended by {args.samples} discovery samples, one "
         f"sample a task or `sampling.BATCH` = {BATCH}, interleaved; medians (ranges) over the repeats; the "
         "main process's CPU includes its pool threads, less its fixed cost (an extension by 0 samples: "
         "reading the logs, the classifier, the file) measured in each repeat.  Same classes logged either "
         "way."),
        "",
        table(["samples a task", "runs", "samples/s", "main-process CPU ms a sample"], rows),
        "",
        f"Batched / one a task: {rb / r1:.2f}x the samples a second.",
    ])
    print(md)
    write_section("bench_catalog_dispatch", md)


def per_class(bc, n, k):
    """Seconds of the per-class work (`entries.new_entry`: mpmath refinement, phi_J to 40 digits,
    canonical form, verification) for the first k committed classes of the file, from their seeds."""
    import json

    from enumjam.entries import new_entry
    from enumjam.sampling import process_sample

    cat = json.loads((Path(__file__).resolve().parent.parent / "catalog" / bc / f"N{n}.json").read_text())
    out = []
    for e in cat["packings"][:k]:
        res = process_sample(bc, n, 1.4, e["seed"], 1.0, 1.0, "paper", 1e-7)
        t0 = time.perf_counter()
        new_entry(e["id"], res, 1e-7, 50)
        out.append((e["stability"], time.perf_counter() - t0))
    return out


def main_overhead(args):
    rows = []
    for bc in ("pbc", "fxw", "flw"):
        o = overhead(bc, args.n, args.samples)
        miss = o["describe"] + o["match"]
        rows.append([bc, args.n, args.samples, f"{o['jam']:.2f}", f"{o['analyze']:.2f}", f"{o['key']:.3f}",
                     f"{o['describe']:.2f}", f"{o['match']:.2f}", f"{o['jam'] + o['analyze'] + o['key']:.2f}",
                     f"{o['jam'] + o['analyze'] + miss:.2f}"])
        print(*rows[-1], flush=True)
    pc = []
    for bc in ("pbc", "fxw", "flw"):
        ts = per_class(bc, args.n, args.classes)
        med = float(np.median([t for _, t in ts]))
        hyp = [t for s, t in ts if s == "hypostatic"]
        pc.append([bc, args.n, len(ts), f"{med:.2f}", f"{max(t for _, t in ts):.2f}",
                   f"{np.median(hyp):.2f}" if hyp else "-"])
        print(*pc[-1], flush=True)
    md = "\n".join([
        "## bench_catalog: per-sample and per-class cost of a discovery pass",
        (f"`python benchmarks/bench_catalog.py --overhead --n {args.n} --samples {args.samples} "
        f"--classes {args.classes}` on {machine()} (shared; compare columns of one run)."),
        ("ms per discovery sample, medians: jam (`protocol=\"discover\"`), contact analysis with the restart "
        "check (`discover.retry_unstable`), the exact key (`sampling.quick_key`); a key miss adds the "
        "float64 description (`sampling.describe`: refinement, phi_J, graph) and the classifier "
        "(WL hash + isomorphism).  A known key costs jam + analysis + key."),
        "",
        table(["bc", "N", "samples", "jam", "analysis", "key", "describe", "hash + iso", "sample (key hit)",
               "sample (key miss)"], rows),
        "",
        "Per-class work (`entries.new_entry`) on the first committed classes of catalog/<bc>/N<n>.json, s:",
        "",
        table(["bc", "N", "classes", "median s", "max s", "median s (hypostatic)"], pc),
    ])
    print(md)
    write_section("bench_catalog_overhead", md)


def main_phi_j(args):
    """Per-class work of hypostatic classes with each phi_J method, same classes, one run: the
    extrapolation of phi(p) to p = 0 (`onset._extrapolated`, the default) and the continuation to
    p = 1e-40 (the method before it, forced by refusing the extrapolation)."""
    from enumjam import onset

    ex = onset._extrapolated
    rows = []
    for bc, n in (("flw", 6), ("flw", 8)):
        res = {}
        for label, fn in (("extrapolation", ex), ("continuation", lambda *a, **k: None)):
            onset._extrapolated = fn
            res[label] = [t for s, t in per_class(bc, n, args.classes) if s == "hypostatic"]
        onset._extrapolated = ex
        a, b = res["extrapolation"], res["continuation"]
        rows.append([bc, n, len(a), f"{np.median(a):.2f}", f"{max(a):.2f}", f"{np.median(b):.2f}",
                     f"{max(b):.2f}", f"{np.median(b) / np.median(a):.1f}x"])
        print(*rows[-1], flush=True)
    md = "\n".join([
        "## bench_catalog: per-class work of hypostatic classes, by phi_J method",
        (f"`python benchmarks/bench_catalog.py --phi-j --classes {args.classes}` on {machine()}: "
         "`entries.new_entry` (50-digit refinement, phi_J to 40 digits, canonical form, verification) of the "
         "hypostatic classes among the first committed classes of each file, from their seeds; phi_J by the "
         "extrapolation of phi(p) from eight pressures (default) or by the continuation to p = 1e-40."),
        "",
        table(["bc", "N", "hypostatic classes", "extrapolation median s", "max s", "continuation median s",
               "max s", "ratio"], rows),
    ])
    print(md)
    write_section("bench_catalog_phi_j", md)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=None, help="default 60 (3000 with --dispatch)")
    ap.add_argument("--quick", action="store_true", help="N = 2, 4 only, 20 samples")
    ap.add_argument("--overhead", action="store_true", help="per-sample stages and per-class work instead")
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--classes", type=int, default=6)
    ap.add_argument("--phi-j", action="store_true", help="hypostatic per-class work by phi_J method")
    ap.add_argument("--dispatch", action="store_true", help="main-process cost of a task, batched or not")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    if args.samples is None:
        args.samples = 3000 if args.dispatch else 60
    if args.dispatch:
        return main_dispatch(args)
    if args.phi_j:
        return main_phi_j(args)
    if args.overhead:
        return main_overhead(args)
    ns = (2, 4) if args.quick else (2, 4, 6, 8)
    samples = 20 if args.quick else args.samples
    rate("fxw", 2, 4, 1)                       # compile / load the Numba cache
    rows, total = [], 0.0
    for bc in ("pbc", "fxw", "flw"):
        for n in ns:
            r1 = rate(bc, n, samples, 1)
            r2 = rate(bc, n, 2 * samples, 2)
            total += 1e4 / r2
            rows.append([bc, n, f"{r1:.1f}", f"{r2:.1f}", f"{r2 / r1:.2f}", f"{1e4 / r2 / 60:.1f}"])
            print(*rows[-1], flush=True)
    md = "\n".join([
        "## bench_catalog: sampling throughput",
        f"`python benchmarks/bench_catalog.py{' --quick' if args.quick else ''}` on {machine()}.",
        "Samples/s including classification and the per-class mpmath refinement of a fresh catalog.",
        "Short runs pay for discovering every class (mpmath refinement, phi_J continuation) on few samples;",
        "a 10^4-sample run amortises it, so these rates are lower bounds (compare the tqdm rates of",
        "`python catalog/generate.py --workers 2` quoted in catalog/README.md).",
        "",
        table(["bc", "N", "samples/s serial", "samples/s 2 workers", "speed-up", "min per 10^4 (2 workers)"], rows),
        "",
        (f"Estimated whole catalog (3 x N in {list(ns)} x 10^4 samples, 2 workers): {total / 60:.1f} min "
        f"(target: under 30 min)."),
    ])
    print(md)
    write_section("bench_catalog", md)


if __name__ == "__main__":
    main()
