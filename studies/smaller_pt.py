""""Our results do not change if we choose smaller p_t^j" (paper, Methods): classes at p_t = 1e-9 vs 1e-7.

    PYTHONPATH=. python studies/smaller_pt.py --scratch DIR [--catalog-dir catalog]

DIR holds catalogs made with `enumjam enumerate --bc BC --n N --samples S --p-target 1e-9 --out
DIR/BC/NN.json` (never inside catalog/).  For every (boundary, N) present there, against the committed
catalog (p_t = 1e-7, same seed rule, so sample i is the same random start in both):

* class sets: every p_t = 1e-9 class has the phi_J (p -> 0 continuation, to 1e-9 relative) of a
  p_t = 1e-7 class, and every 1e-7 class seen in the first S samples has one at 1e-9;
* per sample: sample i lands at 1e-9 in the class of the same phi_J as at 1e-7 (or is rejected /
  failed in both); the samples that differ are counted and listed.

Where `enumerate` cannot make the p_t = 1e-9 catalog (flw: the 50-digit phi_J continuation of a
hypostatic class fails at p = 1e-9), DIR/BC/NN.json may instead be an `enumjam survey --p-target 1e-9`
summary: its per-cell float64 phi_J are then matched, sample by sample, against the float64 phi_J of the
committed classes (`phi_J_float`).

Prints a markdown table.
"""
from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

from enumjam import catalog as C

ROOT = Path(__file__).resolve().parent.parent
TOL = 1e-9


def sample_classes(path: Path) -> dict:
    """i -> class id from a catalog's resume log."""
    out = {}
    for line in C.log_path(path).read_text().splitlines():
        r = json.loads(line)
        if r.get("type") == "sample":
            out[int(r["i"])] = int(r["class"])
    return out


def phi_of(cat: dict) -> dict:
    return {e["id"]: float(e["phi_J"]) for e in cat["packings"]}


def paper_classes(cat: dict) -> int:
    """Distinct packings of the catalog's paper pass (its 10^4 samples); packings only the discovery pass
    found (count 0) are matched against, but not counted here."""
    return sum(1 for e in cat["packings"] if e["count"] > 0)


def same(a: float, b: float) -> bool:
    return abs(a - b) <= TOL * max(a, b)


def compare(ref_path: Path, new_path: Path) -> dict:
    ref, new = C.load(ref_path), C.load(new_path)
    pr, pn = phi_of(ref), phi_of(new)
    cr, cn = sample_classes(ref_path), sample_classes(new_path)
    S = new["samples"]
    seen_ref = {cr[i] for i in range(S) if i in cr and cr[i] >= 0}
    unmatched_new = [k for k, v in pn.items() if not any(same(v, w) for w in pr.values())]
    unmatched_ref = [k for k in seen_ref if k in pr and not any(same(pr[k], w) for w in pn.values())]
    differ = []
    for i in range(S):
        a, b = cr.get(i), cn.get(i)
        if a is None or b is None:
            continue
        if a < 0 or b < 0:
            if a != b:
                differ.append(i)
        elif a in pr and b in pn and not same(pr[a], pn[b]):
            differ.append(i)
    return {"bc": ref["bc"], "n": ref["n"], "samples": S, "classes_1e-9": len(pn),
            "classes_1e-7_all": paper_classes(ref), "classes_1e-7_first_S": len(seen_ref & set(pr)),
            "unmatched_1e-9": unmatched_new, "unmatched_1e-7": unmatched_ref, "samples_differ": differ,
            "p_target": new["p_target"], "rejected": (ref_rej(cr, S), ref_rej(cn, S))}


