"""Ensemble statistics of the catalog: the paper's Fig. hyperhypoprob and Fig. posprob.

    python studies/catalog_statistics.py [--catalog-dir catalog] [--out-dir DIR] [--time-budget 480]
                                            [--max-per-file K] [--jobs 2] [--write-companions] [--fresh]

Every distinct packing of catalog/<bc>/N<n>.json is weighted by its ``count`` (paper-protocol samples that
landed in it), so the statistics are probabilities over the sampled ensemble (accepted samples; the
rejected and failed samples of the generator are reported, not counted); packings found only by the
discovery pass (count 0) carry no weight and are left out.

1. P(isostatic / hyperstatic / hypostatic), P(N_c) and P(N_c - N_d) per boundary and N, and the number
   of distinct packings (with the generator's completeness estimate).
2. P_+ = probability that a rattler-free cell has lambda_c(theta) > 0 on a nonzero range of
   theta in [0, pi/2) (the paper's range), with lambda from `enumjam analyze` (linear response,
   protocol 2 compression 1e-7..1e-2, saddle states and rearrangements excluded):
     * `low`   : G = G0 + lambda p refitted over the usable pressures p <= 1e-4,
     * `onset` : the companion's `lambda_onset` (usable pressures within x100 of the lowest, p <= 1e-5),
     * `full`  : the companion's `lambda` (every usable pressure 1e-7..1e-2, the paper's definition).
   lambda(theta) holds exactly the five Fourier terms 1, cos 2t, sin 2t, cos 4t, sin 4t
   (docs/mechanics.md), so "a nonzero range" is decided on that interpolant on a fine grid
   (max_theta lambda > 1e-6 max|lambda|), and also reported on the raw theta grid.
   Packings with rattlers are excluded, as in the paper.

`enumjam analyze` is run as a subprocess on sub-catalogs (chunks of the rattler-free packings, most
frequent first) written into --out-dir (default studies/catalog_statistics_out/, never catalog/);
per-packing results are cached there (keyed by id and phi_J, and the analyze settings), so a rerun only
analyses packings that are new.  When the time budget runs out the remaining packings are left
unanalysed: P_+ is then given over the analysed weight together with the bounds obtained by assuming
every unanalysed packing negative / positive.  With --write-companions the full companion file of each
catalog is also written where `enumjam analyze --catalog FILE` puts it by default (the user cache, where
`enumjam gallery` finds it).

Writes docs/catalog_statistics.md and docs/figures/stats_{structure,contacts,posprob}.png.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from stats_common import BCS, DEFS, FINE, NS, P_LOW, POS_TOL, ROOT, STABS
from stats_report import claims, f3, figures, markdown

from enumjam.errors import EnumjamError
from enumjam.fourier import design, fourier_fit
from enumjam.mechanics.compression import fit_lambda, usable_pressures


# ----------------------------------------------------------------------------------------- catalog
def load_catalogs(cdir: Path):
    from enumjam import catalog as C
    out = {}
    for bc in BCS:
        for n in NS:
            f = cdir / bc / f"N{n}.json"
            if not f.exists():
                out[bc, n] = {"status": "missing", "path": f}
                continue
            try:
                cat = C.load(f)
            except EnumjamError as exc:
                out[bc, n] = {"status": f"unreadable: {exc}", "path": f}
                continue
            # the ensemble is the paper pass's: a packing found only by discovery (count 0) has no weight in
            # it and is left out here (the file's completeness label still describes its whole set)
            cat = {**cat, "packings": [e for e in cat["packings"] if e["count"] > 0]}
            req = cat.get("samples_requested")
            partial = (req is not None and cat["samples"] < req) or not cat["completeness"].get("complete", False)
            out[bc, n] = {"status": "partial" if partial else "complete", "path": f, "cat": cat,
                          "mtime": f.stat().st_mtime}
    return out


def fingerprint(e) -> str:
    key = str(e["id"]) + "|" + str(e["phi_J"]) + "|" + json.dumps(e["positions"])
    return hashlib.sha1(key.encode()).hexdigest()[:16]


def structure_stats(cat):
    P = cat["packings"]
    w = np.array([e["count"] for e in P], dtype=float)
    W = w.sum()
    res = {"distinct": len(P), "weight": int(W), "samples": cat["samples"], "rejected": cat["rejected"],
           "failed": cat["failed"], "samples_requested": cat.get("samples_requested"),
           # the paper pass's own estimates (a file with a discovery pass computes `completeness` on that)
           "completeness": cat.get("completeness_paper", cat["completeness"])}
    for s in STABS:
        m = np.array([e["stability"] == s for e in P])
        res[f"P_{s}"] = float(w[m].sum() / W) if W else float("nan")
        res[f"n_{s}"] = int(m.sum())
    nc, dn = {}, {}
    for e, wi in zip(P, w):
        nc[e["n_contacts"]] = nc.get(e["n_contacts"], 0.0) + wi / W
        d = e["n_contacts"] - e["n_dof"]
        dn[d] = dn.get(d, 0.0) + wi / W
    res["P_Nc"] = dict(sorted(nc.items()))
    res["P_excess"] = dict(sorted(dn.items()))
    r = np.array([e["n_rattlers"] > 0 for e in P])
    res["n_rattler_packings"] = int(r.sum())
    res["P_rattler"] = float(w[r].sum() / W) if W else float("nan")
    return res


# ------------------------------------------------------------------------------------- mechanics
def analyze_settings(args, rest="fixed"):
    """The `enumjam analyze` options of a run; ``rest`` is the flw reading of the rest lengths above onset."""
    return {"theta_steps": args.theta_steps, "pressures": args.pressures, "rest": rest}


RAW_KEYS = ("id", "stability", "n_contacts", "n_dof", "n_quartic", "expected_quartic", "G0", "lambda",
            "lambda_onset", "lambda_a", "lambda_dc", "theta_0", "fit_r2", "rearrangements", "unstable", "n_used",
            "pressures", "pressure_fit", "pressure_kind", "G", "seconds")
CACHE_FORMAT = 3


def cache_path(out_dir: Path, bc, n, rest="fixed"):
    return out_dir / f"{bc}_N{n}.{rest}.results.json"


def read_cache(out_dir, bc, n, settings):
    f = cache_path(out_dir, bc, n, settings["rest"])
    if not f.exists():
        return {}
    try:
        d = json.loads(f.read_text())
    except json.JSONDecodeError:
        return {}
    if d.get("settings") != settings or d.get("cache_format") != CACHE_FORMAT:
        return {}
    return d.get("packings", {})


def write_cache(out_dir, bc, n, settings, packings):
    f = cache_path(out_dir, bc, n, settings["rest"])
    tmp = f.with_name(f.name + ".tmp")
    tmp.write_text(json.dumps({"cache_format": CACHE_FORMAT, "settings": settings, "packings": packings}))
    os.replace(tmp, f)


def run_analyze(sub_catalog: Path, out: Path, settings, log):
    cmd = [sys.executable, "-m", "enumjam", "analyze", "--catalog", str(sub_catalog), "--out", str(out),
           "--theta-steps", str(settings["theta_steps"]), "--pressures", settings["pressures"],
           "--rest", settings["rest"]]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        log(f"    analyze failed (rc {r.returncode}): {r.stderr.strip().splitlines()[-1:]}")
        return None, dt
    return json.loads(out.read_text()), dt


def fit_points(pack):
    """The companion's usable pressures (`usable_pressures`: not rearranged, not a saddle), a warning, and
    the saddle states' pressures."""
    if pack.get("lambda") is None:
        return np.zeros(len(pack["G"]), dtype=bool), "no fit (fewer than 2 usable pressures)", []
    return usable_pressures(pack), "", sorted(float(u["pressure"]) for u in pack["unstable"])


