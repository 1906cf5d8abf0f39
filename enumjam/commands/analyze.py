"""`enumjam analyze`: mechanics of every rattler-free packing of a catalog, into a companion file.

The companion holds, per packing, G0(theta), lambda(theta) (linear method, rest lengths ``--rest``,
fitted against the pressure named by ``pressure_kind``), the sinusoid fit, the rearrangements found
and the number of quartic modes, so that later statistics read data instead of recomputing it.  It
is written to ``--out FILE``, or by default into the user's cache directory
($XDG_CACHE_HOME or ~/.cache)/enumjam/mechanics/<bc>/N<n>.<rest>.<key>.mechanics.json, never into the
repository's catalog/ folder; <key> (`catalog_key`) names the catalog's content, so analysing another
catalog of the same boundary and N never replaces this one's companion.  An existing ``--out`` is
replaced only when it is a companion of the same catalog (a rerun), atomically and only by a complete
document; any other file there is refused in one line.

A catalog of hundreds of packings takes hours, so the work is kept as it is done: each packing's record
is appended (and fsynced) to ``<out>.<settings key>.partial.jsonl`` as soon as it is computed, with a
progress bar on stderr; an interrupt (Ctrl-C, SIGTERM, kill -9) loses at most the packing in hand, and
the same command run again takes the finished records from that file and computes only the rest.  The
file is named by the catalog's content and the settings (angles, pressures, rest lengths), so a run
with other settings never reads or replaces it; it is removed once the companion is written.
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from pathlib import Path

from ..errors import EnumjamError
from .common import check_output, emit_json, log_range, nonempty_text, positive_int


def register(sub):
    p = sub.add_parser("analyze", help="G0(theta), lambda(theta) and quartic modes of every catalog packing",
                       description="For every packing without rattlers: compression series, linear-response "
                                   "G(theta, p), lambda(theta), quartic modes; written beside the catalog.")
    p.add_argument("--catalog", type=nonempty_text, required=True, metavar="FILE",
                   help="catalog file, or a committed catalog's name such as fxw/N4")
    p.add_argument("--theta-steps", type=positive_int, default=32, metavar="K", help="theta = j pi/(2K), j < K")
    p.add_argument("--pressures", type=log_range, default="1e-7:1e-2:11", metavar="LO:HI:K",
                   help="log-spaced pressures")
    p.add_argument("--rest", default="fixed", choices=("fixed", "scaled"),
                   help="flw rest lengths above onset (docs/model.md protocol 2)")
    p.add_argument("--out", type=nonempty_text, metavar="FILE",
                   help="companion file (default: ~/.cache/enumjam/mechanics/<bc>/N<n>.<rest>.<key>.mechanics.json, "
                        "<key> naming the catalog's content)")
    p.add_argument("--json", action="store_true", help="also print the companion document")
    return p


def cache_dir() -> Path:
    """($XDG_CACHE_HOME or ~/.cache)/enumjam: outside any repository."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "enumjam"


CATALOG_KEY_FIELDS = ("bc", "n", "ratio", "eps_pp", "eps_pb", "eps_bb", "p_target")


