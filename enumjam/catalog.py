"""The catalog of distinct packings: schema, atomic writes, the resume log, completeness estimates.

A catalog file (``catalog/<bc>/N<n>.json``) holds the run's parameters and one entry per distinct
packing (see `entry_fields`).  Beside it, ``N<n>.log.jsonl`` is the append-only resume log: one line per
finished sample ``{"i", "seed", "class"}`` (class -1: rejected as not mechanically stable, -2: the
protocol failed) and one line per new class with its full entry.  The catalog is rebuilt from the log,
so an interrupted run resumes without losing or repeating a sample, and extending ``--samples`` keeps
every existing id.

A discovery pass (``--protocol discover``, `enumjam.discover`) extends a catalog without touching the
paper pass: its samples go to the compact log ``N<n>.discover.log`` (a JSON meta line, then one line
per finished sample holding only its class, sample i on line i + 2: ~4 bytes a sample), new classes
are appended to ``N<n>.log.jsonl`` with the next ids.  Every entry then carries ``count`` (paper
samples: the frequencies of the paper's statistics) and ``discover_count`` (discovery samples); a class
found only by discovery has count 0 and is still a packing.  With discovery samples the completeness
estimates are computed on them (``completeness``; the paper pass's own in ``completeness_paper``).

Completeness (species-richness estimators over the sample counts of the S classes seen):
    f1 = classes seen exactly once, f2 = classes seen exactly twice,
    Good-Turing unseen probability  P0 = f1 / n_samples,
    Chao1 total number of classes   S_chao1 = S + f1^2 / (2 f2)   (S + f1 (f1 - 1) / 2 if f2 = 0),
    complete when P0 < 1e-5 (`COMPLETE_P0`) and, with a discovery pass, when discovery reached every
    class the paper pass found (``paper_classes_not_reached_by_discovery`` is empty) on at least
    ``min_discover_samples`` samples (`COMPLETE_MIN_DISCOVER`: 10^5 at N <= 4, 5 x 10^5 at N = 6, 10^6 above);
    forecast of a longer pass (Chao & Jost 2012): unseen after m more samples (f1 / n) A^(m + 1),
    A = (n - 1) f1 / ((n - 1) f1 + 2 f2) (`coverage_decay`, `unseen_after`, `samples_to_complete`),
    optimistic on a long tail; and a power law fitted to the Good-Turing curve of the pass in sampling
    order, P0(k) = e^a k^b over its last half (`good_turing_curve`, `power_law_fit`,
    `power_law_samples`), right on a Zipf tail and pessimistic on a shorter one: two estimates of the
    samples a pass still needs, neither a bound.
"""
from __future__ import annotations

import collections
import json
import os
from pathlib import Path

import numpy as np

from . import __version__
from .errors import EnumjamError

FORMAT = "enumjam-catalog/1"
COMPLETE_P0 = 1e-5          # a catalog is complete when its Good-Turing unseen probability is below this
# ... and, with a discovery pass, at least this many discovery samples (classes of probability 1e-5..1e-6
# need them: a short pass can show no singleton and still miss them)
COMPLETE_MIN_DISCOVER = {2: 100_000, 4: 100_000, 6: 500_000}   # 10^6 at every larger N


def complete_min_discover(n: int) -> int:
    return COMPLETE_MIN_DISCOVER.get(n, 1_000_000)


ENTRY_FIELDS = ("id", "phi_J", "phi_at_target", "n_contacts", "n_rattlers", "rattlers", "n_dof", "stability",
                "count", "graph", "labels", "radii", "positions", "vertices", "lattice", "rest", "seed")


def _spectrum(counts: list) -> tuple:
    """(S, f1, f2): the classes seen, those seen exactly once and exactly twice."""
    seen = [c for c in counts if c > 0]
    return len(seen), sum(1 for c in seen if c == 1), sum(1 for c in seen if c == 2)


def completeness(counts: list, n_samples: int) -> dict:
    S, f1, f2 = _spectrum(counts)
    chao1 = S + (f1 * f1 / (2.0 * f2) if f2 > 0 else f1 * (f1 - 1) / 2.0)
    return {"classes": S, "singletons": f1, "doubletons": f2,
            "good_turing_unseen": f1 / n_samples if n_samples else 1.0, "chao1": chao1,
            "complete": bool(S > 0 and n_samples > 0 and f1 / n_samples < COMPLETE_P0)}


