"""Catalog throughput: samples per second per N and boundary, serial and with 2 workers.

    python benchmarks/bench_catalog.py [--samples 60] [--quick]

Each measurement runs `enumjam.sampling.enumerate_packings` into a fresh temporary catalog (so the
per-class mpmath work of a first run is included, as in a real run) and reports samples/s.  The
estimate of the whole catalog (3 boundaries x N = 2, 4, 6, 8 x 10^4 samples) is the sum of
10^4 / rate at 2 workers.  Also reads the wall time the committed catalog logs recorded, if any.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._results import machine, table, write_section  # noqa: E402
from enumjam.sampling import enumerate_packings  # noqa: E402


def rate(bc, n, samples, workers):
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        enumerate_packings(bc, n, samples, Path(d) / "c.json", seed=99, workers=workers, progress=False)
        return samples / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=60)
    ap.add_argument("--quick", action="store_true", help="N = 2, 4 only, 20 samples")
    args = ap.parse_args(argv)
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
        f"Estimated whole catalog (3 x N in {list(ns)} x 10^4 samples, 2 workers): {total / 60:.1f} min "
        f"(target: under 30 min).",
    ])
    print(md)
    write_section("bench_catalog", md)


if __name__ == "__main__":
    main()
