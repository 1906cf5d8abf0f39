"""The stability matrix: does every jam, at every setting, end in a verified packing?

    python studies/stability_matrix.py                  # full matrix, 10 seeds (resumes its JSONL)
    python studies/stability_matrix.py --seeds 2        # quick baseline
    python studies/stability_matrix.py --report         # rewrite docs/stability.md from the JSONL only
    python studies/stability_matrix.py --case "pb 1e2" flw 16 3   # one jam, printed (a reproducer)

Design: one factor at a time around the defaults (ratio 1.4, eps_pb = eps_bb = 1, p_t = 1e-7, paper
protocol), each crossed with N in {2, 4, 8, 16} and with the boundaries where the factor applies (eps_pb:
fxw and flw; eps_bb: flw; p_t and ratio: all three):

    eps_pb, eps_bb in {1e-2, 1e-1, 1, 1e1, 1e2, 1e3};  p_t in {1e-12, 1e-10, 1e-7, 1e-4, 1e-2};
    ratio in {1, 1.4, 2}.

Each jam (`enumjam.protocols.jam`) is followed by the checks a packing must pass (docs/model.md):
status 0 (target pressure reached), `analyze(...).stable` (no negative or extra zero Hessian mode, no
loaded rattler), float64 Newton refinement at p_t (`enumjam.refine.refine`: converged and the contact
network unchanged), and a modulus: linear-response G(theta = 0.37) of the refined state
(`enumjam.mechanics.elastic.elastic`), finite, with a positive smallest reduced eigenvalue.
A jam that passes all of them is *verified*.  A jam that reaches p_t in a state that is not
mechanically stable is rejected (the paper protocol's rule); it is then also left along its softest
mode and jammed again (`enumjam.protocols.escape_saddles`, as `enumjam jam --escape 3`) and that end
state checked the same way: the report gives both rates.  On seeds 0 and 1 of N <= 8 the float64 phi_J
(Richardson, `phi_j_float`) is compared with a 100-digit reference (`jamming_point(dps=100)`).
A setting that `jam` refuses up front (EnumjamError, one line) is reported as refused, with the reason.

Every finished jam is one line of studies/stability_matrix.jsonl (flushed and fsynced), so the run
resumes where it stopped after SIGINT, SIGTERM or kill -9 (an unfinished last line is dropped).
A progress line goes to stderr.  At the end (and with --report) the per-setting table and the failures
with their reproducers replace the ``stability_matrix`` block of docs/stability.md.
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse
import json
import re
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
JSONL = ROOT / "studies" / "stability_matrix.jsonl"
DOC = ROOT / "docs" / "stability.md"
BCS = ("pbc", "fxw", "flw")
NS = (2, 4, 8, 16)
THETA = 0.37
BASE = {"ratio": 1.4, "eps_pb": 1.0, "eps_bb": 1.0, "p": 1e-7}
DECADES = (1e-2, 1e-1, 1e1, 1e2, 1e3)
ESCAPE_TRIES = 3     # saddles left at most, for the escape measurement of rejected jams


def settings() -> dict:
    """name -> (parameters, boundaries it applies to)."""
    out = {"base": (dict(BASE), BCS)}
    for v in DECADES:
        out[f"eps_pb {v:g}"] = (dict(BASE, eps_pb=v), ("fxw", "flw"))
    for v in DECADES:
        out[f"eps_bb {v:g}"] = (dict(BASE, eps_bb=v), ("flw",))
    for v in (1e-12, 1e-10, 1e-4, 1e-2):
        out[f"p_t {v:g}"] = (dict(BASE, p=v), BCS)
    for v in (1.0, 2.0):
        out[f"ratio {v:g}"] = (dict(BASE, ratio=v), BCS)
    return out


def tasks(seeds: int):
    for name, (prm, bcs) in settings().items():
        for bc in bcs:
            for n in NS:
                for seed in range(seeds):
                    yield name, prm, bc, n, seed


def key(name, bc, n, seed) -> str:
    return f"{name}|{bc}|{n}|{seed}"


def reproducer(prm, bc, n, seed) -> str:
    return (f"python -c \"from enumjam.protocols import jam; r = jam('{bc}', {n}, {prm['ratio']:g}, {seed}, "
            f"p_target={prm['p']:g}, eps_pb={prm['eps_pb']:g}, eps_bb={prm['eps_bb']:g}); "
            f"print(r.status, r.max_force, r.pressure)\"")


def run_one(name, prm, bc, n, seed, reference: bool) -> dict:
    """One jam and its checks; every outcome is a field of the returned record."""
    import mpmath as mp

    from enumjam import refine as R
    from enumjam.errors import EnumjamError
    from enumjam.protocols import escape_saddles, jam

    rec = dict(setting=name, bc=bc, n=n, seed=seed, **prm)
    t0 = time.perf_counter()
    try:
        r = jam(bc, n, prm["ratio"], seed, p_target=prm["p"], eps_pb=prm["eps_pb"], eps_bb=prm["eps_bb"])
    except EnumjamError as ex:
        rec.update(refused=str(ex), verified=False, sec=time.perf_counter() - t0)
        return rec
    rec.update(status=r.status, steps=r.n_fire_steps, fire_force=r.max_force, p_stop=r.pressure,
               jam_sec=r.seconds)
    net = checks(r, prm, rec)
    rec["verified"] = verified(rec)
    if r.status == 0 and rec.get("stable") is False:
        # the paper protocol rejects an unstable end state; measured beside it: does leaving the
        # saddle (`escape_saddles`, jam --escape) reach a verified packing?
        esc = {}
        try:
            r2 = escape_saddles(r, prm["p"], tries=ESCAPE_TRIES)
            esc.update(status=r2.status, escapes=r2.escapes)
            checks(r2, prm, esc)
        except Exception as ex:  # noqa: BLE001
            esc["error"] = f"escape: {type(ex).__name__}: {str(ex)[:120]}"
        rec["escape"] = esc
        rec["escape_verified"] = verified(esc)
    if reference and rec["verified"]:       # phi_J is measured, not part of the verification
        try:
            pj = R.jamming_point(r.cell, dps=100, net=net)
            pf = R.phi_j_float(r.cell, prm["p"], net=net)
            rec["phiJ_err"] = float(abs(mp.mpf(pf) - pj))
        except Exception as ex:  # noqa: BLE001
            rec["phiJ_error"] = f"{type(ex).__name__}: {str(ex)[:120]}"
    rec["sec"] = time.perf_counter() - t0
    return rec


def checks(r, prm, rec):
    """analyze, refine, modulus of a jam's end state, each outcome a field of ``rec``; returns the
    contact network (None if the jam failed or analyze raised)."""
    from enumjam import refine as R
    from enumjam.contacts import analyze
    from enumjam.mechanics import elastic as E

    stage, net = "jam", None
    try:
        if r.status == 0:
            stage = "analyze"
            net = analyze(r.cell)
            rec.update(stable=bool(net.stable), stability=net.stability, ambiguous=bool(net.ambiguous))
            if net.stable:
                stage = "refine"
                rf = R.refine(r.cell, prm["p"], net=net)
                rec.update(refine_res=float(rf.residuals[-1]), refine_ok=bool(rf.converged),
                           network_ok=bool(rf.network_ok))
                stage = "modulus"
                el = E.elastic(rf.cell)
                G = float(el.G(THETA)[0])
                rec.update(G=G, min_eig=float(el.min_eig))
    except Exception as ex:  # noqa: BLE001 - a failure of the engine is the measurement
        rec["error"] = f"{stage}: {type(ex).__name__}: {str(ex)[:120]}"
    return net


def verified(rec) -> bool:
    """Status 0, stable, refined (converged, same network), finite G with a positive smallest eigenvalue.
    (An error of the phi_J reference, recorded as ``error`` by the first baseline run, does not count.)"""
    err = rec.get("error", "")
    if err.startswith("phi_J"):
        rec.setdefault("phiJ_error", err[7:])
        err = ""
    return bool("refused" not in rec and rec.get("status") == 0 and rec.get("stable") and rec.get("refine_ok")
                and rec.get("network_ok") and np.isfinite(rec.get("G", np.nan)) and rec.get("min_eig", -1) > 0
                and not err)


def why(rec) -> str:
    """The first check a jam failed."""
    if "refused" in rec:
        return "refused"
    if rec["status"] != 0:
        return f"status {rec['status']}"
    if rec.get("error", "").startswith("phi_J"):
        rec = {k: v for k, v in rec.items() if k != "error"}
    if "error" in rec and not rec.get("stable", True):
        return "error"
    if not rec.get("stable"):
        return "unstable (rejected)"
    if "error" in rec:
        return rec["error"].split(":")[0] + " error"
    if not rec.get("refine_ok"):
        return "refine not converged"
    if not rec.get("network_ok"):
        return "refine changed network"
    return "modulus"


# ------------------------------------------------------------------ journal
def load(path: Path) -> dict:
    done = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue                    # an unfinished last line (kill -9): that jam reruns
            done[key(rec["setting"], rec["bc"], rec["n"], rec["seed"])] = rec
    return done


def append(path: Path, rec: dict) -> None:
    with open(path, "a") as f:
        f.write(json.dumps(rec) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _stop(signum, frame):
    raise KeyboardInterrupt


# ------------------------------------------------------------------ report
def fmt(v, d=1):
    return "-" if v is None else f"{v:.{d}e}"


def report(done: dict, seeds_wanted: int) -> str:
    sets = settings()
    by = defaultdict(list)
    for rec in done.values():
        rec["verified"] = verified(rec)
        by[rec["setting"]].append(rec)
    rows, fails = [], []
    for name, (prm, bcs) in sets.items():
        rs = by.get(name, [])
        if not rs:
            continue
        ok = sum(r["verified"] for r in rs)
        ok_esc = sum(r["verified"] or bool(r.get("escape_verified")) for r in rs)
        refused = [r for r in rs if "refused" in r]
        modes = defaultdict(int)
        for r in rs:
            if not r["verified"]:
                modes[why(r)] += 1
        fres = [r["fire_force"] for r in rs if r.get("status") == 0]
        rres = [r["refine_res"] for r in rs if "refine_res" in r]
        perr = [r["phiJ_err"] for r in rs if "phiJ_err" in r]
        perr_fail = sum("phiJ_error" in r for r in rs)
        seeds = sorted({r["seed"] for r in rs})
        rate = ok / len(rs)
        rows.append([name, ", ".join(bcs), f"{len(seeds)}", len(rs), ok, f"{100 * rate:.1f}",
                     "yes" if rate >= 0.99 else ("refused" if len(refused) == len(rs) else "**no**"),
                     f"{100 * ok_esc / len(rs):.1f}",
                     "; ".join(f"{k}: {v}" for k, v in sorted(modes.items())) or "-",
                     fmt(max(fres)) if fres else "-", fmt(max(rres)) if rres else "-",
                     (f"{fmt(max(perr))} ({len(perr)})" if perr else "-")
                     + (f"; {perr_fail} failed" if perr_fail else "")])
        for r in rs:
            if not r["verified"]:
                fails.append(r)
    n_all = len(done)
    n_ok = sum(r["verified"] for r in done.values())
    n_esc = sum(r["verified"] or bool(r.get("escape_verified")) for r in done.values())
    miss = [r[0] for r in rows if r[6] == "**no**"]
    miss_esc = [r[0] for r in rows if float(r[7]) < 99.0]
    hdr = ["setting", "boundaries", "seeds", "jams", "verified", "%", ">= 99 %",
           "% with saddles left (--escape 3)", "failures by first failed check",
           "max FIRE |F| (status 0)", "max refine residual", "max |phi_J(f64) - phi_J(100 digits)| (cells)"]
    md = [(f"{n_ok} of {n_all} jams verified ({100 * n_ok / max(n_all, 1):.1f} %), {len(rows)} settings, "
          f"seeds 0..{seeds_wanted - 1} wanted per (setting, boundary, N), N in {{2, 4, 8, 16}}; "
          f"{sum(r['sec'] for r in done.values()) / 60:.1f} min of jams and checks. Settings below 99 %: "
          f"{', '.join(miss) if miss else 'none'}.  With the rejected (unstable) end states left along "
          f"their softest mode (`escape_saddles`, `enumjam jam --escape 3`): {n_esc} of {n_all} "
          f"({100 * n_esc / max(n_all, 1):.1f} %), settings below 99 %: "
          f"{', '.join(miss_esc) if miss_esc else 'none'}."), "",
          "| " + " | ".join(hdr) + " |", "|" + "---|" * len(hdr)]
    md += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    md += ["", f"Failures ({len(fails)}), each with its reproducer (run from the repository root):", ""]
    if fails:
        h2 = ["setting", "bc", "N", "seed", "first failed check", "FIRE |F| / p at stop", "detail", "reproducer"]
        md += ["| " + " | ".join(h2) + " |", "|" + "---|" * len(h2)]
        for r in sorted(fails, key=lambda r: (r["setting"], r["bc"], r["n"], r["seed"]))[:200]:
            detail = r.get("refused") or r.get("error") or (
                f"stability {r.get('stability')}" if r.get("status") == 0 else "")
            if "refine_res" in r and not (r.get("refine_ok") and r.get("network_ok")):
                detail = f"refine residual {r['refine_res']:.1e}, network_ok {r.get('network_ok')}"
            if "escape" in r:
                e = r["escape"]
                detail += (f"; escape: verified packing after {e.get('escapes')} saddle(s)"
                           if r.get("escape_verified")
                           else f"; escape: not verified ({why(e) if 'status' in e else e.get('error')})")
            md.append(f"| {r['setting']} | {r['bc']} | {r['n']} | {r['seed']} | {why(r)} | "
                      f"{fmt(r.get('fire_force'))} / {fmt(r.get('p_stop'))} | {detail} | "
                      f"`python studies/stability_matrix.py --case \"{r['setting']}\" {r['bc']} {r['n']} {r['seed']}`"
                      + (f" or `{reproducer(r, r['bc'], r['n'], r['seed'])}`"
                         if "status" in r and r["status"] != 0 else "")
                      + " |")
        if len(fails) > 200:
            md.append(f"\n({len(fails) - 200} more in studies/stability_matrix.jsonl)")
    else:
        md.append("none")
    pj = [r for r in done.values() if "phiJ_error" in r]
    if pj:
        md += ["", f"phi_J reference failures ({len(pj)}; the packing itself verified):", ""]
        md += [f"- {r['setting']} {r['bc']} N={r['n']} seed {r['seed']}: {r['phiJ_error']}; "
               f"`python studies/stability_matrix.py --case \"{r['setting']}\" {r['bc']} {r['n']} {r['seed']}`"
               for r in sorted(pj, key=lambda r: (r["setting"], r["bc"], r["n"], r["seed"]))]
    return "\n".join(md)


def write_doc(md: str, head: str, name: str = "stability_matrix") -> None:
    """Replace the block between <!-- name --> markers of docs/stability.md (or append it)."""
    text = DOC.read_text() if DOC.exists() else "# Numerical stability\n"
    block = f"<!-- {name} -->\n{head}\n\n{md.strip()}\n<!-- /{name} -->"
    pat = re.compile(rf"<!-- {name} -->.*?<!-- /{name} -->", re.DOTALL)
    text = pat.sub(lambda _: block, text) if pat.search(text) else text.rstrip() + "\n\n" + block + "\n"
    tmp = DOC.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(DOC)


def git_rev() -> str:
    return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], check=False,
                          capture_output=True, text=True).stdout.strip()


def head_text(seeds: int, journal: Path, title: str, done: dict) -> str:
    revs = sorted({r.get("rev", "?") for r in done.values()})
    jr = journal.resolve().relative_to(ROOT) if journal.resolve().is_relative_to(ROOT) else journal
    opt = "" if jr == JSONL.relative_to(ROOT) else f" --journal {jr}"
    return (f"## {title}\n\nWritten by `python studies/stability_matrix.py --seeds {seeds}{opt}` "
            f"(jams run at commit {', '.join(revs)}, '?' = not recorded; journal {jr}). A jam is *verified* when it "
            f"reaches p_t (status 0), is mechanically stable (`analyze`), refines in float64 at p_t "
            f"(converged, contact network unchanged) and has a finite linear-response G(0.37) with a "
            f"positive smallest eigenvalue. Target: >= 99 % verified in every setting. A jam whose end "
            f"state is not mechanically stable is rejected, as the paper protocol rejects it; beside it, "
            f"the same end state is left along its softest mode and jammed again (`escape_saddles`, at "
            f"most {ESCAPE_TRIES} times) and checked the same way.")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="seeds per (setting, boundary, N) (default 10)")
    ap.add_argument("--journal", type=Path, default=JSONL)
    ap.add_argument("--report", action="store_true", help="only rewrite docs/stability.md from the journal")
    ap.add_argument("--no-doc", action="store_true", help="do not touch docs/stability.md")
    ap.add_argument("--block", default="stability_matrix", help="marker name of the block in docs/stability.md")
    ap.add_argument("--title", default="The stability matrix", help="heading of that block")
    ap.add_argument("--case", nargs=4, metavar=("SETTING", "BC", "N", "SEED"), help="run one jam and print it")
    a = ap.parse_args(argv)
    sets = settings()
    if a.seeds < 1:
        print("stability_matrix: --seeds must be >= 1", file=sys.stderr)
        return 2
    if a.case:
        name, bc, n, seed = a.case
        if name not in sets or bc not in sets[name][1] or not n.isdigit() or not seed.isdigit():
            print(f"stability_matrix: no case {a.case}; settings: {', '.join(sets)}", file=sys.stderr)
            return 2
        print(json.dumps(run_one(name, sets[name][0], bc, int(n), int(seed), int(n) <= 8), indent=1))
        return 0
    done = load(a.journal)
    if not a.report:
        signal.signal(signal.SIGTERM, _stop)
        todo = [t for t in tasks(a.seeds) if key(t[0], t[2], t[3], t[4]) not in done]
        total = len(todo) + len(done)
        t0 = time.perf_counter()
        bad = sum(not r["verified"] for r in done.values())
        rev = git_rev()
        try:
            for i, (name, prm, bc, n, seed) in enumerate(todo):
                rec = run_one(name, prm, bc, n, seed, reference=seed < 2 and n <= 8)
                rec["rev"] = rev
                append(a.journal, rec)
                done[key(name, bc, n, seed)] = rec
                bad += not rec["verified"]
                el = time.perf_counter() - t0
                eta = el / (i + 1) * (len(todo) - i - 1)
                print(f"\r[{len(done)}/{total}] {name} {bc} N={n} seed {seed}: "
                      f"{'ok' if rec['verified'] else why(rec)}; {bad} unverified; {el / 60:.1f} min, "
                      f"ETA {eta / 60:.1f} min   ", end="", file=sys.stderr, flush=True)
        except KeyboardInterrupt:
            print(f"\ninterrupted: {len(done)} jams in {a.journal}; rerun the same command to resume",
                  file=sys.stderr)
            return 130
        print(file=sys.stderr)
    md = report(done, a.seeds)
    print(md)
    if not a.no_doc:
        write_doc(md, head_text(a.seeds, a.journal, a.title, done), a.block)
    return 0


if __name__ == "__main__":
    sys.exit(main())