def coverage_decay(counts: list, n_samples: int) -> float | None:
    """A of the coverage extrapolation (`unseen_after`): (n - 1) f1 / ((n - 1) f1 + 2 f2), or
    (n - 1)(f1 - 1) / ((n - 1)(f1 - 1) + 2) when f2 = 0 (Chao & Jost 2012; A = n f0 / (n f0 + f1) with
    f0 = Chao1 - S).  None when there is nothing to extrapolate from: no singleton, or n < 2."""
    _, f1, f2 = _spectrum(counts)
    if f1 == 0 or n_samples < 2:
        return None
    a, b = (f1, 2.0 * f2) if f2 > 0 else (f1 - 1, 2.0)
    return (n_samples - 1) * a / ((n_samples - 1) * a + b)


def unseen_after(counts: list, n_samples: int, more: int) -> float:
    """The unseen probability expected after ``more`` further samples, by the coverage extrapolation of
    Chao & Jost (Ecology 93, 2533 (2012)), ``n_samples`` the accepted samples the counts add up to:

        1 - C(n + m) = (f1 / n) A^(m + 1),   A = `coverage_decay`

    At m = 0 it is the Good-Turing f1 / n times A (A -> 1 for large n).  Trusted up to m ~ n (Chao et
    al. 2014); beyond that a forecast only.  0 without singletons; 1 (nothing known) for n < 2."""
    f1 = _spectrum(counts)[1]
    if f1 == 0:
        return 0.0
    A = coverage_decay(counts, n_samples)
    return 1.0 if A is None else f1 / n_samples * A ** (more + 1)


def samples_to_complete(counts: list, n_samples: int, p0: float = COMPLETE_P0) -> int:
    """How many samples in all (the n accepted so far plus m more) bring the unseen probability below
    ``p0``: n when the Good-Turing f1 / n already is, else n + m with m >= 1 the least for which
    `unseen_after` is below it, m = floor(log(p0 n / f1) / log A); -1 when the extrapolation cannot
    tell (A = 0: one singleton and no doubleton; n < 2)."""
    import math

    f1 = _spectrum(counts)[1]
    if f1 == 0 or f1 / n_samples < p0:
        return n_samples
    A = coverage_decay(counts, n_samples)
    if A is None or not 0.0 < A < 1.0:
        return -1

    def unseen(m):          # `unseen_after` with f1 and A taken once
        return f1 / n_samples * A ** (m + 1)

    m = max(1, math.floor(math.log(p0 * n_samples / f1) / math.log(A)))
    # the floor of a rounded logarithm: step onto the least m either way
    while unseen(m) >= p0:
        m += 1
    while m > 1 and unseen(m - 1) < p0:
        m -= 1
    return n_samples + m


def good_turing_curve(classes, ks) -> np.ndarray:
    """The Good-Turing unseen probability f1(k) / k of the first k accepted samples of a pass, for each k
    of ``ks``; ``classes`` the class of every sample in sampling order (negative: not accepted, left out)."""
    cl = np.asarray(classes, dtype=np.int64)
    cl = cl[cl >= 0]
    return np.array([np.count_nonzero(np.bincount(cl[:k]) == 1) / k for k in ks], dtype=float)


def power_law_fit(classes, start: float = 0.5, points: int = 40) -> tuple:
    """(b, a) of the least-squares line log P0(k) = a + b log k through the Good-Turing curve
    (`good_turing_curve`) at ``points`` log-spaced k from ``start`` n to n, n the accepted samples; for
    classes of probability p_i ~ i^-s it is the curve's own law, P0 ~ k^-(1 - 1/s).  (nan, nan) when the
    curve has a zero there (no singleton) or fewer than three distinct k."""
    cl = np.asarray(classes, dtype=np.int64)
    n = int(np.count_nonzero(cl >= 0))
    ks = np.unique(np.geomspace(max(1.0, start * n), max(n, 1), points).astype(np.int64))
    ks = ks[ks >= 1]
    gt = good_turing_curve(cl, ks) if len(ks) >= 3 else np.zeros(0)
    if len(ks) < 3 or not (gt > 0).all():
        return float("nan"), float("nan")
    b, a = np.polyfit(np.log(ks), np.log(gt), 1)
    return float(b), float(a)


