"""Sampled statistics at larger N (paper Figs. hyperhypoprob and posprob, N = 10..16).

Sample i of a survey with base seed K jams the cell of seed ``K * 1_000_000 + i`` (the rule of
`enumjam enumerate`, so `enumjam jam --seed <seed>` reproduces any cell).  Per cell, on the workers of
the sampling `Runner` (`cell_record`, a pure function of the seed):

* protocol 1 (`sampling.process_sample`: jam, contact analysis, stability test, float64 Newton
  refinement, float64 phi_J, contact graph); no mpmath work;
* N_c, N_r, N_d, stability; status ``ok`` / ``rejected`` (reaches p_t, not mechanically stable) /
  ``failed`` (the protocol did not reach p_t);
* for a rattler-free stable cell, protocol 2 (`compress_series`) over the pressures, G(theta, p) by
  linear response (`G_map`), rearranged and saddle states left out, G = G0 + lambda p per angle
  (`fit_lambda`) with p the pressure measured at each state (granular pp + pb; the total one for flw
  under ``fixed`` rest lengths: `fit_pressure_kind`).
  lambda(theta) holds exactly the Fourier terms 1, cos 2t, sin 2t, cos 4t, sin 4t
  (docs/mechanics.md), so the record keeps those five coefficients and the cell counts as positive
  (paper: lambda_c(theta) > 0 "for any nonzero range of theta") when that interpolant exceeds
  ``POS_TOL`` max|lambda| somewhere on a fine grid of theta in [0, pi/2).

Records are consumed in sample order and appended to ``<summary>.cells.jsonl`` (one line per cell); the
summary (`summarize`) is rebuilt from the records alone, so any worker count and any interruption give
the same file.  Probabilities carry 95 % Wilson score intervals,
    centre = (k + z^2/2) / (n + z^2),  half-width = z sqrt(k (n - k)/n + z^2/4) / (n + z^2),  z = 1.96.
Distinct classes: contact-graph Weisfeiler-Lehman hash (`classify.graph_hash`, equal for isomorphic
graphs) together with the float64 phi_J to a relative 1e-9 (`classify.PHI_RTOL`).
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from .errors import EnumjamError

FORMAT = "enumjam-survey/1"
Z95 = 1.959963984540054
POS_TOL = 1e-6                                     # relative to max |lambda|, as in docs/catalog_statistics.md
FINE = np.linspace(0.0, np.pi / 2, 2001)[:-1]      # the paper's theta range [0, pi/2)
RESTS = ("fixed", "scaled")
PROBS = ("p_iso", "p_hyper", "p_hypo", "p_rattler", "p_plus")


def wilson(k: int, n: int, z: float = Z95) -> list:
    """95 % Wilson score interval of a binomial proportion k / n ([0, 1] when n = 0)."""
    if n <= 0:
        return [0.0, 1.0]
    den = n + z * z
    c = (k + 0.5 * z * z) / den
    h = z * math.sqrt(k * (n - k) / n + 0.25 * z * z) / den
    return [max(0.0, c - h), min(1.0, c + h)]


def rest_used(bc: str, rest: str) -> str:
    """The flw rest-length reading applied to the cells of a survey (``none`` for pbc and fxw)."""
    return rest if bc == "flw" else "none"


def fit_pressure_kind(cell, rest: str) -> str:
    """The pressure lambda is fitted against: mechanics' rule (`compression.pressure_kind`: total for
    flw under ``fixed`` rest lengths, docs/model.md protocol 2; granular otherwise)."""
    from .mechanics import compression as M
    return M.pressure_kind(cell, rest)


FOURIER = ("dc", "cos2", "sin2", "cos4", "sin4")


def _basis(t):
    t = np.asarray(t, dtype=float)
    return np.c_[np.ones_like(t), np.cos(2 * t), np.sin(2 * t), np.cos(4 * t), np.sin(4 * t)]


def lambda_positive(coef) -> bool:
    """Paper's criterion on the 5-term interpolant: lambda(theta) > POS_TOL max|lambda| somewhere."""
    lam = _basis(FINE) @ np.asarray(coef, dtype=float)
    return bool(lam.max() > POS_TOL * np.abs(lam).max())