def fourier5(theta, lam):
    """The 5-term series (1, cos 2t, sin 2t, cos 4t, sin 4t) on the FINE grid, and its max residual."""
    c, fitted, _ = fourier_fit(theta, lam)
    return design(FINE) @ c, float(np.abs(fitted - lam).max())


def positivity(theta, lam):
    lam = np.asarray(lam, dtype=float)
    scale = float(np.abs(lam).max())
    fine, resid = fourier5(theta, lam)
    tol = POS_TOL * scale
    return {"pos": bool(fine.max() > tol), "pos_grid": bool((lam > tol).any()),
            "frac_pos": float((fine > tol).mean()), "max": float(fine.max()), "min": float(fine.min()),
            "marginal": bool(abs(fine.max()) <= 0.02 * float(np.median(np.abs(lam)))),
            "fourier_resid": resid / max(scale, 1e-300)}


def summarize_packing(doc, pack):
    # a compression that failed part-way stops the packing's series early: its own pressures
    p = np.asarray(pack.get("pressures") or doc["pressures"], dtype=float)
    theta = np.asarray(doc["theta"], dtype=float)
    G = np.asarray(pack["G"], dtype=float)
    p = p[:len(G)]                      # a truncated series is a prefix of the requested pressures
    # the companion fits G against its `pressure_fit` (the total pressure for flw under fixed rest
    # lengths, else the measured granular one); the target pressures p only select the points
    pf = np.asarray(pack["pressure_fit"], dtype=float)[:len(G)]
    use, warn, unstable = fit_points(pack)
    r = {"id": pack["id"], "stability": pack["stability"], "n_used": pack["n_used"],
         "n_rearranged": len(pack.get("rearrangements") or []), "unstable_p": unstable, "warn": warn,
         "seconds": pack.get("seconds")}
    lams = {}
    if pack.get("lambda") is not None:
        lams["full"] = np.asarray(pack["lambda"], dtype=float)
        _, l2, _ = fit_lambda(pf, G, use)
        r["refit_full_err"] = float(np.abs(l2 - lams["full"]).max() / max(np.abs(lams["full"]).max(), 1e-300))
    if pack.get("lambda_onset") is not None:
        lams["onset"] = np.asarray(pack["lambda_onset"], dtype=float)
    low = use & (p <= P_LOW * (1 + 1e-9))
    if low.sum() >= 2:
        _, lams["low"], _ = fit_lambda(pf, G, low)
        r["n_low"] = int(low.sum())
    for k, lam in lams.items():
        r[k] = positivity(theta, lam)
        r[k]["lambda_dc"] = float(np.mean(lam))
    return r