def power_law_samples(classes, p0: float = COMPLETE_P0, start: float = 0.5, fit=None) -> int:
    """Samples in all (accepted) at which the power law of `power_law_fit` puts the unseen probability
    below ``p0``: the least k >= n with e^a k^b < p0; n when the Good-Turing estimate of the whole pass
    already is below p0; -1 when the law cannot tell (no singleton in the fitted range, a curve that
    hardly falls, b > -1e-3, or a forecast beyond 10^15 samples).  ``fit``: the (b, a) of
    `power_law_fit(classes, start)` when the caller has it already."""
    import math

    cl = np.asarray(classes, dtype=np.int64)
    n = int(np.count_nonzero(cl >= 0))
    if n == 0:
        return -1
    if good_turing_curve(cl, [n])[0] < p0:
        return n
    b, a = power_law_fit(cl, start) if fit is None else fit
    if not b < -1e-3:       # nan, or a curve that does not fall (a pass of singletons)
        return -1
    t = (math.log(p0) - a) / b          # ln k where the line crosses p0
    if t > math.log(1e15):
        return -1
    return max(n, math.floor(math.exp(t)) + 1)


def compare_passes(cat: dict) -> dict:
    """Class frequencies of the paper pass (``count``) against the discovery pass (``discover_count``):
    total variation distance TVD = 1/2 sum_i |p_i - q_i| and Pearson's chi-square test of homogeneity
    on the 2 x S table of counts (scipy.stats.chi2_contingency; classes seen by neither are dropped)."""
    from scipy.stats import chi2_contingency

    rows = [(e["count"], e.get("discover_count", 0)) for e in cat["packings"]]
    rows = [r for r in rows if r[0] + r[1] > 0]
    a = np.array(rows, dtype=float).T
    na, nb = a.sum(axis=1)
    out = {"classes_paper": int((a[0] > 0).sum()), "classes_discover": int((a[1] > 0).sum()),
           "classes_both": int(((a[0] > 0) & (a[1] > 0)).sum()), "paper_samples": int(na),
           "discover_samples": int(nb)}
    if na == 0 or nb == 0:
        return {**out, "tvd": None, "chi2": None, "dof": None, "p_value": None}
    tvd = 0.5 * float(np.abs(a[0] / na - a[1] / nb).sum())
    if a.shape[1] < 2:
        return {**out, "tvd": tvd, "chi2": 0.0, "dof": 0, "p_value": 1.0}
    chi2, pval, dof, _ = chi2_contingency(a)
    return {**out, "tvd": tvd, "chi2": float(chi2), "dof": int(dof), "p_value": float(pval)}


def atomic_write_json(path, obj) -> None:
    """Write strict JSON to ``<path>.tmp`` in the same folder, fsync, then rename over ``path``: a reader
    sees the old file or the new one, never a partial one.  A NaN or Infinity is written as null and
    listed under ``null_fields`` (path -> value) instead of as the non-standard bare NaN.  The
    temporary file is removed when the write fails."""
    from .validate import finite_or_null

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    obj, bad = finite_or_null(obj)
    if bad and isinstance(obj, dict):
        obj["null_fields"] = bad
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "w") as fh:
            json.dump(obj, fh, indent=1, allow_nan=False)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def _tally(classes_done, known):
    """(samples of each known class, rejected samples (-1), failed samples (-2)) of a pass's class list;
    a class not in ``known`` is not counted.  Counted in C (`collections.Counter`): a pass's list is
    re-tallied at every periodic write, and the pbc N = 10 one holds millions of samples."""
    seen = collections.Counter(classes_done)
    return {k: seen.get(k, 0) for k in known}, seen.get(-1, 0), seen.get(-2, 0)


def _seen(e: dict) -> int:
    """Samples of a packing in every pass: paper, discovery and archived discovery passes."""
    return e["count"] + e.get("discover_count", 0) + sum(
        v for k, v in e.items() if k.startswith("discover_v") and k.endswith("_count"))


def discovery_passes(archived: dict | None, discover: list | None, discover_version: int | None) -> list:
    """[(sampler version, class per sample)] of every discovery pass on a catalog, in the order they ran:
    the archived ones (``{"v<k>": classes}``, `archived_discovery`) oldest first, then the current one."""
    passes = sorted((int(k[1:]), v) for k, v in (archived or {}).items())
    if discover and discover_version is not None:
        passes.append((discover_version, discover))
    return passes


