"""Paper against discovery at one (boundary, N): a discovery pass over a copy of the committed catalog.

    python studies/discovery_equivalence.py --n 4 --samples 3000 [--bcs pbc fxw flw]

Copies catalog/<bc>/N<n>.json and its log to a temporary folder, runs `enumerate_packings(...,
protocol="discover")` for --samples samples and prints the class sets, the paper classes the pass
missed (with their paper counts), the classes it found that the paper pass did not, TVD and chi-square
(`enumjam.catalog.compare_passes`) and samples per CPU second.  The committed files are not touched.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from enumjam import catalog as C
from enumjam.sampling import enumerate_packings

ROOT = Path(__file__).resolve().parents[1] / "catalog"


def run(bc: str, n: int, samples: int) -> dict:
    with tempfile.TemporaryDirectory() as d:
        for suffix in (".json", ".log.jsonl"):
            shutil.copy(ROOT / bc / f"N{n}{suffix}", Path(d) / f"N{n}{suffix}")
        t0 = time.process_time()
        cat = enumerate_packings(bc, n, samples, Path(d) / f"N{n}.json", protocol="discover", progress=False)
        cpu = time.process_time() - t0
    q = C.compare_passes(cat)
    q["missed"] = [(e["id"], e["count"]) for e in cat["packings"] if e["count"] > 0 and e["discover_count"] == 0]
    q["only_discovery"] = [e["id"] for e in cat["packings"] if e["count"] == 0]
    q["samples_per_cpu_s"] = samples / cpu
    return q


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--samples", type=int, default=3000)
    ap.add_argument("--bcs", nargs="+", default=["pbc", "fxw", "flw"])
    a = ap.parse_args(argv)
    for bc in a.bcs:
        print(bc, a.n, run(bc, a.n, a.samples), flush=True)


if __name__ == "__main__":
    main()
