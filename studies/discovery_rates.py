"""Rates and completeness of the committed discovery passes, read off the data.

    python studies/discovery_rates.py [--write]

For every committed catalog with a discovery pass: samples, the run record of the pass
(catalog/<bc>/N<n>.discover.runs.jsonl, one line per part that `catalog/generate.py` ran: samples and
classes before and after, wall and CPU seconds) summed into samples per CPU second and new classes per
CPU minute, the packings new to the catalog among the last 10^5 samples (how fast discovery still
finds packings), and
completeness before (the paper pass's 10^4 samples: `completeness_paper`) and after (the discovery
samples: `completeness`), and for a pass not yet complete two forecasts of the samples it needs: the
Chao-Jost coverage extrapolation of its discovery counts (`enumjam.catalog.samples_to_complete`) and the
power law of its Good-Turing curve over the last half of the pass (`power_law_samples`), each beside a
backtest: made from the first half of the pass's accepted samples (`accepted_classes`: the log's
classes with the catalog's verdicts applied), the unseen probability it predicted for the end of the
pass against the Good-Turing estimate the catalog file records there.  A second table (<!-- tail --> block) says
what the rarest packings are: the classes reached once against those reached at least 10 times.
Passes run before the record existed have no rates ("-").  --write replaces both blocks of
docs/discovery.md; otherwise prints them.
"""
from __future__ import annotations

import json
import math
import sys
from collections import Counter
from pathlib import Path

from enumjam import catalog as C
from enumjam.report import table as md_table
from enumjam.report import write_section

ROOT = Path(__file__).resolve().parents[1]
BCS = ("pbc", "fxw", "flw")


def runs(path: Path) -> list:
    f = C.discover_runs_path(path)
    return [json.loads(line) for line in f.read_text().splitlines() if line.strip()] if f.exists() else []


def last_new(cat: dict, classes: list, window: int = 100_000):
    """Packings new to the catalog (found by neither the paper pass nor an archived discovery pass) whose
    first sample of this pass lies in its last ``window`` samples (None when the pass is shorter than
    two windows): how fast the pass still finds packings at its end."""
    if len(classes) < 2 * window:
        return None
    earlier = {e["id"] for e in cat["packings"] if e["count"] > 0
               or any(e.get(f"discover_{k}_count", 0) > 0 for k in cat.get("discover_archived", {}))}
    first = {}
    for i, c in enumerate(classes):
        if c >= 0 and c not in first:
            first[c] = i
    return sum(1 for c, i in first.items() if i >= len(classes) - window and c not in earlier)


def forecast(cat: dict, classes: list) -> tuple:
    """(samples the pass needs for Good-Turing < `C.COMPLETE_P0` by the coverage extrapolation and by the
    power law of its Good-Turing curve, "-" when its estimate is already below or the forecast cannot
    tell; each forecast's "predicted / observed" unseen probability at the pass's end as made from its
    first half, "-" when that half gives nothing to extrapolate from).  Sample counts are accepted
    samples (rejected and failed ones left out), as for the Good-Turing estimate."""
    counts = [e.get("discover_count", 0) for e in cat["packings"]]
    n = sum(counts)
    observed = cat["completeness"]["good_turing_unseen"]
    need = law = "-"
    acc = C.accepted_classes(cat, classes)
    if observed >= C.COMPLETE_P0:
        total = C.samples_to_complete(counts, n)
        need = f"{total:,}" if total > n else "-"
        fit = C.power_law_fit(acc)
        b, total = fit[0], C.power_law_samples(acc, fit=fit)
        law = f"{total:,} (k^{b:.2f})" if total > n else "-"
    half = len(acc) // 2
    early = list(Counter(acc[:half]).values())
    A = C.coverage_decay(early, half)
    coverage = "-"
    if A is not None and 0.0 < A < 1.0:
        predicted = C.unseen_after(early, half, len(acc) - half)
        coverage = f"{predicted:.1e} / {observed:.1e}"
    b, a = C.power_law_fit(acc[:half])
    power = "-" if b != b else f"{math.exp(a) * len(acc) ** b:.1e} / {observed:.1e}"
    return need, law, coverage, power