def seed_versions(entries: list, meta: dict, discover: list | None, discover_version: int | None,
                  archived: dict | None) -> None:
    """Name the sampler version that found each discovery-found entry (``seed_version``) where its entry
    line predates the field: its seed is sample i = seed - base x stride of some discovery pass, and the
    pass whose log holds its class at line i found it (archived passes ran before the current one, so the
    oldest such pass; a newer pass could only have found a class no older pass had seen)."""
    from .sampling import SEED_STRIDE

    passes = discovery_passes(archived, discover, discover_version)
    for e in entries:
        if e.get("seed_protocol") != "discover" or "seed_version" in e:
            continue
        i = e["seed"] - meta["seed"] * SEED_STRIDE
        for version, classes in passes:
            if 0 <= i < len(classes) and classes[i] == e["id"]:
                e["seed_version"] = version
                break


def build(meta: dict, classes: list, samples: dict, n_samples: int, discover: list | None = None,
          n_discover: int = 0, archived: dict | None = None, discover_version: int | None = None) -> dict:
    """The catalog document from the log's classes and the samples 0..n_samples-1 finished so far;
    ``discover`` (class per discovery sample, in order) adds ``discover_count`` to every entry, and
    ``archived`` (`archived_discovery`) a ``discover_v<k>_count`` per earlier discovery pass."""
    counts = {e["id"]: 0 for e in classes}
    # samples of a class whose entry is still being computed are left out until it is there
    done = [samples[i] for i in sorted(samples) if i < n_samples and (samples[i]["class"] < 0
                                                                      or samples[i]["class"] in counts)]
    rejected = failed = 0
    for s in done:
        c = s["class"]
        if c == -1:
            rejected += 1
        elif c == -2:
            failed += 1
        else:
            counts[c] += 1
    dcounts, d_rejected, d_failed = _tally(discover or [], counts)
    arch = {k: _tally(v, counts)[0] for k, v in (archived or {}).items()}

    def take(k: int) -> dict:
        """Class k's samples in every pass (paper, discovery, archived discovery), removed from its counts."""
        row = {"count": counts[k], **({"discover_count": dcounts[k]} if discover else {}),
               **{f"discover_{a}_count": v[k] for a, v in arch.items()}}
        counts[k] = 0
        if discover:
            dcounts[k] = 0
        for v in arch.values():
            v[k] = 0
        return row

    by_id = {e["id"]: e for e in classes}
    # a class repaired into another (a verdict, `enumjam.entries.reverify`): its samples count there
    into = {e["id"]: e["repaired_into"] for e in classes if "repaired_into" in e}
    repaired = []
    for k in sorted(into):
        j, row = into[k], take(k)
        counts[j] += row["count"]
        if discover:
            dcounts[j] += row["discover_count"]
        for a, v in arch.items():
            v[j] += row[f"discover_{a}_count"]
        if any(row.values()):
            repaired.append({"id": k, "into": j, "seed": by_id[k]["seed"], **row, "reason": by_id[k]["verify_reason"]})
    # a class shown not to be a packing (a ``rejected`` verdict): its samples are rejected samples
    not_packings = []
    for k in sorted(k for k, e in by_id.items() if e.get("rejected")):
        row = take(k)
        rejected += row["count"]
        d_rejected += row.get("discover_count", 0)
        if any(row.values()):
            not_packings.append({"id": k, "seed": by_id[k]["seed"], **row, "reason": by_id[k]["verify_reason"]})
    entries, unverified = [], []
    for e in sorted(classes, key=lambda e: e["id"]):
        if e.get("rejected") or e["id"] in into:
            continue
        e = dict(e)
        e["count"] = counts[e["id"]]
        if discover:
            e["discover_count"] = dcounts[e["id"]]
        for k, a in arch.items():
            e[f"discover_{k}_count"] = a[e["id"]]
        if not _seen(e):
            continue
        if e.get("verified", True):
            entries.append(e)
        else:       # not a catalog packing until its representative is repaired: listed, with its seed
            unverified.append({"id": e["id"], "seed": e["seed"], "count": e["count"], "reason": e["verify_reason"],
                               **({"discover_count": e["discover_count"]} if discover else {})})
    seed_versions(entries, meta, discover, discover_version, archived)
    n_unverified = sum(u["count"] for u in unverified)
    ok = len(done) - rejected - failed - n_unverified
    paper_completeness = completeness([e["count"] for e in entries], ok)
    extra = {}
    if discover:
        d_unverified = sum(u["discover_count"] for u in unverified)
        d_ok = sum(e["discover_count"] for e in entries)
        extra = {"discover_samples": d_ok + d_unverified + d_rejected + d_failed,
                 "discover_samples_requested": n_discover,
                 "discover_rejected": d_rejected, "discover_failed": d_failed,
                 "discover_unverified_samples": d_unverified, "completeness_paper": paper_completeness}
        if discover_version is not None:
            extra["discover_version"] = discover_version
    if archived:
        extra["discover_archived"] = {k: {"samples": len(v), "log": f"N{meta['n']}.discover-{k}.log"}
                                      for k, v in archived.items()}
    if discover:
        comp = completeness([e["discover_count"] for e in entries], d_ok)
        # the discovery pass estimates completeness only for the set it reaches: a class the paper pass
        # found and discovery never did shows that set is smaller, so the catalog is not complete
        missed = sorted(e["id"] for e in entries if e["count"] > 0 and e["discover_count"] == 0)
        comp["paper_classes_not_reached_by_discovery"] = missed
        comp["min_discover_samples"] = complete_min_discover(meta["n"])
        comp["complete"] = bool(comp["complete"] and not missed and d_ok >= comp["min_discover_samples"])
    else:
        comp = paper_completeness
    return {
        "format": FORMAT, "version": __version__, **{k: v for k, v in meta.items() if k != "type"},
        "samples": len(done), "samples_requested": n_samples, "rejected": rejected, "failed": failed,
        "unverified_samples": n_unverified, "unverified": unverified,
        **({"repaired": repaired} if repaired else {}),
        **({"not_packings": not_packings} if not_packings else {}),
        **extra,
        "completeness": comp,
        "by_stability": {s: sum(1 for e in entries if e["stability"] == s)
                         for s in ("isostatic", "hypostatic", "hyperstatic")},
        "packings": entries,
    }