def catalog_key(cat: dict) -> str:
    """12 hex digits of the SHA-256 of what a companion's numbers depend on: the catalog's boundary, N, size
    ratio, stiffnesses and target pressure, and each packing's id and phi_J (40 digits).  Two catalogs of
    the same boundary and N get different keys unless they hold the same packings; a catalog that gains
    packings gets a new key (its old companion stays, still valid for the packings it analysed)."""
    head = [cat.get(k) for k in CATALOG_KEY_FIELDS]
    packs = sorted((int(e["id"]), str(e.get("phi_J"))) for e in cat.get("packings", []))
    blob = json.dumps([head, packs], sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def companion_dir(cat: dict) -> Path:
    """<cache>/mechanics/<bc>: where the default companions of a boundary's catalogs go."""
    return cache_dir() / "mechanics" / str(cat.get("bc"))


def companion_path(cat, rest: str = "fixed") -> Path:
    """Default companion file of a catalog (the loaded document or its path):
    <cache>/mechanics/<bc>/N<n>.<rest>.<catalog_key>.mechanics.json."""
    if not isinstance(cat, dict):
        cat = json.loads(Path(cat).read_text())
    return companion_dir(cat) / f"N{cat.get('n')}.{rest}.{catalog_key(cat)}.mechanics.json"


def analyze_catalog(cat: dict, thetas, pressures, entry_cell, rest: str = "fixed", done: dict | None = None,
                    on_result=None, progress=None) -> dict:
    """The companion document of a loaded catalog (``entry_cell(cat, id)`` gives a packing's Cell).

    ``done`` (id -> ("packing" | "skipped", record)) holds records computed before, taken as they are;
    ``on_result(kind, record)`` is called for each record computed here, as soon as it is; ``progress``
    (tqdm's interface) is advanced once per packing."""
    done = done or {}
    packings, skipped = [], []
    for e in sorted(cat.get("packings", []), key=lambda e: e["id"]):
        if e["id"] in done:
            kind, rec = done[e["id"]]
            (packings if kind == "packing" else skipped).append(rec)
        else:
            kind, rec = _analyze_one(cat, e, thetas, pressures, entry_cell, rest)
            (packings if kind == "packing" else skipped).append(rec)
            if on_result is not None:
                on_result(kind, rec)
        if progress is not None:
            progress.update(1)
    return {"format": "enumjam-mechanics-1", "bc": cat.get("bc"), "n": cat.get("n"), "ratio": cat.get("ratio"),
            "eps_pb": cat.get("eps_pb"), "eps_bb": cat.get("eps_bb"), "method": "linear", "rest": rest,
            "theta": list(map(float, thetas)), "pressures": list(map(float, pressures)),
            "packings": packings, "skipped": skipped}


def _analyze_one(cat, e, thetas, pressures, entry_cell, rest) -> tuple:
    """("packing", record) of one catalog entry, or ("skipped", {id, reason})."""
    from ..mechanics.compression import modulus_study
    from ..mechanics.modes import quartic_analysis

    if int(e.get("n_rattlers", 0)) > 0:
        return "skipped", {"id": e["id"], "reason": f"{e['n_rattlers']} rattler(s)"}
    t0 = time.perf_counter()
    cell = entry_cell(cat, e["id"])
    try:
        m = modulus_study(cell, thetas, pressures, "linear", rest=rest)
        q = quartic_analysis(cell)
    except EnumjamError as exc:
        return "skipped", {"id": e["id"], "reason": str(exc)}
    return "packing", {
        "id": e["id"], "phi_J": e.get("phi_J"), "stability": q["stability"], "n_contacts": q["n_contacts"],
        "n_dof": q["n_dof"],
        "n_quartic": q["n_quartic"], "expected_quartic": q["expected_quartic"],
        "quartic_modes": q["quartic_modes"],
        "G0": m["G0"], "lambda": m["lambda"], "lambda_fit_1mR2": m["lambda_fit_1mR2"],
        "lambda_onset": m.get("lambda_onset"), "lambda_a": m["lambda_a"], "theta_0": m["theta_0"],
        "lambda_dc": m["lambda_dc"], "fit_r2": m["fit_r2"], "lambda_fourier": m.get("lambda_fourier"),
        "pressure_kind": m["pressure_kind"], "pressure_fit": m["pressure_fit"],
        "pressure_granular": m["pressure_granular"], "pressure_total": m["pressure_total"],
        "rearrangements": m["rearrangements"], "unstable": m["unstable"],
        "compression_failed": m["compression_failed"], "pressures": m["pressures"],
        "n_used": m["n_used"], "usable": m["usable"], "G": m["G"], "C": m["C"],
        "seconds": time.perf_counter() - t0,
    }


def partial_path(out: Path, cat: dict, thetas, pressures, rest: str) -> Path:
    """Where the finished records of an analysis in progress are kept: ``<out>.<key>.partial.jsonl``,
    key = 12 hex digits of a SHA-256 over the catalog's content key and the settings."""
    settings = [catalog_key(cat), [float(t) for t in thetas], [float(p) for p in pressures], rest]
    key = hashlib.sha256(json.dumps(settings).encode()).hexdigest()[:12]
    return out.with_name(f"{out.name}.{key}.partial.jsonl")


def read_partial(path: Path, ids) -> dict:
    """id -> (kind, record) of the records a partial file holds for packings of ``ids`` (a line cut by
    a kill at its end is removed: that packing is computed again, `io.jsonl_records`)."""
    from ..io import jsonl_records

    out = {}
    for rec in jsonl_records(path, "partial analysis"):
        if rec.get("id") in ids and rec.get("kind") in ("packing", "skipped"):
            out[rec["id"]] = (rec.pop("kind"), rec)
    return out


def _append(path: Path, kind: str, rec: dict) -> None:
    """One record as one line, flushed and fsynced before the next packing starts."""
    line = json.dumps({"kind": kind, **rec}, default=lambda o: o.item() if hasattr(o, "item") else o.tolist())
    with open(path, "a") as fh:
        fh.write(line + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def check_replaceable(out: Path, cat: dict, rest: str) -> None:
    """An existing ``out`` is replaced only when it is a companion computed from this catalog under the
    same rest-length reading (a rerun); any other file -- a catalog, another catalog's or reading's
    companion, anything else -- is refused in one line."""
    from ..gallery import companion_of
    from ..io import existing_document

    doc = existing_document(out, "enumjam-mechanics-1")
    if doc is None:
        return
    if not (doc is not False and companion_of(doc, cat) and doc.get("rest") == rest):
        raise EnumjamError(f"--out {out} exists and is not a mechanics companion of this catalog with rest "
                           f"lengths {rest!r}: choose another --out (or remove the file)")


def run(args):
    from .. import catalog as C
    from ..library import resolve
    from ..mechanics.compression import parse_pressures, theta_grid
    from ..progress import progress_bar
    source = resolve(args.catalog)
    cat = C.load(source)
    thetas, pressures = theta_grid(args.theta_steps), parse_pressures(args.pressures)
    out = Path(args.out) if args.out is not None else companion_path(cat, args.rest)
    check_output(out, "--out")
    check_replaceable(out, cat, args.rest)
    cells = {e["id"]: C.entry_cell(cat, e["id"]) for e in cat["packings"]}   # all valid, before any work
    out.parent.mkdir(parents=True, exist_ok=True)
    part = partial_path(out, cat, thetas, pressures, args.rest)
    done = read_partial(part, {e["id"] for e in cat["packings"]})
    bar = progress_bar(len(cat["packings"]), initial=len(done), desc="analyze", unit="packing")
    try:
        doc = analyze_catalog(cat, thetas, pressures, lambda _, pid: cells[pid], rest=args.rest, done=done,
                              on_result=lambda kind, rec: _append(part, kind, rec), progress=bar)
    finally:
        bar.close()
    doc["catalog"] = str(source)
    C.atomic_write_json(out, doc)        # strict JSON, atomic replace
    part.unlink(missing_ok=True)
    if done:
        print(f"{len(done)} packings taken from the partial analysis {part}", file=sys.stderr)
    if args.json:
        emit_json(doc)
    else:
        print(f"{args.catalog}: {len(doc['packings'])} packings analysed, {len(doc['skipped'])} skipped -> {out}")
        for p in doc["packings"]:
            lam = p["lambda"] or [float("nan")]
            print(f"  id {p['id']:>3} {p['stability']:>11}  quartic {p['n_quartic']} "
                  f"(expected {p['expected_quartic']})  "
                  f"lambda in [{min(lam):.3g}, {max(lam):.3g}]  rearrangements {len(p['rearrangements'])}  "
                  f"unstable {len(p['unstable'])}")
    return 0