def row(path: Path, cat: dict) -> list | None:
    """The rates row of the catalog ``cat`` read from ``path`` (None without a discovery pass)."""
    if not cat.get("discover_samples"):
        return None
    classes, version = C.pass_classes(path, cat)
    rs = [r for r in runs(path) if r.get("discover_version", 1) == version]     # this pass's parts only
    cpu = sum(r["cpu_s"] for r in rs)
    done = sum(r["samples"][1] - r["samples"][0] for r in rs)
    new = sum(r["classes"][1] - r["classes"][0] for r in rs)
    rate = f"{done / cpu:.0f}" if cpu > 0 else "-"
    per_min = f"{new / (cpu / 60):.2f} ({new} in {cpu / 3600:.2f} CPU h)" if cpu > 0 else "-"
    tail = last_new(cat, classes)
    b, a = cat["completeness_paper"], cat["completeness"]

    def comp(c):
        return f"{c['singletons']} / {c['good_turing_unseen']:.1e} / {c['chao1']:.1f}"

    need, law, coverage, power = forecast(cat, classes)
    return [cat["bc"], cat["n"], f"{cat['discover_samples']:,}", len(cat["packings"]), rate, per_min,
            "-" if tail is None else tail, comp(b), comp(a), "yes" if a["complete"] else "no", need, law,
            coverage, power]


HEADER = ["bc", "N", "discovery samples", "packings", "samples / CPU s", "new classes / CPU min",
          "new in the last 10^5 samples", "before: singletons / Good-Turing / Chao1 (paper pass)",
          "after (discovery)", "complete", "forecast: samples for Good-Turing < 1e-5 (coverage)",
          "forecast (power law of the Good-Turing curve, its exponent)",
          "backtest from half the pass, coverage: predicted / observed unseen at its end", "backtest, power law"]


def catalog_paths() -> list:
    """Every committed catalog file, by boundary and then N."""
    return [path for bc in BCS
            for path in sorted((ROOT / "catalog" / bc).glob("N*.json"), key=lambda p: int(p.stem[1:]))]


def catalogs() -> list:
    """(path, catalog) of every committed catalog file, each read once."""
    return [(path, C.load(path)) for path in catalog_paths()]


def table(cats: list) -> str:
    return md_table(HEADER, [r for r in (row(path, cat) for path, cat in cats) if r])


def tail_row(cat: dict, common: int = 10) -> list | None:
    """What the rarest packings of a pass are: the classes its discovery samples reached once against
    those reached at least ``common`` times -- how many, median and range of phi_J, the fraction
    without rattlers, and iso / hypo / hyper (None for a file with no singleton)."""
    rare = [e for e in cat["packings"] if e.get("discover_count", 0) == 1]
    often = [e for e in cat["packings"] if e.get("discover_count", 0) >= common]
    if not rare or not often:
        return None

    def describe(group):
        import numpy as np

        phi = np.array([float(e["phi_J"]) for e in group])
        st = [sum(1 for e in group if e["stability"] == k) for k in ("isostatic", "hypostatic", "hyperstatic")]
        free = sum(1 for e in group if e["n_rattlers"] == 0) / len(group)
        return [len(group), f"{np.median(phi):.3f} [{phi.min():.3f}, {phi.max():.3f}]", f"{free:.2f}",
                " / ".join(map(str, st))]

    return [cat["bc"], cat["n"], f"{cat['discover_samples']:,}", *describe(rare), *describe(often)]


TAIL_HEADER = ["bc", "N", "discovery samples", "seen once", "phi_J median [range]", "rattler-free",
               "iso / hypo / hyper", "seen >= 10 times", "phi_J median [range]", "rattler-free",
               "iso / hypo / hyper"]


def tail_table(cats: list) -> str:
    return md_table(TAIL_HEADER, [r for r in (tail_row(cat) for _, cat in cats) if r])


def main(argv=None) -> int:
    from enumjam.cli import _Parser

    ap = _Parser(prog="discovery_rates.py", description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite the rates block of docs/discovery.md")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:          # the parser's one line is printed; --help exits 0
        return int(exc.code or 0)
    from enumjam.errors import EnumjamError

    try:
        cats = catalogs()                           # every file read (once) before anything is written
        rates, tail = table(cats), tail_table(cats)
    except EnumjamError as exc:                     # a corrupt catalog file: one line, nothing written
        print(f"discovery_rates.py: {exc}", file=sys.stderr)
        return 2
    if args.write:
        write_section(ROOT / "docs" / "discovery.md", "rates", rates)
        write_section(ROOT / "docs" / "discovery.md", "tail", tail)
    else:
        print(rates)
        print()
        print(tail)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