STABILITIES = ("isostatic", "hypostatic", "hyperstatic")
# top-level fields every catalog holds (more are allowed: later versions add fields)
CATALOG_FIELDS = {"bc": str, "n": int, "ratio": (int, float), "eps_pb": (int, float), "eps_bb": (int, float),
                  "protocol": str, "p_target": (int, float), "seed": int, "samples": int, "rejected": int,
                  "failed": int, "packings": list}


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _finite_number(v) -> bool:
    """A finite float, int or decimal string (catalog numbers are decimal strings)."""
    if isinstance(v, bool):
        return False
    if isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            return False
    return isinstance(v, (int, float)) and bool(np.isfinite(v))


def _numbers(v, depth: int) -> bool:
    if depth == 0:
        return _finite_number(v)
    return isinstance(v, list) and all(_numbers(x, depth - 1) for x in v)


def _entry_problem(e) -> str | None:
    """Why a packing entry is malformed (None if it is not): required fields, their types, finite numbers."""
    if not isinstance(e, dict):
        return "a packing is not an object"
    missing = [f for f in ENTRY_FIELDS if f not in e]
    if missing:
        return f"packing {e.get('id')} lacks {', '.join(missing)}"
    counts = [f for f in e if f == "discover_count" or (f.startswith("discover_v") and f.endswith("_count"))]
    for f in ("id", "n_contacts", "n_rattlers", "n_dof", "count", "seed", *counts):
        if not _is_int(e[f]) or e[f] < 0:
            return f"packing {e.get('id')}: {f} = {e[f]!r} is not a non-negative integer"
    for f in ("phi_J", "phi_at_target"):
        if not _finite_number(e[f]) or not 0 < float(e[f]) < 1:
            return f"packing {e['id']}: {f} = {e[f]!r} is not a packing fraction"
    if e["stability"] not in STABILITIES:
        return f"packing {e['id']}: stability {e['stability']!r} is not one of {', '.join(STABILITIES)}"
    n = len(e["radii"]) if isinstance(e["radii"], list) else -1
    if not _numbers(e["radii"], 1) or n < 1 or not all(float(r) > 0 for r in e["radii"]):
        return f"packing {e['id']}: radii are not positive finite numbers"
    for f, depth in (("positions", 2), ("vertices", 2), ("lattice", 1), ("rest", 1)):
        if not _numbers(e[f], depth):
            return f"packing {e['id']}: {f} holds a value that is not a finite number"
    if len(e["positions"]) != n or any(len(p) != 2 for p in e["positions"] + e["vertices"]):
        return f"packing {e['id']}: positions are not {n} (x, y) pairs"
    if not isinstance(e["labels"], list) or len(e["labels"]) != n or not isinstance(e["graph"], list):
        return f"packing {e['id']}: labels or graph do not describe {n} disks"
    if not isinstance(e["rattlers"], list) or len(e["rattlers"]) != e["n_rattlers"] \
            or not all(_is_int(j) and 0 <= j < n for j in e["rattlers"]):
        return f"packing {e['id']}: rattlers {e['rattlers']!r} do not match n_rattlers = {e['n_rattlers']}"
    return None


