"""Section 5 of the N=4 findings study (studies/findings_n4.py): `enumjam tessellate` and
`enumjam analyze` run as a user runs them.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from n4_common import BCS, ROOT, rattler_free

from enumjam.report import num as f
from enumjam.report import table


# ------------------------------------------------------------------ 5. CLI: tessellate, analyze
def cli(args, timeout=600):
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "enumjam", *args], capture_output=True, text=True, timeout=timeout,
                       cwd=str(ROOT))
    return p.returncode, p.stdout, p.stderr, time.perf_counter() - t0


def part5(cats, paths, md, res2):
    md.append("## 5. The catalog path end to end: `enumjam tessellate` and `enumjam analyze`\n")
    flw = cats["flw"]
    ids = [e["id"] for e in rattler_free(flw) if e["stability"] == "hypostatic"]
    rows, problems = [], []
    tmp = Path(tempfile.mkdtemp(prefix="findings_n4_"))
    for pid in ids:
        for n in (2, 3):
            a = ["tessellate", "--catalog", str(paths["flw"]), "--id", str(pid), "--size", str(n), "--method",
                 "linear", "--eps-bb", "0.1", "--theta-steps", "8", "--pressures", "1e-7:1e-2:6", "--json"]
            if pid == ids[0] and n == 2:
                a += ["--plot", str(tmp / "tess.png")]
            rc, out, err, sec = cli(a)
            if rc != 0:
                rows.append([pid, n, rc, "-", "-", "-", "-", "-", "-", "-", f"{sec:.1f}", err.strip()[-200:]])
                problems.append(f"tessellate id {pid} size {n}: rc {rc}: {err.strip()[-300:]}")
                continue
            d = json.loads(out)
            ndisk = d["n_disks"]
            exp = ((n + 1) ** 2, 2 * n * n + 2 * n, 2 * ndisk + 2 * (n - 1) ** 2)
            got = (d["n_vertices"], d["n_springs"], d["n_free_dof"])
            sc = (d.get("single_cell") or {}).get(str(pid)) or {}
            lam = np.array(d["lambda"]) if d.get("lambda") is not None else None
            rms05 = "-"
            single = sc.get("0.05")
            if single is not None and lam is not None and len(single) == len(lam):
                rms05 = f(float(np.sqrt(np.mean((lam - np.array(single)) ** 2))), ".3g")
            nonaff = d.get("nonaffine", {}).get("max_abs")
            # a state without a modulus has no measure (null in the JSON): the largest over the rest
            nonaff = f(float(np.nanmax(np.array(nonaff, dtype=float))), ".1e") if nonaff is not None else "-"
            plot_ok = "-"
            if "--plot" in a:
                plot_ok = "ok" if (tmp / "tess.png").exists() and (tmp / "tess_lambda.png").exists() else "**missing**"
            rows.append([pid, n, rc, f"{got}", "ok" if got == exp else f"**expected {exp}**",
                         (", ".join(f"{r_['pressure']:.0e} ({len(r_['cells'])} cells)" for r_ in d["rearrangements"])
                          or "none"), f(d.get("lambda_dc"), ".4g"), f(d.get("lambda_a"), ".4g"),
                         rms05, nonaff, f"{sec:.1f}", plot_ok])
            if got != exp:
                problems.append(f"tessellate id {pid} size {n}: counts {got}, expected {exp}")
    md.append("`python -m enumjam tessellate --catalog FLW --id K --size n --method linear --eps-bb 0.1 "
              "--theta-steps 8 --pressures 1e-7:1e-2:6 --json` for every hypostatic rattler-free flw packing "
              "(the paper's eps_bb = 0.1 for assemblies). Counts (vertices, springs, free DOFs) against "
              "(n+1)^2, 2n^2 + 2n, 2 N_disks + 2 (n-1)^2; 'rms vs single 0.05': rms over theta of the "
              "assembly's lambda minus the single cell's at eps_bb = 0.05 (from the JSON's `single_cell`); "
              "'nonaffine' = max |F_xy - gamma| over cells, steps, pressures and angles (linear response).\n")
    md.append(table(["id", "n", "rc", "counts", "check", "rearrangements", "lambda_dc", "lambda_a",
                     "rms vs single 0.05", "nonaffine", "seconds", "plot / stderr"], rows))
    md.append("")
    # ---- analyze
    arows = []
    for bc in BCS:
        out = tmp / f"{bc}.mechanics.json"
        rc, so, err, sec = cli(["analyze", "--catalog", str(paths[bc]), "--out", str(out)])
        if rc != 0:
            arows.append([bc, rc, "-", "-", "-", "-", "-", "-", f"{sec:.1f}", err.strip()[-200:]])
            problems.append(f"analyze {bc}: rc {rc}: {err.strip()[-300:]}")
            continue
        txt = out.read_text()
        nan_in = ("NaN" in txt) or ("Infinity" in txt)
        doc = json.loads(txt)
        cat = cats[bc]
        want = [e["id"] for e in rattler_free(cat)]
        got = [p["id"] for p in doc["packings"]]
        skipped = [s["id"] for s in doc["skipped"]]
        want_sk = [e["id"] for e in cat["packings"] if e["n_rattlers"] > 0]
        dlam, dG0, qbad = 0.0, 0.0, []
        flag_unstable = []
        for p in doc["packings"]:
            r = res2.get((bc, p["id"]))
            if r is not None:
                dlam = max(dlam, float(np.abs(np.array(p["lambda"]) - r["st"]["lam"]).max()))
                dG0 = max(dG0, float(np.abs(np.array(p["G0"]) - r["st"]["G0"]).max()))
                if (r["me"] <= 0).any() and not p.get("unstable"):
                    flag_unstable.append(p["id"])     # saddles fitted without the file saying so
            if p["n_quartic"] != p["expected_quartic"]:
                qbad.append(p["id"])
        ok_fields = all(k in doc for k in ("format", "theta", "pressures", "packings", "skipped"))
        arows.append([bc, rc, f"{got} / {want}", f"{sorted(skipped)} / {sorted(want_sk)}", f(dlam, ".0e"),
                      f(dG0, ".0e"), qbad or "none", "yes" if nan_in else "no",
                      f"{sec:.1f}", (f"packings {flag_unstable} include unstable states, not flagged"
                                     if flag_unstable else "-") + ("" if ok_fields else "; fields missing")])
        if got != want or sorted(skipped) != sorted(want_sk):
            problems.append(f"analyze {bc}: packings {got} (want {want}), skipped {skipped} (want {want_sk})")
        if flag_unstable:
            problems.append(f"analyze {bc}: lambda of packings {flag_unstable} is fitted through compressed "
                            "states that are saddles (negative Hessian eigenvalue); "
                            "the companion file does not say so")
        if nan_in:
            problems.append(f"analyze {bc}: companion JSON contains NaN/Infinity (not strict JSON)")
    md.append("`python -m enumjam analyze --catalog CAT --out TMP/<bc>.mechanics.json` (the default writes "
              "into the user cache, `<cache>/enumjam/mechanics/<bc>/N<n>.<rest>.<key>.mechanics.json`). Checked: "
              "packings analysed = rattler-free ids, skipped = ids with rattlers, lambda and G0 equal to the "
              "fits of section 2 over the same pressures, n_quartic = N_d - N_c, strict JSON.\n")
    md.append(table(["bc", "rc", "analysed / expected", "skipped / expected", "max abs dlambda vs sec. 2",
                     "max abs dG0", "quartic mismatch", "NaN in JSON", "seconds", "remarks"], arows))
    md.append("")
    print("\n".join(md[-8:]))
    return problems
