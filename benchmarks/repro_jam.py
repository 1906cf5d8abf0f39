"""Before/after reproducibility check of the jamming protocol.

    python benchmarks/repro_jam.py --dump FILE.json [--seeds 30] [--ns 4 8] [--protocol paper]
    python benchmarks/repro_jam.py --compare BEFORE.json AFTER.json

``--dump`` jams seeds 0..S-1 for each boundary and N with whatever `enumjam` is importable (run the
old code with PYTHONPATH pointing at a copy of it) and records phi at target, pressure, the contact
network and timings.  ``--compare`` reports, per boundary and N, how many seeds reach the same
contact network (sorted edge list) and the largest |phi_after - phi_before|.  Numba caches a kernel by
its own file: after editing only a helper module it inlines, clear ``enumjam/**/__pycache__/*.nb[ic]``
(or dump from a fresh copy) so that the dump runs the new code (docs/internals.md).
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np


def dump(path, seeds, ns, protocol):
    import os

    import enumjam
    from enumjam.contacts import analyze
    from enumjam.fire import FireParams
    from enumjam.protocols import jam
    over = json.loads(os.environ.get("REPRO_FIRE", "{}"))  # FireParams overrides (sensitivity tests)
    fire = FireParams(**over)
    out = {"enumjam": enumjam.__file__, "protocol": protocol, "rows": []}
    jam("fxw", 4, seed=0)  # compile
    for bc in ("pbc", "fxw", "flw"):
        for n in ns:
            for s in range(seeds):
                t0 = time.perf_counter()
                r = jam(bc, n, seed=s, protocol=protocol, fire=fire)
                dt = time.perf_counter() - t0
                net = analyze(r.cell)
                out["rows"].append(dict(bc=bc, n=n, seed=s, status=r.status, phi=r.cell.phi(),
                                        pressure=r.pressure, n_contacts=net.n_contacts,
                                        edges=sorted(map(str, net.edges())), seconds=dt,
                                        steps=r.n_fire_steps, ncomp=r.n_compressions,
                                        x=r.cell.x.tolist()))
            rows = [q for q in out["rows"] if q["bc"] == bc and q["n"] == n]
            print(f"{bc} N={n}: median {1e3 * np.median([q['seconds'] for q in rows]):.1f} ms, "
                  f"median steps {np.median([q['steps'] for q in rows]):.0f}", flush=True)
    with open(path, "w") as f:
        json.dump(out, f)


def compare(a, b):
    A = {(q["bc"], q["n"], q["seed"]): q for q in json.load(open(a))["rows"]}
    B = {(q["bc"], q["n"], q["seed"]): q for q in json.load(open(b))["rows"]}
    groups = sorted({k[:2] for k in A if k in B})
    print("| bc | N | seeds | same status | same contact network | max abs dphi | max abs dx | "
          "median ms before | median ms after | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for g in groups:
        ks = [k for k in A if k[:2] == g and k in B]
        st = sum(A[k]["status"] == B[k]["status"] for k in ks)
        net = sum(A[k]["edges"] == B[k]["edges"] for k in ks)
        dphi = max(abs(A[k]["phi"] - B[k]["phi"]) for k in ks)
        dx = max(float(np.max(np.abs(np.subtract(A[k]["x"], B[k]["x"])))) for k in ks)
        ta = np.median([A[k]["seconds"] for k in ks]) * 1e3
        tb = np.median([B[k]["seconds"] for k in ks]) * 1e3
        print(f"| {g[0]} | {g[1]} | {len(ks)} | {st} | {net} | {dphi:.1e} | {dx:.1e} | {ta:.1f} | "
              f"{tb:.2f} | {ta / tb:.0f}x |")
        for k in ks:
            if A[k]["edges"] != B[k]["edges"] or abs(A[k]["phi"] - B[k]["phi"]) > 1e-8:
                print(f"   differs: seed {k[2]}: phi {A[k]['phi']:.10f} -> {B[k]['phi']:.10f}, "
                      f"Nc {A[k]['n_contacts']} -> {B[k]['n_contacts']}, status "
                      f"{A[k]['status']} -> {B[k]['status']}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--dump")
    ap.add_argument("--compare", nargs=2)
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--ns", type=int, nargs="+", default=[4, 8])
    ap.add_argument("--protocol", default="paper")
    a = ap.parse_args()
    if a.dump:
        dump(a.dump, a.seeds, a.ns, a.protocol)
    if a.compare:
        compare(*a.compare)