def check(cat, where: str = "catalog") -> None:
    """Raise a one-line EnumjamError unless ``cat`` is a consistent catalog document: the format, every
    top-level field of CATALOG_FIELDS with its type, every packing entry well formed (`_entry_problem`),
    unique ids, positive counts, and counts + rejected + failed + unverified samples = samples; the
    ``repaired`` and ``not_packings`` lists well formed, disjoint from the packings and from each other,
    and the samples of ``not_packings`` within the rejected ones.  Additional fields are allowed."""
    if not isinstance(cat, dict) or cat.get("format") != FORMAT or not isinstance(cat.get("packings"), list):
        raise EnumjamError(f"{where} is not an enumjam catalog (format {FORMAT})")
    for f, t in CATALOG_FIELDS.items():
        v = cat.get(f)
        if v is None or isinstance(v, bool) or not isinstance(v, t):
            raise EnumjamError(f"{where}: field {f!r} is missing or not of type "
                               f"{t.__name__ if isinstance(t, type) else 'number'}")
    for e in cat["packings"]:
        problem = _entry_problem(e)
        if problem:
            raise EnumjamError(f"{where}: {problem}")
    ids = [e["id"] for e in cat["packings"]]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise EnumjamError(f"{where}: packing ids {dup} occur more than once (edited by hand, or two writers)")
    if any(_seen(e) < 1 for e in cat["packings"]):
        raise EnumjamError(f"{where}: a packing was seen by no pass (count 0, discover_count 0)")
    unv = cat.get("unverified_samples", 0)
    if not _is_int(unv) or any(not _is_int(cat[f]) or cat[f] < 0 for f in ("samples", "rejected", "failed")):
        raise EnumjamError(f"{where}: sample counts are not non-negative integers")
    total = sum(e["count"] for e in cat["packings"]) + cat["rejected"] + cat["failed"] + unv
    if total != cat["samples"]:
        raise EnumjamError(f"{where} is inconsistent: counts + rejected + failed + unverified = {total}, "
                           f"but samples = {cat['samples']}")
    listed = {"repaired": ("id", "into", "seed", "count", "reason"), "not_packings": ("id", "seed", "count", "reason")}
    for name, fields in listed.items():
        rows = cat.get(name, [])
        if not isinstance(rows, list) or any(not isinstance(r, dict) or any(f not in r for f in fields) for r in rows):
            raise EnumjamError(f"{where}: {name!r} is not a list of entries with {', '.join(fields)}")
        ints = [f for f in fields if f != "reason"] + ["discover_count"]
        if any(f in r and (not _is_int(r[f]) or r[f] < 0) for r in rows for f in ints):
            raise EnumjamError(f"{where}: an entry of {name!r} has an id, seed or count that is not a "
                               "non-negative integer")
        if set(ids) & {r["id"] for r in rows}:
            raise EnumjamError(f"{where}: a class is listed both as a packing and under {name!r}")
    for f in ("completeness", "completeness_paper", "by_stability"):
        if f in cat and not isinstance(cat[f], dict):
            raise EnumjamError(f"{where}: field {f!r} is not an object")
    if {r["id"] for r in cat.get("repaired", [])} & {r["id"] for r in cat.get("not_packings", [])}:
        raise EnumjamError(f"{where}: a class is listed both under 'repaired' and under 'not_packings'")
    if sum(r["count"] for r in cat.get("not_packings", [])) > cat["rejected"] or \
            sum(r.get("discover_count", 0) for r in cat.get("not_packings", [])) > cat.get("discover_rejected", 0):
        raise EnumjamError(f"{where} is inconsistent: the samples of 'not_packings' exceed the rejected samples")
    if "discover_samples" in cat:      # a discovery pass: the same balance over its own samples
        parts = [cat.get(f, 0) for f in ("discover_rejected", "discover_failed", "discover_unverified_samples")]
        if any(not _is_int(v) or v < 0 for v in parts + [cat["discover_samples"]]):
            raise EnumjamError(f"{where}: discovery sample counts are not non-negative integers")
        dtotal = sum(e.get("discover_count", 0) for e in cat["packings"]) + sum(parts)
        if dtotal != cat["discover_samples"]:
            raise EnumjamError(f"{where} is inconsistent: discover counts + rejected + failed + unverified = "
                               f"{dtotal}, but discover_samples = {cat['discover_samples']}")