def mechanics_record(cell, pressures, thetas, rest: str) -> dict:
    """lambda(theta) of one rattler-free onset packing: protocol 2 + linear response + fits."""
    from .mechanics.compression import G_map, compress_series, fit_lambda

    kw = {"rest": rest} if cell.bc == "flw" else {}          # pbc, fxw: no springs, no reading
    try:
        states = compress_series(cell, pressures, **kw)
    except EnumjamError as exc:
        return {"mech": "failed", "why": str(exc)[:80]}
    G = None
    if sum(s.usable for s in states) >= 2:
        G, _ = G_map(states, thetas, "linear")   # may find a saddle the compression did not test
    use = np.array([s.usable for s in states], dtype=bool)
    out = {"np": len(states), "nu": int(use.sum()), "rr": sum(1 for s in states if s.rearranged),
           "us": sum(1 for s in states if not s.stable)}
    if states.failed is not None:
        out["cf"] = float(states.failed["pressure"])
    if use.sum() < 2:
        out["mech"] = "nofit"
        return out
    kind = fit_pressure_kind(cell, rest)
    p = [s.pressure_total if kind == "total" else s.pressure for s in states]
    _, lam, _ = fit_lambda(p, G, use)
    coef, *_ = np.linalg.lstsq(_basis(thetas), lam, rcond=None)
    out.update({"mech": "ok", "pk": kind, "lf": [float(f"{c:.7g}") for c in coef],
                "pos": lambda_positive(coef),
                "lr": float(f"{np.abs(_basis(thetas) @ coef - lam).max() / max(np.abs(lam).max(), 1e-300):.2g}")})
    return out


def cell_record(bc, n, ratio, seed, eps_pb, eps_bb, protocol, p_target, pressures, thetas, rest) -> dict:
    """The compact record of one seeded cell (runs on the workers; a pure function of its arguments)."""
    from .classify import graph_from_edges, graph_hash
    from .io import cell_from_dict
    from .sampling import process_sample

    t0 = time.perf_counter()
    res = process_sample(bc, n, ratio, seed, eps_pb, eps_bb, protocol, p_target)
    rec = {"seed": seed, "s": res["status"]}
    if res["status"] == "ok":
        walled = len(res["cell"]["vertices"]) > 0
        G = graph_from_edges(n, res["labels"], res["edges"], walled)
        rec.update({"nc": res["n_contacts"], "nr": res["n_rattlers"], "nd": res["n_dof"],
                    "st": res["stability"][:5], "phi": res["phi_J"], "g": graph_hash(G)})
        if res["n_rattlers"] == 0:
            rec.update(mechanics_record(cell_from_dict(res["cell"]), pressures, thetas, rest))
    rec["t"] = round(time.perf_counter() - t0, 3)
    return rec


# ------------------------------------------------------------------------------ records and summary
def records_path(out) -> Path:
    """catalog/survey/pbc/N10.json -> catalog/survey/pbc/N10.cells.jsonl"""
    out = Path(out)
    return out.with_name(out.stem + ".cells.jsonl")


# what must match to resume a records file: the physics applied (`rest_used`), not the reading asked
META_KEYS = ("bc", "n", "ratio", "eps_pb", "eps_bb", "protocol", "p_target", "seed", "pressures",
             "theta_steps", "rest_used")


def read_records(path: Path, meta: dict) -> dict:
    """Records already in the log (i -> record); a last line cut by kill -9 is dropped (redone)."""
    from .io import jsonl_records

    recs = {}
    for r in jsonl_records(path, "survey records"):
        if r.get("type") == "meta":
            for key in META_KEYS:
                if r.get(key) != meta.get(key):
                    raise EnumjamError(f"survey records {path} were written with {key}={r.get(key)!r}, not "
                                       f"{meta.get(key)!r}: choose another --out or the same options")
        else:
            recs[int(r["i"])] = r
    return recs