def plan_file(bc, n, info, args, settings):
    """Rattler-free packings of one catalog file, their cached summaries and the chunks still to analyse."""
    cat = info["cat"]
    cache = {} if args.fresh else read_cache(args.out_dir, bc, n, settings)
    free = [e for e in cat["packings"] if e["n_rattlers"] == 0]
    todo = [e for e in sorted(free, key=lambda e: -e["count"])
            if cache.get(str(e["id"]), {}).get("fp") != fingerprint(e)]
    if args.max_per_file is not None:
        done_n = len(free) - len(todo)
        todo = todo[:max(0, args.max_per_file - done_n)]
    chunks = [todo[i:i + args.chunk] for i in range(0, len(todo), args.chunk)]
    return {"bc": bc, "n": n, "info": info, "free": free, "cache": cache, "chunks": chunks, "settings": settings,
            "analysed_now": 0, "analyse_seconds": 0.0, "skipped_budget": 0}


def run_all(plans, args, log, deadline):
    """Run every chunk of every file (smallest N first) on --jobs workers until the deadline."""
    tmpd = Path(tempfile.mkdtemp(prefix="run_", dir=args.out_dir))
    jobs = [(pl, ci, ch) for pl in plans for ci, ch in enumerate(pl["chunks"])]
    # smallest N first, and within one N the files round-robin (a time-out then thins every boundary)
    jobs.sort(key=lambda j: (j[0]["n"], j[1], BCS.index(j[0]["bc"]), j[0]["settings"]["rest"]))

    def work(job):
        pl, ci, chunk = job
        if time.time() > deadline:
            return job, None, 0.0
        sub = dict(pl["info"]["cat"])
        sub["packings"] = chunk
        # a sub-catalog must stay consistent (catalog.check): its samples are the chunk's counts
        sub["samples"] = sum(e["count"] for e in chunk) + sub.get("rejected", 0) + sub.get("failed", 0) \
            + sub.get("unverified_samples", 0)
        if "discover_samples" in sub:           # ... and so are its discovery samples
            sub["discover_samples"] = sum(e.get("discover_count", 0) for e in chunk) + sum(
                sub.get(f, 0) for f in ("discover_rejected", "discover_failed", "discover_unverified_samples"))
        tag = f"{pl['bc']}_N{pl['n']}_{pl['settings']['rest']}_chunk{ci}"
        sp = tmpd / f"{tag}.json"
        sp.write_text(json.dumps(sub))
        doc, dt = run_analyze(sp, tmpd / f"{tag}.mechanics.json", pl["settings"], log)
        return job, doc, dt

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as ex:
        futs = [ex.submit(work, j) for j in jobs]
        for fu in as_completed(futs):
            (pl, ci, chunk), doc, dt = fu.result()
            if doc is None:
                pl["skipped_budget"] += len(chunk)
                continue
            pl["analyse_seconds"] += dt
            fps = {e["id"]: fingerprint(e) for e in chunk}
            for pack in doc["packings"]:
                raw = {k: pack.get(k) for k in RAW_KEYS}
                pl["cache"][str(pack["id"])] = {"id": pack["id"], "fp": fps[pack["id"]], "raw": raw,
                                                "theta": doc["theta"], "pressures": doc["pressures"]}
                pl["analysed_now"] += 1
            for sk in doc["skipped"]:                   # errors (no rattlers here by construction)
                pl["cache"][str(sk["id"])] = {"id": sk["id"], "fp": fps[sk["id"]], "error": sk["reason"]}
            write_cache(args.out_dir, pl["bc"], pl["n"], pl["settings"], pl["cache"])
            log(f"    {pl['bc']} N{pl['n']} ({pl['settings']['rest']}) chunk {ci}: {len(chunk)} packings in {dt:.1f} s "
                f"(elapsed {time.time() - (deadline - args.time_budget):.0f} s)")
    for f in tmpd.iterdir():
        f.unlink()
    tmpd.rmdir()