def load(path) -> dict:
    """Read and validate (`check`) a catalog file; one-line EnumjamError when it is missing or corrupt."""
    p = Path(path)
    if p.is_dir():
        raise EnumjamError(f"{p} is a directory: give a catalog file such as {p / 'N4.json'}")
    if not p.is_file():
        raise EnumjamError(f"catalog file not found: {p}")
    try:
        text = p.read_text()
        cat = json.loads(text, parse_constant=_no_constant)
    except (OSError, UnicodeDecodeError) as exc:
        raise EnumjamError(f"catalog {p} is unreadable ({exc})") from None
    except json.JSONDecodeError as exc:
        what = "truncated" if exc.pos >= len(text.rstrip()) else f"not valid JSON: {exc.msg} at line {exc.lineno}"
        raise EnumjamError(f"catalog {p} is corrupt ({what})") from None
    except ValueError as exc:
        raise EnumjamError(f"catalog {p} is corrupt ({exc})") from None
    check(cat, f"catalog {p}")
    return cat


def _no_constant(name):
    raise ValueError(f"non-standard JSON constant {name}")


def entry(cat: dict, pid: int) -> dict:
    for e in cat["packings"]:
        if e["id"] == pid:
            return e
    ids = ", ".join(str(e["id"]) for e in cat["packings"])
    raise EnumjamError(f"no packing with id {pid} in this catalog (ids: {ids})")


def entry_cell(cat: dict, pid: int):
    """The canonical representative of packing ``pid`` as a float64 Cell at the target pressure."""
    from .io import cell_from_dict

    e = entry(cat, pid)
    d = {"bc": cat["bc"], "radii": e["radii"], "positions": e["positions"], "vertices": e["vertices"],
         "lattice": e["lattice"], "rest": e["rest"], "eps_pp": 1.0, "eps_pb": cat["eps_pb"],
         "eps_bb": cat["eps_bb"]}
    return cell_from_dict(d)


def provenance(cat: dict) -> str:
    """Where a catalog's packings come from: the paper pass's samples and, when there is one, the
    discovery pass's ("10,000 paper samples (2 rejected, 0 failed) and 1,000,000 discovery samples (...)");
    a catalog of discovery samples only (pbc N = 10) names those alone."""
    parts = []
    if cat["samples"] or "discover_samples" not in cat:
        parts.append(f"{cat['samples']:,} paper samples ({cat['rejected']} rejected, {cat['failed']} failed)")
    if "discover_samples" in cat:
        version = f", sampler version {cat['discover_version']}" if "discover_version" in cat else ""
        parts.append(f"{cat['discover_samples']:,} discovery samples ({cat['discover_rejected']} rejected, "
                     f"{cat['discover_failed']} failed{version})")
    return " and ".join(parts)


def pass_classes(path, cat: dict) -> tuple:
    """(class per sample, sampler version) of the current discovery pass of the catalog ``cat`` read from
    ``path``, from its log ``<stem>.discover.log`` (a line cut by an interrupt left out); (None, None)
    without one."""
    from .logs import RUN_OPTIONS, discovery_classes
    return discovery_classes(discover_log_path(path), {k: cat[k] for k in RUN_OPTIONS})


def accepted_classes(cat: dict, classes) -> list:
    """The catalog class of every accepted sample of a discovery log (`pass_classes`), in sampling order:
    a repaired class's samples count in the class it was repaired into; rejected, failed, unverified
    samples and the classes shown not to be packings are left out, as in the catalog's counts."""
    into = {r["id"]: r["into"] for r in cat.get("repaired", [])}
    ids = {e["id"] for e in cat["packings"]}
    return [c for c in (into.get(c, c) for c in classes) if c in ids]


