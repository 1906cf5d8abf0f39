"""Regenerate the committed catalog: every distinct packing for N = 2, 4, 6, 8 and pbc, fxw, flw (+ pbc N = 10).

    python catalog/generate.py [--pass paper|discover|both] [--workers 1] [--only flw:8 ...]

Two passes per (boundary, N):

* paper: the paper protocol to --samples (10^4) samples: the frequencies (`count`) the paper's
  statistics use.  Resumes from catalog/<bc>/N<n>.log.jsonl.
* discover: the discovery protocol (`enumjam.discover`), extended by --chunk samples at a time until
  the catalog is `complete` (Good-Turing unseen probability of its samples below 1e-5, every paper
  class reached, and at least `enumjam.catalog.COMPLETE_MIN_DISCOVER` samples: 10^5 at N <= 4,
  5 x 10^5 at N = 6, 10^6 at N >= 8), or --max-discover (default 5 x 10^6).  Adds `discover_count`,
  new classes (count 0) and the completeness estimates.
  Resumes from catalog/<bc>/N<n>.discover.log, with the sampler version that log was started with
  (`pass_version`; a complete pass is left as it is, and a pass of the current sampler starts once the
  old log is archived as N<n>.discover-v<k>.log).  Every part of it (a chunk, or the part an interrupt
  ended) appends a line to catalog/<bc>/N<n>.discover.runs.jsonl: samples and classes before and
  after, wall and CPU seconds, sampler version (`record_part`); `studies/discovery_rates.py` reads them.

``--rebuild`` rewrites every catalog file from its logs with the current code and samples nothing (a pass
stopped inside a chunk keeps the request it was working to).
The order is small N first (`ORDER`).  An interrupted generation loses nothing: rerun the same command
(progress bars show each pass).  catalog/README.md's table is rewritten after every chunk.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from enumjam import catalog as C
from enumjam.errors import EnumjamError
from enumjam.report import write_section
from enumjam.sampling import enumerate_packings

HERE = Path(__file__).resolve().parent

ORDER = [(bc, n) for n in (2, 4, 6, 8) for bc in ("pbc", "fxw", "flw")]
DISCOVER_ORDER = ORDER + [("pbc", 10), ("fxw", 10)]
PAPER_N = (2, 4, 6, 8)                       # the paper pass covers these N


def summary_table() -> str:
    rows = [("| boundary | N | paper samples | rejected | discovery samples | rejected | packings | "
             "only by discovery | isostatic | hypostatic | hyperstatic | seen once | Good-Turing unseen | "
             "Chao1 | complete |"),
            "|" + "---|" * 15]
    for bc, n in sorted(DISCOVER_ORDER, key=lambda t: (("pbc", "fxw", "flw").index(t[0]), t[1])):
        f = HERE / bc / f"N{n}.json"
        if not f.exists():
            rows.append(f"| {bc} | {n} | - | - | - | - | not yet generated | | | | | | | | |")
            continue
        c = C.load(f)
        b, k = c["by_stability"], c["completeness"]
        only = sum(1 for e in c["packings"] if e["count"] == 0)
        rows.append(f"| {bc} | {n} | {c['samples']} | {c['rejected']} | {c.get('discover_samples', '-')} | "
                    f"{c.get('discover_rejected', '-')} | {len(c['packings'])} | {only} | {b['isostatic']} | "
                    f"{b['hypostatic']} | {b['hyperstatic']} | {k['singletons']} | {k['good_turing_unseen']:.1e} | "
                    f"{k['chao1']:.1f} | {'yes' if k['complete'] else 'no'} |")
    return "\n".join(rows)


def equivalence_table() -> str:
    """Paper against discovery class frequencies for every file that has both passes."""
    rows = [("| boundary | N | paper samples | discovery samples | classes paper | classes discovery | in both | "
             "only discovery | TVD | chi-square (dof) | p-value |"), "|" + "---|" * 11]
    for bc, n in sorted(ORDER, key=lambda t: (("pbc", "fxw", "flw").index(t[0]), t[1])):
        f = HERE / bc / f"N{n}.json"
        if not f.exists():
            continue
        c = C.load(f)
        if not c.get("discover_samples"):
            continue
        q = C.compare_passes(c)
        only = q["classes_discover"] - q["classes_both"]
        chi = "-" if q["chi2"] is None else f"{q['chi2']:.4g} ({q['dof']})"
        pv = "-" if q["p_value"] is None else f"{q['p_value']:.2g}"
        tvd = "-" if q["tvd"] is None else f"{q['tvd']:.3f}"
        rows.append(f"| {bc} | {n} | {q['paper_samples']} | {q['discover_samples']} | {q['classes_paper']} | "
                    f"{q['classes_discover']} | {q['classes_both']} | {only} | {tvd} | {chi} | {pv} |")
    return "\n".join(rows)


def write_readme():
    readme = HERE / "README.md"
    write_section(readme, "table", summary_table(), header="# Catalog\n")
    write_section(readme, "equivalence", equivalence_table(), header="# Catalog\n")


def paper_pass(bc, n, samples, workers):
    out = HERE / bc / f"N{n}.json"
    enumerate_packings(bc, n, samples, out, workers=workers)
    write_readme()


def _logged(log: Path) -> int:
    return max(0, log.read_text().count("\n") - 1) if log.exists() else 0     # samples already logged


def _n_classes(out: Path) -> int:
    return len(C.load(out)["packings"]) if out.exists() else 0


def log_version(out: Path) -> int | None:
    """The sampler version the discovery log of ``out`` was started with (None: no log, or a first line
    that is not a log's meta line, which the pass itself refuses)."""
    import json

    log = C.discover_log_path(out)
    if not log.exists():
        return None
    with open(log) as fh:
        head = fh.readline()
    try:
        return int(json.loads(head).get("discover_version", 1))
    except (ValueError, AttributeError):
        return None


def pass_version(out: Path, bc: str) -> int:
    """The sampler version of the discovery pass of ``out``: the one its log was started with (a pass
    resumes at its own version and never mixes samplers; archive the log as N<n>.discover-v<k>.log to
    start a pass of the current one), or the current one (`enumjam.discover.VERSION`) when there is no
    log or the current version ``extends`` the log's (the pass then upgrades the log)."""
    from enumjam.discover import SAMPLERS, VERSION

    version = log_version(out)
    if version is None or SAMPLERS[bc][VERSION[bc]].get("extends") == version:
        return VERSION[bc]
    return version


def record_part(out: Path, bc: str, n: int, workers: int, since: dict, version: int) -> dict:
    """Append what one part of a discovery pass did to its run record (`catalog.discover_runs_path`):
    the samples it added ([from, to)), the classes before and after, wall and CPU seconds (`_cpu_seconds`),
    the sampler version and the machine's cores; written after every chunk and on an interrupt (not for a
    run refused before any work, nor after a kill -9), so rates (samples per second, new classes per CPU
    minute) can be read off the data.  A SIGINT or SIGTERM that arrives while it is made is raised once
    it is written (`guard.signals_deferred`)."""
    from enumjam.guard import signals_deferred

    with signals_deferred():           # an interrupt here is raised once the record is written
        return _record_part(out, bc, n, workers, since, version)


def _record_part(out: Path, bc: str, n: int, workers: int, since: dict, version: int) -> dict:
    import json
    import os
    import platform

    cpu = _cpu_seconds()
    rec = {"bc": bc, "n": n, "samples": [since["samples"], _logged(C.discover_log_path(out))],
           "classes": [since["classes"], _n_classes(out)], "wall_s": round(time.time() - since["wall"], 3),
           "cpu_s": round(cpu - since["cpu"], 3), "workers": workers,
           "discover_version": version,
           "cores": os.cpu_count(), "machine": platform.machine(),
           "ended": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    if rec["samples"][1] > rec["samples"][0]:
        with open(C.discover_runs_path(out), "a") as fh:
            fh.write(json.dumps(rec) + "\n")
    return rec


def _cpu_seconds() -> float:
    """User + system CPU seconds of this process and of its finished children (the pool workers of a
    pass, counted once the pool has shut down)."""
    import resource

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ru.ru_utime + ru.ru_stime


def _mark(out: Path) -> dict:
    return {"samples": _logged(C.discover_log_path(out)), "classes": _n_classes(out), "wall": time.time(),
            "cpu": _cpu_seconds()}


def discover_pass(bc, n, chunk, max_samples, workers):
    out = HERE / bc / f"N{n}.json"
    done = _logged(C.discover_log_path(out))
    version = pass_version(out, bc)
    target = max(chunk, -(-done // chunk) * chunk)
    keys = {}                          # exact keys -> class ids, carried from chunk to chunk
    while True:
        since = _mark(out)
        refused = False
        try:
            cat = enumerate_packings(bc, n, target, out, workers=workers, protocol="discover",
                                     discover_version=version, keys=keys)
        except EnumjamError:           # refused before any work (or stopped by a replaced log): not a part
            refused = True
            raise
        finally:                       # an interrupted part is recorded too (its samples are saved)
            if not refused:
                try:
                    record_part(out, bc, n, workers, since, version)
                except (OSError, EnumjamError, ValueError) as exc:
                    print(f"generate.py: the run record of this part was not written ({exc})", file=sys.stderr)
        write_readme()
        if cat["completeness"]["complete"] or target >= max_samples:
            return cat
        target = min(target + chunk, max_samples)


def rebuild(bc, n):
    """Rewrite catalog/<bc>/N<n>.json from its logs with the current code, sampling nothing (both passes'
    counts, archived passes, the entry fields the code derives, e.g. ``seed_version``)."""
    out = HERE / bc / f"N{n}.json"
    if not out.exists():
        return None
    cat = C.load(out)
    if cat["samples"] > 0:
        return enumerate_packings(bc, n, cat["samples"], out, seed=cat["seed"], progress=False)
    logged = _logged(C.discover_log_path(out))
    # the log's own sampler version: a rebuild never upgrades a log (that retakes samples)
    version = log_version(out)
    # a pass stopped mid-chunk asked for more than it logged: the file keeps that request, nothing is sampled
    requested = max(logged, int(cat.get("discover_samples_requested", 0)))
    return enumerate_packings(bc, n, logged, out, seed=cat["seed"], protocol="discover", progress=False,
                              discover_version=version, requested=requested)


def _target(text: str) -> tuple:
    bc, _, n = text.partition(":")
    try:
        return bc, int(n)
    except ValueError:
        raise argparse.ArgumentTypeError(f"want BOUNDARY:N, e.g. flw:8, got {text!r}") from None


def main(argv=None):
    # enumjam's own parser: bad input is one line on stderr and exit 2
    from enumjam.cli import _Parser
    from enumjam.validate import positive_int

    ap = _Parser(prog="generate.py", description=__doc__.splitlines()[0])
    ap.add_argument("--pass", dest="which", choices=("paper", "discover", "both"), default="both")
    ap.add_argument("--samples", type=positive_int, default=10_000, help="paper-pass samples")
    ap.add_argument("--chunk", type=positive_int, default=50_000, help="discovery samples per extension")
    # a cap on a pass, not a target: the flw N = 8 forecast asks for >= 2.3 x 10^6 samples and the
    # forecasts of these passes have come out optimistic (docs/discovery.md)
    ap.add_argument("--max-discover", type=positive_int, default=5_000_000,
                    help="most discovery samples a pass takes when it is not complete before")
    ap.add_argument("--workers", type=positive_int, default=1)
    ap.add_argument("--only", nargs="*", type=_target, default=None, help="e.g. flw:8 pbc:10")
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument("--rebuild", action="store_true", help="rewrite every catalog file from its logs (no sampling)")
    args = ap.parse_args(argv)
    if args.table_only:
        write_readme()
        return 0
    only = args.only or None
    from enumjam.cell import validate

    for bc, n in only or ():             # every target is checked before any work
        validate(bc, n, 1.4)
    if args.rebuild:
        for bc, n in only or DISCOVER_ORDER:
            rebuild(bc, n)
        write_readme()
        return 0
    if args.which in ("paper", "both"):
        for bc, n in only or ORDER:
            if n in PAPER_N:
                paper_pass(bc, n, args.samples, args.workers)
    if args.which in ("discover", "both"):
        for bc, n in only or DISCOVER_ORDER:
            discover_pass(bc, n, args.chunk, args.max_discover, args.workers)
    return 0


def run(argv=None) -> int:
    """`main` with the command line's exits: a refused file one line and 2, an interrupt 130 / 143
    (every finished sample is saved by the pass itself; rerun the same command to resume)."""
    from enumjam.errors import EnumjamError
    from enumjam.guard import Terminated, install_signal_handlers

    install_signal_handlers()
    try:
        return main(argv)
    except EnumjamError as exc:
        print(f"generate.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print("generate.py: interrupted; finished work is saved (rerun the same command to resume)",
              file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130


if __name__ == "__main__":
    sys.exit(run())