def write_companion(pl, settings, log):
    from enumjam.commands.analyze import companion_path
    info = pl["info"]
    comp = companion_path(info["path"])
    if comp.exists() and comp.stat().st_mtime >= info["mtime"]:
        return
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "enumjam", "analyze", "--catalog", str(info["path"]),
                    "--theta-steps", str(settings["theta_steps"]), "--pressures", settings["pressures"],
                    "--rest", settings["rest"]],
                   cwd=ROOT, check=False, capture_output=True)
    log(f"    companion {comp} written in {time.perf_counter() - t0:.1f} s")


def file_results(pl):
    """Per-packing summaries, recomputed from the cached companion data on every run."""
    valid = {str(e["id"]): fingerprint(e) for e in pl["free"]}
    out = {}
    for k, v in pl["cache"].items():
        if valid.get(k) != v.get("fp"):
            continue
        out[k] = v if "error" in v else summarize_packing(v, v["raw"])
    return out


def posprob(cat, free, results, half_phis=()):
    w = {e["id"]: e["count"] for e in cat["packings"]}
    W_all = sum(w.values())
    W_free = sum(w[e["id"]] for e in free)
    out = {"n_free": len(free), "n_rattler": len(cat["packings"]) - len(free), "W_free": W_free,
           "W_rattler": W_all - W_free}
    ok = [r for r in results.values() if "error" not in r]
    out["n_error"] = sum(1 for r in results.values() if "error" in r)
    out["errors"] = [(r["id"], r["error"]) for r in results.values() if "error" in r]
    out["n_unstable_cells"] = sum(1 for r in ok if r.get("unstable_p"))
    out["n_rearranged_cells"] = sum(1 for r in ok if r.get("n_rearranged"))
    out["warnings"] = [(r["id"], r["warn"]) for r in ok if r.get("warn")]
    for d in DEFS:
        have = [r for r in ok if d in r]
        Wa = sum(w[r["id"]] for r in have)
        Wp = sum(w[r["id"]] for r in have if r[d]["pos"])
        Wg = sum(w[r["id"]] for r in have if r[d]["pos_grid"])
        npos = sum(1 for r in have if r[d]["pos"])
        out[d] = {"n": len(have), "W": Wa, "P": Wp / Wa if Wa else float("nan"),
                  "P_grid": Wg / Wa if Wa else float("nan"),
                  "lo": Wp / W_free if W_free else float("nan"),
                  "hi": (Wp + W_free - Wa) / W_free if W_free else float("nan"),
                  "coverage": Wa / W_free if W_free else float("nan"),
                  "n_pos": npos, "frac_distinct": npos / len(have) if have else float("nan"),
                  "n_marginal": sum(1 for r in have if r[d]["marginal"]),
                  "mean_frac_theta": (sum(w[r["id"]] * r[d]["frac_pos"] for r in have) / Wa) if Wa else float("nan")}
        out[d]["pos_ids"] = sorted(r["id"] for r in have if r[d]["pos"])
        # positive cells whose phi_J equals that of a packing with N/2 disks (1e-9 relative): supercells
        phi = {e["id"]: float(e["phi_J"]) for e in cat["packings"]}
        sup = [i for i in out[d]["pos_ids"] if any(abs(phi[i] - q) <= 1e-9 * q for q in half_phis)]
        out[d]["super_ids"] = sup
        Ws = sum(w[i] for i in sup)
        out[d]["P_nosuper"] = (Wp - Ws) / (Wa - Ws) if Wa > Ws else float("nan")
    # packings whose sign verdict differs between definitions
    out["disagree_low_full"] = sorted(r["id"] for r in ok if "low" in r and "full" in r
                                      and r["low"]["pos"] != r["full"]["pos"])
    out["max_fourier_resid"] = max([r[d]["fourier_resid"] for r in ok for d in DEFS if d in r] or [0.0])
    out["max_refit_err"] = max([r.get("refit_full_err", 0.0) for r in ok] or [0.0])
    secs = [r["seconds"] for r in ok if r.get("seconds") is not None]
    out["sec_per_packing"] = float(np.mean(secs)) if secs else float("nan")
    return out