def table(cat: dict, classes=None) -> str:
    """A text table of a catalog: one row per packing (``discover`` counts the discovery samples of a
    packing when the catalog has a discovery pass), then one line per class that is not listed as a
    packing (unverified, repaired into another, not a packing) with its seed and reason, the completeness
    estimates and, for an incomplete catalog, the forecasts of the samples it needs (the power law only
    with ``classes``, the class of every accepted sample of the current pass, `accepted_classes`)."""
    disc = "discover_samples" in cat
    head = (f"{'id':>4} {'phi_J':>22} {'N_c':>4} {'N_d':>4} {'N_r':>4} {'stability':>12} {'count':>7} "
            + (f"{'discover':>9} " if disc else "") + f"{'seed':>10}")
    rows = [f"# {cat['bc']} N={cat['n']} ratio={cat['ratio']}: {len(cat['packings'])} packings from "
            f"{provenance(cat)}", head]
    for e in sorted(cat["packings"], key=lambda e: e["id"]):
        rows.append(f"{e['id']:>4} {e['phi_J'][:22]:>22} {e['n_contacts']:>4} {e['n_dof']:>4} {e['n_rattlers']:>4} "
                    f"{e['stability']:>12} {e['count']:>7} " + (f"{e['discover_count']:>9} " if disc else "")
                    + f"{e['seed']:>10}")
    c = cat["completeness"]
    ov = [e["min_overlap"] for e in cat["packings"] if "min_overlap" in e]
    gp = [e["min_gap"] for e in cat["packings"] if e.get("min_gap") is not None]
    if ov:
        gap = f"{min(gp):.2e}" if gp else "none within 5%"
        rows.append(f"# contacts: smallest overlap {min(ov):.2e}, smallest non-contact gap {gap} (relative to sigma)")
    for u in cat.get("unverified", []):
        rows.append(f"# unverified: class {u['id']} (seed {u['seed']}), not listed above: {u['reason']}")
    for r in cat.get("repaired", []):
        rows.append(f"# repaired: class {r['id']} (seed {r['seed']}) counts in class {r['into']}: {r['reason']}")
    for r in cat.get("not_packings", []):
        rows.append(f"# not a packing: class {r['id']} (seed {r['seed']}), its samples counted as rejected: "
                    f"{r['reason']}")
    rows.append(f"# singletons {c['singletons']}, Good-Turing unseen {c['good_turing_unseen']:.2e}, "
                f"Chao1 {c['chao1']:.1f}, complete by its own estimate: {'yes' if c['complete'] else 'no'}")
    if c["good_turing_unseen"] >= COMPLETE_P0:
        # the counts the estimates above are computed on: the discovery pass's when there is one
        counts = [e.get("discover_count", 0) if disc else e["count"] for e in cat["packings"]]
        n = sum(counts)     # the accepted samples, as for the Good-Turing estimate above
        need = samples_to_complete(counts, n)
        if need > n:        # -1: the extrapolation cannot tell (one singleton and no doubleton)
            rows.append(f"# forecast: ~{need:,} {'discovery ' if disc else ''}samples in all for Good-Turing "
                        f"< {COMPLETE_P0:g} (coverage extrapolation: optimistic on long tails)")
        if classes is not None:
            fit = power_law_fit(classes)
            b, law = fit[0], power_law_samples(classes, fit=fit)
            if law > len(classes):
                rows.append(f"# forecast: ~{law:,} by the power law of the pass's Good-Turing curve over its "
                            f"last half (P0 ~ k^{b:.2f}; pessimistic on short tails)")
    return "\n".join(rows)


def decimal(v, digits: int = 40) -> str:
    """A float or mpf as a decimal string with ``digits`` significant digits."""
    import mpmath as mp

    if isinstance(v, (float, np.floating, int)):
        return repr(float(v))
    return mp.nstr(v, digits, strip_zeros=False, min_fixed=-mp.inf, max_fixed=mp.inf)


# the resume logs live in `enumjam.logs`; their names are part of this module's API
from .logs import (  # noqa: E402
    DiscoverLog,
    ResumeLog,
    archived_discovery,
    archived_discovery_paths,
    discover_log_path,
    discover_runs_path,
    discovery_classes,
    log_path,
)

__all__ = ["DiscoverLog", "ResumeLog", "accepted_classes", "archived_discovery", "archived_discovery_paths",
           "atomic_write_json", "build", "check", "compare_passes", "completeness", "coverage_decay", "decimal",
           "discover_log_path", "discover_runs_path", "discovery_classes", "discovery_passes", "entry", "entry_cell",
           "good_turing_curve", "load", "log_path", "pass_classes", "power_law_fit", "power_law_samples", "provenance",
           "samples_to_complete", "seed_versions", "table", "unseen_after"]