def summarize(meta: dict, recs: dict, samples: int, records_name: str) -> dict:
    """The summary document from the records of samples 0..samples-1 finished so far."""
    done = [recs[i] for i in sorted(recs) if i < samples]
    ok = [r for r in done if r["s"] == "ok"]
    n_ok = len(ok)
    k = {"p_iso": sum(r["st"] == "isost" for r in ok), "p_hyper": sum(r["st"] == "hyper" for r in ok),
         "p_hypo": sum(r["st"] == "hypos" for r in ok), "p_rattler": sum(r["nr"] > 0 for r in ok)}
    fitted = [r for r in ok if r.get("mech") == "ok"]
    k["p_plus"] = sum(bool(r["pos"]) for r in fitted)
    base = {"p_iso": n_ok, "p_hyper": n_ok, "p_hypo": n_ok, "p_rattler": n_ok, "p_plus": len(fitted)}
    doc = {"format": FORMAT, **meta, "samples": len(done), "samples_requested": samples,
           "accepted": n_ok, "rejected": sum(r["s"] == "rejected" for r in done),
           "failed": sum(r["s"] == "failed" for r in done)}
    for name in PROBS:
        doc[name] = k[name] / base[name] if base[name] else None
        doc[name + "_ci"] = wilson(k[name], base[name])
        doc[name + "_counts"] = [int(k[name]), int(base[name])]
    free = [r for r in ok if r["nr"] == 0]
    doc["mechanics"] = {
        "rattler_free": len(free), "fitted": len(fitted),
        "no_fit": sum(r.get("mech") == "nofit" for r in free),
        "compression_failed": sum(r.get("mech") == "failed" for r in free),
        "cells_with_rearrangements": sum(r.get("rr", 0) > 0 for r in free),
        "cells_with_saddles": sum(r.get("us", 0) > 0 for r in free),
        "series_truncated": sum("cf" in r for r in free),
        "pressure_kind": sorted({r["pk"] for r in fitted}),
        "definition": "P_+ over rattler-free stable cells with a fit (>= 2 usable pressures): the 5-term "
                      f"Fourier interpolant of lambda(theta) exceeds {POS_TOL:g} max|lambda| somewhere in [0, pi/2)"}
    classes = {}
    for r in ok:
        lst = classes.setdefault(r["g"], [])
        for c in lst:
            if abs(c[0] - r["phi"]) <= 1e-9 * c[0]:
                c[1] += 1
                break
        else:
            lst.append([r["phi"], 1])
    counts = [c[1] for lst in classes.values() for c in lst]
    doc["classes"] = len(counts)
    doc["singletons"] = sum(1 for c in counts if c == 1)
    doc["class_rule"] = "contact-graph WL hash + float64 phi_J to 1e-9 (relative)"
    nc = {}
    for r in ok:
        d = r["nc"] - r["nd"]
        nc[d] = nc.get(d, 0) + 1
    doc["P_excess"] = {str(d): v / n_ok for d, v in sorted(nc.items())} if n_ok else {}
    secs = [r["t"] for r in done if "t" in r]
    doc["seconds_per_cell"] = float(np.mean(secs)) if secs else None
    doc["records"] = records_name
    return doc