def readings_section(M, M_alt, rests):
    """flw P_+ under every reading of the rest lengths, side by side, and what each says of the paper."""
    if not M_alt:
        return ""
    alts = list(M_alt)
    L = ["### flw P_+ under both readings of the rest lengths", "",
         f"The table above gives flw under `{rests[0]}`. `fixed`: onset L0 kept, lambda fitted against the total "
         "pressure; `scaled`: L0 shrinks with the compression, lambda against the granular pressure "
         "(docs/model.md, protocol 2). Same definitions (low: p <= 1e-4; full: 1e-7..1e-2).", "",
         "| N | analysed | " + " | ".join(f"P_+ low ({r}) | P_+ full ({r})" for r in [rests[0]] + alts) + " |",
         "|" + "---|" * (2 + 2 * (1 + len(alts)))]
    for n in NS:
        if ("flw", n) not in M:
            continue
        ms = [M["flw", n]] + [M_alt[r].get(n) for r in alts]
        cells = []
        for m in ms:
            cells += ["-", "-"] if m is None else [f3(m["low"]["P"]), f3(m["full"]["P"])]
        L.append(f"| {n} | {ms[0]['low']['n']}/{ms[0]['n_free']} | " + " | ".join(cells) + " |")
    L += [""]
    for r, mm in [(rests[0], {n: M["flw", n] for n in NS if ("flw", n) in M})] + list(M_alt.items()):
        seq = [(n, mm[n]["full"]["P"]) for n in NS if n in mm and mm[n]["full"]["n"] and n >= 4]
        dec = all(b <= a for (_, a), (_, b) in zip(seq, seq[1:]))
        mixed = all(0 < P < 1 for _, P in seq)
        L.append(f"* rest `{r}`: P_+ (full) of flw for N = {', '.join(str(n) for n, _ in seq)}: "
                 f"{', '.join(f3(P) for _, P in seq)}; \"P_+ decreases with N\" "
                 f"{'reproduced' if dec and len(seq) > 1 else 'not reproduced'}; \"flw cells with lambda > 0 as "
                 f"well as lambda < 0\" (0 < P_+ < 1 at every N) {'reproduced' if mixed else 'not reproduced'}.")
    return "\n".join(L + [""])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--catalog-dir", type=Path, default=ROOT / "catalog")
    ap.add_argument("--out-dir", type=Path, default=ROOT / "studies" / "catalog_statistics_out",
                    help="sub-catalogs, companion chunks and the per-packing cache (never catalog/)")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "catalog_statistics.md")
    ap.add_argument("--fig-dir", type=Path, default=ROOT / "docs" / "figures")
    ap.add_argument("--time-budget", type=float, default=480.0, help="seconds for new `enumjam analyze` runs")
    ap.add_argument("--max-per-file", type=int, default=None,
                    help="analyse at most K packings per file (most frequent first)")
    ap.add_argument("--chunk", type=int, default=40, help="packings per `enumjam analyze` subprocess")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--theta-steps", type=int, default=32)
    ap.add_argument("--pressures", default="1e-7:1e-2:11")
    ap.add_argument("--write-companions", action="store_true",
                    help="also write the full companion file of each catalog where `enumjam analyze` puts it by "
                         "default (<cache>/enumjam/mechanics/<bc>/N<n>.<rest>.<key>.mechanics.json), where the gallery "
                         "finds it")
    ap.add_argument("--fresh", action="store_true", help="ignore the cache in --out-dir")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--rest", choices=("fixed", "scaled", "both"), default="both",
                    help="flw rest lengths above onset for P_+ (docs/model.md, protocol 2); pbc and fxw have no "
                         "springs; the main tables use the first reading of `both` (fixed)")
    args = ap.parse_args(argv)
    rests = ["fixed", "scaled"] if args.rest == "both" else [args.rest]
    t_start = time.time()
    args.out_dir = args.out_dir.resolve()
    if args.out_dir.is_relative_to(args.catalog_dir.resolve()):
        raise SystemExit("--out-dir must not lie inside the catalog directory")
    args.out_dir.mkdir(parents=True, exist_ok=True)
    settings = analyze_settings(args, rests[0])
    log = lambda s: print(s, flush=True)  # noqa: E731

    cats = load_catalogs(args.catalog_dir)
    S = {k: structure_stats(v["cat"]) for k, v in cats.items() if "cat" in v}
    for (bc, n), v in cats.items():
        log(f"{bc} N{n}: {v['status']}" + (f", {S[bc, n]['distinct']} packings, {S[bc, n]['weight']} accepted samples"
                                           if (bc, n) in S else ""))
    deadline = t_start + args.time_budget
    plans = [plan_file(bc, n, cats[bc, n], args, settings) for n in NS for bc in BCS if "cat" in cats[bc, n]]
    extra = [plan_file("flw", n, cats["flw", n], args, analyze_settings(args, r))
             for r in rests[1:] for n in NS if "cat" in cats["flw", n]]
    log(f"to analyse: {sum(len(c) for pl in plans + extra for c in pl['chunks'])} packings in "
        f"{sum(len(pl['chunks']) for pl in plans + extra)} chunks")
    run_all(plans + extra, args, log, deadline)
    M, M_alt, timing_rows = {}, {r: {} for r in rests[1:]}, []
    for pl in plans + extra:
        primary = pl["settings"]["rest"] == rests[0] or pl["bc"] != "flw"
        if args.write_companions and primary:
            write_companion(pl, settings, log)
        half = cats.get((pl["bc"], pl["n"] // 2), {}).get("cat")
        half_phis = [float(e["phi_J"]) for e in half["packings"]] if half else []
        m = posprob(pl["info"]["cat"], pl["free"], file_results(pl), half_phis)
        if primary:
            M[pl["bc"], pl["n"]] = m
        else:
            M_alt[pl["settings"]["rest"]][pl["n"]] = m
        rtag = f" ({pl['settings']['rest']})" if pl["bc"] == "flw" else ""
        timing_rows.append((pl["bc"] + rtag, pl["n"], len(pl["free"]), pl["analysed_now"], pl["analyse_seconds"],
                            m["sec_per_packing"], pl["skipped_budget"]))
    total = time.time() - t_start
    timing = ("| bc | N | rattler-free packings | analysed in this run | subprocess seconds (summed over jobs) | "
              "analyze seconds per packing (in-process, from the companion) | left out (time budget) |\n"
              "|---|---|---|---|---|---|---|\n"
              + "\n".join(f"| {bc} | {n} | {k} | {a} | {s:.1f} | {p:.2f} | {b} |"
                          for bc, n, k, a, s, p, b in timing_rows)
              + f"\n\nTotal wall time {total:.0f} s with --jobs {args.jobs} and --time-budget {args.time_budget:g} s "
              "(a cached rerun only analyses new packings).")
    left = [f"{bc} N={n}: {b} of {k}" for bc, n, k, _, _, _, b in timing_rows if b > 0]
    if left:
        timing += ("\n\n**Left out within the time budget** (rattler-free packings without lambda; most frequent "
                   "analysed first, so P_+ is over the analysed weight, with [lo, hi] bounds): " + "; ".join(left)
                   + ". Rerun with a larger --time-budget to complete them (the cache keeps what is done).")
    meta = {"when": time.strftime("%Y-%m-%d %H:%M"), "cmd": "`python studies/catalog_statistics.py "
            + " ".join(argv if argv is not None else sys.argv[1:]) + "`", "seconds": total, "settings": settings,
            "claims": claims(cats, S, M, rests[0]), "timing": timing,
            "readings": readings_section(M, M_alt, rests)}
    md = markdown(cats, S, M, meta)
    if not args.no_figures:
        figures(S, M, args.fig_dir, M_alt, rests[0])
    args.doc.parent.mkdir(parents=True, exist_ok=True)
    args.doc.write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