def compare_survey(ref_path: Path, new_path: Path) -> dict:
    """The same comparison against a survey at the smaller p_t (float64 phi_J per cell)."""
    ref = C.load(ref_path)
    # like for like: the float64 phi_J each committed class had from its first sample at p_t = 1e-7
    # (four flw isostatic entries have a 40-digit phi_J 3e-8..1.5e-7 away from it: docs/survey.md)
    pr = {e["id"]: float(e.get("phi_J_float", e["phi_J"])) for e in ref["packings"]}
    cr = sample_classes(ref_path)
    recs = {}
    for line in new_path.with_name(new_path.stem + ".cells.jsonl").read_text().splitlines()[1:]:
        r = json.loads(line)
        recs[int(r["i"])] = r
    S = len(recs)
    seen_ref = {cr[i] for i in range(S) if i in cr and cr[i] >= 0}
    new_phis, differ = [], []
    for i, r in sorted(recs.items()):
        a = cr.get(i)
        if r["s"] != "ok":
            if a is None or a >= 0:
                differ.append(i)
            continue
        new_phis.append(r["phi"])
        if a is None or a < 0 or a not in pr or not same(pr[a], r["phi"]):
            differ.append(i)
    # at a resolution float64 reaches: the nearest committed class in phi_J is the sample's own class,
    # with the same N_c and N_r; its deviation against the smallest gap between committed classes
    ent = {e["id"]: e for e in ref["packings"]}
    nearest_ok, devs = 0, []
    for i, r in sorted(recs.items()):
        a = cr.get(i)
        if r["s"] != "ok" or a is None or a not in pr:
            continue
        near = min(pr, key=lambda k: abs(pr[k] - r["phi"]))
        devs.append(abs(pr[a] - r["phi"]) / pr[a])
        nearest_ok += near == a and ent[a]["n_contacts"] == r["nc"] and ent[a]["n_rattlers"] == r["nr"]
    vals = sorted(pr.values())
    gap = min((b - a) / a for a, b in itertools.pairwise(vals)) if len(vals) > 1 else float("nan")
    classes_new = []
    for v in new_phis:
        if not any(same(v, w) for w in classes_new):
            classes_new.append(v)
    p_t = json.loads(new_path.read_text())["p_target"]
    return {"bc": ref["bc"], "n": ref["n"], "samples": S, "classes_1e-9": len(classes_new),
            "classes_1e-7_all": paper_classes(ref), "classes_1e-7_first_S": len(seen_ref & set(pr)),
            "unmatched_1e-9": [v for v in classes_new if not any(same(v, w) for w in pr.values())],
            "unmatched_1e-7": [k for k in seen_ref if k in pr and not any(same(pr[k], w) for w in classes_new)],
            "samples_differ": differ, "p_target": p_t,
            "rejected": (ref_rej(cr, S), sum(1 for r in recs.values() if r["s"] != "ok")), "via": "survey",
            "nearest_ok": nearest_ok, "n_ok": len(devs), "max_dev": max(devs, default=float("nan")),
            "median_dev": float(sorted(devs)[len(devs) // 2]) if devs else float("nan"), "min_gap": gap}


def ref_rej(cls: dict, S: int) -> int:
    return sum(1 for i in range(S) if cls.get(i, 0) < 0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scratch", type=Path, required=True)
    ap.add_argument("--catalog-dir", type=Path, default=ROOT / "catalog")
    ap.add_argument("--bcs", default="pbc,fxw,flw", help="boundaries to compare (comma-separated)")
    ap.add_argument("--no-header", action="store_true")
    args = ap.parse_args(argv)
    if not args.no_header:
        print("| bc | N | samples at p_t=1e-9 | classes at 1e-9 | classes at 1e-7 in the same samples (all 10^4) | "
              "1e-9 classes without a 1e-7 twin | 1e-7 classes without a 1e-9 twin | samples in a different class | "
              "rejected+failed (1e-7 / 1e-9) |")
        print("|---|---|---|---|---|---|---|---|---|")
    notes = []
    for n in (4, 6):
        for bc in ("pbc", "fxw", "flw"):
            f = args.scratch / bc / f"N{n}.json"
            if bc not in args.bcs.split(",") or not f.exists():
                continue
            survey_file = json.loads(f.read_text()).get("format", "").startswith("enumjam-survey")
            r = (compare_survey if survey_file else compare)(args.catalog_dir / bc / f"N{n}.json", f)
            d = r["samples_differ"]
            via = " (survey, float64 phi_J)" if r.get("via") else ""
            print(f"| {bc} | {n}{via} | {r['samples']} | {r['classes_1e-9']} | {r['classes_1e-7_first_S']} "
                  f"({r['classes_1e-7_all']}) | {len(r['unmatched_1e-9'])} | {len(r['unmatched_1e-7'])} | "
                  f"{len(d)}"
                  f"{' (i = ' + ', '.join(map(str, d[:8])) + (' ...' if len(d) > 8 else '') + ')' if d else ''} | "
                  f"{r['rejected'][0]} / {r['rejected'][1]} |")
            if r.get("via"):
                notes.append(f"* {bc} N={n} (survey at p_t = {r['p_target']:g}): "
                             f"{r['nearest_ok']} of {r['n_ok']} accepted "
                             f"cells have their own p_t = 1e-7 class as nearest in phi_J with the same N_c and N_r; "
                             f"|phi_J - phi_J(class)| / phi_J: median {r['median_dev']:.1e}, max {r['max_dev']:.1e}; "
                             f"smallest relative gap between two committed classes {r['min_gap']:.1e}")
    print("\n".join([""] + notes) if notes else "")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