class Progress:
    """tqdm on a terminal, otherwise one line on stderr every ``step`` of the run."""

    def __init__(self, total, initial, desc, enabled=True, step=0.05):
        self.total, self.n, self.desc = total, initial, desc
        self.bar = None
        self.enabled = enabled
        self.every = max(1, int(step * total))
        self.t0 = time.monotonic()
        self.n0 = initial
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, desc=desc, unit="cell", dynamic_ncols=True)

    def update(self):
        self.n += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.enabled and (self.n % self.every == 0 or self.n == self.total):
            dt = time.monotonic() - self.t0
            rate = (self.n - self.n0) / dt if dt > 0 else float("nan")
            eta = (self.total - self.n) / rate if rate > 0 else float("nan")
            print(f"{self.desc}: {self.n}/{self.total} cells ({100 * self.n / self.total:.0f} %), "
                  f"{rate:.2f} cells/s, ETA {eta / 60:.1f} min", file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def survey(bc: str, n: int, samples: int, out, seed: int = 0, ratio: float = 1.4, eps_pb: float = 1.0,
           eps_bb: float = 1.0, protocol: str = "paper", p_target: float = 1e-7, pressures=None,
           theta_steps: int = 16, rest: str = "fixed", workers: int = 1, scheduler: str | None = None,
           progress: bool = True, write_every: float = 30.0, stop_after: int | None = None) -> dict:
    """Sample ``samples`` cells and write the summary ``out`` (resumable through its records file).

    ``stop_after``: stop after that many new cells (tests of the resume)."""
    from .cell import validate
    from .guard import CatalogLock
    from .mechanics.compression import pressure_grid, theta_grid
    from .protocols import PROTOCOLS
    from .sampling import Runner

    validate(bc, n, ratio, eps_pb, eps_bb, p_target)
    if protocol not in PROTOCOLS:
        raise EnumjamError(f"unknown protocol {protocol!r}: choose one of {', '.join(PROTOCOLS)}")
    if rest not in RESTS:
        raise EnumjamError(f"--rest must be fixed or scaled, got {rest!r}")
    if samples < 1 or workers < 1:
        raise EnumjamError(f"--samples and --workers must be >= 1, got {samples} and {workers}")
    pressures = pressure_grid() if pressures is None else np.asarray(pressures, dtype=float)
    thetas = theta_grid(theta_steps)
    if theta_steps < 5:
        raise EnumjamError("--theta-steps must be >= 5 (five Fourier terms of lambda(theta))")
    out = Path(out)
    rpath = records_path(out)
    meta = {"bc": bc, "n": n, "ratio": ratio, "eps_pp": 1.0, "eps_pb": eps_pb, "eps_bb": eps_bb,
            "protocol": protocol, "p_target": p_target, "seed": seed,
            "seed_rule": f"sample i uses seed {seed} * 1000000 + i (enumjam jam --seed)",
            "pressures": [float(p) for p in pressures], "theta_steps": int(theta_steps),
            "rest": rest if bc == "flw" else "none", "rest_used": rest_used(bc, rest),
            "refinement": "float64"}
    # one writer per summary: a second run onto the same --out is refused before any work (two runs
    # would append the same cells twice and replace each other's summary)
    with CatalogLock(out):
        recs = read_records(rpath, meta)
        # records are consumed in sample order, so they are cells 0..k-1: a smaller --samples than a
        # finished run's summarizes them all instead of replacing the summary by a shorter one
        samples = max(samples, len(recs))
        rpath.parent.mkdir(parents=True, exist_ok=True)
        with open(rpath, "a") as fh:
            if rpath.stat().st_size == 0:
                fh.write(json.dumps({"type": "meta", **meta}, separators=(",", ":")) + "\n")
                fh.flush()
            doc = _run(meta, recs, samples, out, rpath, fh, (bc, n, ratio, eps_pb, eps_bb, protocol, p_target,
                                                              pressures, thetas, meta["rest_used"]),
                       # one cell a task: a cell takes 0.1-1 s, so a task's dispatch is nothing beside
                       # it, and a batch would only hold more finished work in flight when stopped
                       Runner(workers, scheduler, batch=1), progress, write_every, stop_after)
    return doc


def _run(meta, recs, samples, out, rpath, fh, args, runner, progress, write_every, stop_after) -> dict:
    """Consume the cells still to do in sample order, appending each record; the summary is rewritten
    every ``write_every`` seconds and, whatever stops the loop (end, Ctrl-C, SIGTERM), at the end."""
    from .catalog import atomic_write_json
    from .sampling import sample_seed, windowed

    todo = [(i, sample_seed(meta["seed"], i)) for i in range(samples) if i not in recs]
    bar = Progress(samples, samples - len(todo), f"survey {meta['bc']} N={meta['n']}", progress)
    last = time.monotonic()
    new = 0
    try:
        with runner:
            for i, rec in windowed(runner, todo, args, fn=cell_record):
                rec = {"i": i, **rec}
                recs[i] = rec
                fh.write(json.dumps(rec, separators=(",", ":")) + "\n")
                fh.flush()
                bar.update()
                new += 1
                if time.monotonic() - last > write_every:
                    os.fsync(fh.fileno())
                    atomic_write_json(out, summarize(meta, recs, samples, rpath.name))
                    last = time.monotonic()
                if stop_after is not None and new >= stop_after:
                    break
    finally:
        bar.close()
        fh.flush()
        os.fsync(fh.fileno())
        doc = summarize(meta, recs, samples, rpath.name)
        atomic_write_json(out, doc)
    return doc
